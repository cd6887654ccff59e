"""Evaluation case files (TOML, read with tomllib).

A case names the four motions of the measurement (the paper's letters):

    B  neutral motion of the action the emotion is taken from (e.g. walk, normal style)
    E  the same action with the emotion (walk, tired)
    T  the target: another action, neutral (run, normal)
    G  the truth: the target action captured with the emotion (run, tired); one path or a
       list of takes (two or more give the take-to-take noise floor)

Format::

    # optional: where relative paths start. Default: the USDEMO_DATA environment variable.
    # A relative data_root is relative to the case file.
    data_root = "/data/mocap"

    [defaults]                 # optional, copied into every case that does not set the key
    group = "dataset-2 walk -> run"
    intensity = 1.0

    [[case]]
    name = "d2-walk-run-exhausted-1"          # unique
    style = "exhausted"                       # the emotion, for per-style summaries
    group = "dataset-2 walk -> run"           # for per-group summaries
    B = "bandai/dataset-2/dataset-2_walk_normal_001.bvh"
    E = "bandai/dataset-2/dataset-2_walk_exhausted_001.bvh"
    T = "bandai/dataset-2/dataset-2_run_normal_001.bvh"
    G = ["bandai/dataset-2/dataset-2_run_exhausted_001.bvh", "..."]
    relation = "other"                        # how B's action relates to T's (see RELATIONS)
    split = "tune"                            # optional: "tune" or "held-out" (see SPLITS)
    intensity = 1.0                           # optional
    params = { "variance-bbox" = { } }        # optional: params per estimator name
    note = "free text"                        # optional

``relation`` is required: each relation is its own table in the report, because how well an
emotion carries depends on it. ``split`` lets an estimator's defaults be chosen on the ``tune``
cases and reported on the ``held-out`` ones (``usdemo evaluate --split``); a case without one is
in neither split.

Errors name the file, and the line of the offending ``[[case]]`` table where tomllib does not
give one.
"""
from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..batch.jobfile import read_toml
from ..errors import InputError
from ..paths import path_text_problem

ROLES = ("B", "E", "T", "G")
#: relation of the source action (B, E) to the target action (T, G) -> its name in the report
RELATIONS = {
    "same": "same action",         # other takes of the action itself (walk -> walk)
    "related": "related action",   # a variant of it (walk -> walk-turn-left, walk -> walk-back)
    "gesture": "gesture",          # a gesture onto another take of it or onto one of its kind
    "other": "other action",       # a different action (walk -> run)
}
SPLITS = ("tune", "held-out")
_KNOWN = {"name", "style", "group", "relation", "split", "note", "intensity", "params", *ROLES}


@dataclass(frozen=True)
class Case:
    """One evaluation case: resolved paths of B, E, T and the takes of G."""

    name: str
    style: str
    group: str
    B: Path
    E: Path
    T: Path
    G: tuple[Path, ...]
    relation: str = "other"
    split: str = ""    # "tune", "held-out" or "" (none)
    intensity: float = 1.0
    params: Mapping[str, Any] = field(default_factory=dict)
    note: str = ""
    source: str = ""   # "file:line" of the case's table

    def paths(self) -> list[Path]:
        return [self.B, self.E, self.T, *self.G]


def _case_lines(text: str) -> list[int]:
    """1-based line numbers of each ``[[case]]`` header, in order."""
    return [i + 1 for i, line in enumerate(text.splitlines()) if re.match(r"\s*\[\[\s*case\s*\]\]", line)]


def data_root(path: Path, doc: Mapping[str, Any]) -> Path:
    """The directory relative case paths start from (``data_root`` key, else USDEMO_DATA)."""
    if "data_root" in doc:
        root = Path(str(doc["data_root"]))
        return root if root.is_absolute() else (path.parent / root)
    env = os.environ.get("USDEMO_DATA")
    if not env:
        raise InputError("the case paths are relative to the shared motion data, but USDEMO_DATA is not "
                         "set; export USDEMO_DATA=/path/to/shared/data (or set data_root in the file)",
                         path=path)
    return Path(env)


def load_cases(path: str | os.PathLike, *, check_files: bool = True) -> list[Case]:
    """Parse a case file; paths resolved; every file checked to exist unless ``check_files`` is false."""
    p = Path(path)
    text, doc = read_toml(p, "case file")
    lines = _case_lines(text)
    raw = doc.get("case")
    if not isinstance(raw, list) or not raw:
        raise InputError("expected at least one [[case]] table with B, E, T and G paths", path=p)
    unknown_top = set(doc) - {"case", "defaults", "data_root"}
    if unknown_top:
        raise InputError(f"unknown top-level key(s) {', '.join(sorted(unknown_top))}; expected data_root, "
                         "[defaults] and [[case]]", path=p)
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError("[defaults] must be a table", path=p)
    root = data_root(p, doc)
    out: list[Case] = []
    seen: dict[str, int] = {}
    for k, entry in enumerate(raw):
        line = lines[k] if k < len(lines) else None
        if not isinstance(entry, dict):
            raise InputError(f"case entry {k + 1} is {_short(entry)}, not a table; write each case as a [[case]] "
                             "table", path=p, line=line)
        out.append(_case(p, line, {**defaults, **entry}, root, seen, check_files))
    return out


