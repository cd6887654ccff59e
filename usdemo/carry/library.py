"""The motion library a carry layer is learned from (TOML, docs/carry.md).

Format::

    # optional: where relative paths start (as in evaluation case files). Default: USDEMO_DATA.
    # A relative data_root is relative to the library file.
    data_root = "/data/mocap"
    neutral = "normal"            # the style label of the neutral takes (required)

    [[entry]]
    action = "walk"               # what is done (required): the labels recognition answers with
    style = "tired"               # how it is done (required); the neutral label for neutral takes
    session = "dataset-2"         # optional (default ""): takes are paired within a session
    files = ["walk_tired_001.bvh", "walk_tired_002.bvh"]   # one path or a non-empty list

Pairing. The k-th file of a (session, action, style) entry is measured against the k-th file of
that session's neutral entry for the action (cycling when the neutral entry has fewer files),
so list takes in the same order in both (take 1 with take 1). A style is identified by its
session and label: "happy" of two sessions is two styles.

Checked before any clip is read, each with file:line: unknown keys, a missing file, a
(session, action, style) listed twice, an action with a single clip, an emotional entry with no
neutral entry of its action in its session. An action whose clips are all neutral is accepted:
it is recognised, and nothing is learned about it.
"""
from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..batch.jobfile import read_toml
from ..errors import InputError
from ..evaluate.cases import data_root
from ..paths import path_text_problem

TOP_KEYS = ("data_root", "neutral", "entry")
ENTRY_KEYS = ("action", "style", "session", "files")
_LABEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$")


@dataclass(frozen=True)
class Entry:
    """One [[entry]]: resolved file paths of one (session, action, style)."""

    action: str
    style: str
    session: str
    files: tuple[Path, ...]
    line: int

    @property
    def style_key(self) -> str:
        """The style's identity across the library: ``session/style`` (``style`` without a session)."""
        return f"{self.session}/{self.style}" if self.session else self.style


@dataclass(frozen=True)
class Library:
    """A parsed library: its entries, the neutral label and the file it came from."""

    path: Path
    neutral: str
    entries: tuple[Entry, ...]

    @property
    def actions(self) -> list[str]:
        return list(dict.fromkeys(e.action for e in self.entries))

    @property
    def styles(self) -> list[str]:
        """Emotional style keys (``session/style``), in file order."""
        return list(dict.fromkeys(e.style_key for e in self.entries if e.style != self.neutral))

    def neutral_entry(self, session: str, action: str) -> Entry | None:
        return next((e for e in self.entries if e.session == session and e.action == action
                     and e.style == self.neutral), None)

    def files(self) -> list[Path]:
        return list(dict.fromkeys(f for e in self.entries for f in e.files))


def _entry_lines(text: str) -> list[int]:
    return [i + 1 for i, line in enumerate(text.splitlines()) if re.match(r"\s*\[\[\s*entry\s*\]\]", line)]


def _key_line(text: str, key: str) -> int | None:
    m = re.search(rf"(?m)^\s*{re.escape(key)}\s*=", text)
    return text[:m.start()].count("\n") + 1 if m else None


def load_library(path: str | os.PathLike, *, check_files: bool = True) -> Library:
    """Parse and check a library file (module docstring); InputError with file:line on any problem."""
    p = Path(path)
    text, doc = read_toml(p, "library file")
    unknown = sorted(set(doc) - set(TOP_KEYS))
    if unknown:
        raise InputError(f"unknown top-level key(s) {', '.join(unknown)}; expected {', '.join(TOP_KEYS)}",
                         path=p, line=_key_line(text, unknown[0]))
    neutral = doc.get("neutral")
    if not isinstance(neutral, str) or not _LABEL.match(neutral):
        raise InputError("expected neutral = \"LABEL\" (the style label of the neutral takes) at the top "
                         f"of the library, got {neutral!r}", path=p, line=_key_line(text, "neutral"))
    raw = doc.get("entry")
    if not isinstance(raw, list) or not raw:
        raise InputError("expected [[entry]] tables (action, style, files)", path=p)
    root = data_root(p, doc) if any(_relative(e) for e in raw if isinstance(e, dict)) else p.parent
    lines = _entry_lines(text)
    entries: list[Entry] = []
    seen: dict[tuple[str, str, str], int] = {}
    for k, e in enumerate(raw):
        line = lines[k] if k < len(lines) else 0
        entry = _entry(p, line, e, root, check_files)
        key = (entry.session, entry.action, entry.style)
        if key in seen:
            raise InputError(f"action {entry.action!r}, style {entry.style!r}"
                             + (f", session {entry.session!r}" if entry.session else "")
                             + f" is listed twice (first at line {seen[key]}); put all its files in one entry",
                             path=p, line=line)
        seen[key] = line
        entries.append(entry)
    lib = Library(path=p, neutral=neutral, entries=tuple(entries))
    _check_actions(lib)
    return lib


def _relative(e: Mapping[str, Any]) -> bool:
    f = e.get("files")
    files = [f] if isinstance(f, str) else f if isinstance(f, list) else []
    return any(isinstance(x, str) and not os.path.isabs(x) for x in files)


def _entry(p: Path, line: int, e: Any, root: Path, check_files: bool) -> Entry:
    def bad(msg: str) -> InputError:
        return InputError(msg, path=p, line=line or None)

    if not isinstance(e, dict):
        raise bad("each entry must be an [[entry]] table")
    unknown = sorted(set(e) - set(ENTRY_KEYS))
    if unknown:
        raise bad(f"unknown key(s) {', '.join(unknown)} in [[entry]]; expected {', '.join(ENTRY_KEYS)}")
    labels = {}
    for key in ("action", "style", "session"):
        v = e.get(key, "" if key == "session" else None)
        if key == "session" and v == "":
            labels[key] = ""
            continue
        if not isinstance(v, str) or not _LABEL.match(v):
            what = "is missing" if v is None else f"is {v!r}"
            raise bad(f"[[entry]] {key} {what}; expected a label of letters, digits, '_', '-', '.' "
                      "(at most 64 characters)")
        labels[key] = v
    f = e.get("files")
    files = [f] if isinstance(f, str) else f
    if not isinstance(files, list) or not files or not all(isinstance(x, str) and x for x in files):
        raise bad(f"entry {labels['action']}/{labels['style']}: files must be a path or a non-empty list of paths")
    out = []
    for x in files:
        problem = path_text_problem(x)
        if problem is not None:
            raise bad(f"entry {labels['action']}/{labels['style']}: path {x!r}: {problem}")
        q = Path(x) if os.path.isabs(x) else root / x
        if check_files and not q.is_file():
            raise bad(f"entry {labels['action']}/{labels['style']}: file {q} does not exist")
        out.append(q)
    if len(set(out)) != len(out):
        raise bad(f"entry {labels['action']}/{labels['style']}: a file is listed twice")
    return Entry(action=labels["action"], style=labels["style"], session=labels["session"], files=tuple(out),
                 line=line)


def _check_actions(lib: Library) -> None:
    by_action: dict[str, list[Entry]] = {}
    for e in lib.entries:
        by_action.setdefault(e.action, []).append(e)
    for action, entries in by_action.items():
        n = sum(len(e.files) for e in entries)
        if n < 2:
            raise InputError(f"action {action!r} has one clip; an action needs a neutral clip and at least one "
                             "other (a second neutral take, or an emotional one)", path=lib.path,
                             line=entries[0].line or None)
        for e in entries:
            if e.style != lib.neutral and lib.neutral_entry(e.session, action) is None:
                where = f" in session {e.session!r}" if e.session else ""
                raise InputError(f"action {action!r}{where} has style {e.style!r} but no {lib.neutral!r} entry to "
                                 "measure it against", path=lib.path, line=e.line or None)