def _short(v: Any, limit: int = 60) -> str:
    """``repr(v)`` cut to ``limit`` characters for a one-line message."""
    text = repr(v)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _finite(x: int | float) -> bool:
    try:
        return math.isfinite(x)
    except OverflowError:  # an integer past float's range
        return False


def _case(p: Path, line: int | None, entry: dict[str, Any], root: Path, seen: dict[str, int],
          check_files: bool) -> Case:
    def bad(msg: str) -> InputError:
        return InputError(msg, path=p, line=line)

    unknown = set(entry) - _KNOWN
    if unknown:
        raise bad(f"unknown key(s) {', '.join(sorted(unknown))} in [[case]]; expected "
                  f"{', '.join(sorted(_KNOWN))}")
    name = entry.get("name")
    if not isinstance(name, str) or not name:
        raise bad("[[case]] needs a name (a non-empty string)")
    if name in seen:
        raise bad(f"case name {name!r} is used twice (first at line {seen[name]})")
    seen[name] = line or 0
    for role in ROLES:
        if role not in entry:
            raise bad(f"case {name!r} has no {role} path (expected B, E, T and G)")

    def resolve(v: Any, role: str) -> Path:
        if not isinstance(v, str) or not v:
            raise bad(f"case {name!r}: {role} must be a path string, got {_short(v)}")
        problem = path_text_problem(v)
        if problem is not None:
            raise bad(f"case {name!r}: {role} path {_short(v)}: {problem}")
        q = Path(v)
        q = q if q.is_absolute() else root / q
        if check_files and not q.is_file():
            raise bad(f"case {name!r}: {role} file {q} does not exist")
        return q

    relation = entry.get("relation")
    if not isinstance(relation, str) or relation not in RELATIONS:
        what = "has no relation" if relation is None else f"has relation {relation!r}"
        raise bad(f"case {name!r} {what}; expected relation = one of {', '.join(map(repr, RELATIONS))} "
                  "(how B's action relates to T's)")
    split = entry.get("split", "")
    if not isinstance(split, str) or split not in ("", *SPLITS):
        raise bad(f"case {name!r} has split {split!r}; expected one of {', '.join(map(repr, SPLITS))} "
                  "(or no split key)")
    g = entry["G"]
    takes = [g] if isinstance(g, str) else g
    if not isinstance(takes, list) or not takes:
        raise bad(f"case {name!r}: G must be a path or a non-empty list of paths")
    intensity = entry.get("intensity", 1.0)
    if isinstance(intensity, bool) or not isinstance(intensity, (int, float)) or not _finite(intensity):
        raise bad(f"case {name!r}: intensity must be a finite number, got {_short(intensity)}")
    params = entry.get("params", {})
    if not isinstance(params, dict) or not all(isinstance(v, dict) for v in params.values()):
        raise bad(f"case {name!r}: params must be a table of tables, one per estimator name "
                  '(params = { "variance-bbox" = { ... } })')
    return Case(name=name, style=str(entry.get("style", "")), group=str(entry.get("group", "")),
                B=resolve(entry["B"], "B"), E=resolve(entry["E"], "E"), T=resolve(entry["T"], "T"),
                G=tuple(resolve(t, "G") for t in takes), relation=relation, split=split, intensity=float(intensity), params=dict(params),
                note=str(entry.get("note", "")), source=f"{p}:{line}" if line else str(p))


def _spread(cases: list[Case], keys: tuple[str, ...]) -> list[Case]:
    """``cases`` reordered round-robin over the values of ``keys[0]`` (first seen first), each value's
    cases spread the same way over ``keys[1:]``, then in file order."""
    if not keys:
        return list(cases)
    parts: dict[str, list[Case]] = {}
    for c in cases:
        parts.setdefault(getattr(c, keys[0]), []).append(c)
    queues = [_spread(p, keys[1:]) for p in parts.values()]
    return [q[i] for i in range(max(map(len, queues), default=0)) for q in queues if i < len(q)]


def subset(cases: list[Case], n: int) -> list[Case]:
    """``n`` cases spread over relations, then groups, then styles (round-robin), then takes.

    The first ``r`` picked cover every one of the ``r`` relations present."""
    if n <= 0 or n >= len(cases):
        return list(cases)
    return _spread(cases, ("relation", "group", "style"))[:n]


def relations_of(cases: list[Case]) -> list[str]:
    """The relations present, in :data:`RELATIONS` order."""
    present = {c.relation for c in cases}
    return [r for r in RELATIONS if r in present]
