"""Manifests: which batch outputs are up to date.

One manifest per output directory, ``.usdemo-manifest.json`` next to the outputs (hidden, so a
``*`` glob over an output directory never picks it up as a target). It maps each output's file
name to::

    {"status": "done" | "pending", "item": <item id>, "key": <fingerprint key>,
     "fingerprint": {...}, "output_sha256": <hex>}

An output is up to date when its entry is ``done``, its key equals the item's fingerprint key
(inputs' SHA-256 and options unchanged) and the file on disk still has ``output_sha256``.
Before a run, every item about to be (re)made is marked ``pending``: a pending entry says
"this path belongs to the batch, its content is not vouched for", so a re-run after a crash
may replace an output whose entry is pending, while an existing file that no manifest
mentions is refused unless ``--force``.

Only the coordinator writes manifests (workers return results to it), atomically, at most
every ``flush_interval`` seconds (1 s) and at the end: a crash loses at most the last second's
"done" marks, and those items are simply redone. Manifests are compact JSON (one line).
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..atomic import atomic_output, sha256_file
from ..errors import OutputError
from .plan import Item

MANIFEST_NAME = ".usdemo-manifest.json"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Status:
    """What the manifest says about one item."""

    up_to_date: bool
    reason: str             # why it must run ("output missing", "inputs changed", ...) or "up to date"
    owned: bool             # the path is the batch's (a manifest entry exists) or absent


def _explain(old: dict[str, Any] | None, new: dict[str, Any]) -> str:
    if not old:
        return "not built by this job before"
    changed = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    if not changed:
        return "options changed"
    inputs = {"neutral", "emotional", "target", "component", "joint_map", "over"}
    names = ", ".join(changed)
    if set(changed) & inputs:
        return f"inputs changed ({names})"
    return f"options changed ({names})"


class Manifest:
    """The manifest of one output directory."""

    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.path = self.dir / MANIFEST_NAME
        self.entries: dict[str, dict[str, Any]] = {}
        self.warning: str | None = None
        self.unreadable = False     # a manifest was there but could not be read
        self.dirty = False
        if self.path.exists():
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                if data.get("format_version") != FORMAT_VERSION or not isinstance(data.get("outputs"), dict):
                    raise ValueError("unknown manifest format")
                self.entries = data["outputs"]
            except (OSError, ValueError, AttributeError) as exc:
                # an unreadable manifest vouches for nothing: everything in this directory is redone
                self.warning = f"{self.path}: ignoring unreadable manifest ({exc}); its outputs will be rebuilt"
                self.entries = {}
                self.unreadable = True

    def status(self, item: Item, force: bool = False) -> Status:
        name = Path(item.output).name
        entry = self.entries.get(name)
        exists = os.path.exists(item.output)
        # a directory whose manifest is unreadable is still the batch's: its files may be replaced
        owned = entry is not None or not exists or self.unreadable
        if os.path.islink(item.output):
            # a link is never written through (the output replaces it) nor vouched for
            return Status(False, "the output path is a symbolic link", False)
        if not exists:
            return Status(False, "output missing", owned)
        if force:
            return Status(False, "--force", owned)
        if entry is None:
            return Status(False, "exists but no manifest records it", owned)
        if entry.get("status") != "done":
            return Status(False, "unfinished by an earlier run", owned)
        if entry.get("key") != item.key:
            return Status(False, _explain(entry.get("fingerprint"), item.fingerprint), owned)
        if entry.get("output_sha256") != sha256_file(item.output):
            return Status(False, "output modified since it was built", owned)
        return Status(True, "up to date", owned)

    def mark_pending(self, item: Item) -> None:
        name = Path(item.output).name
        entry = dict(self.entries.get(name) or {})
        entry.update(status="pending", item=item.id)
        self.entries[name] = entry
        self.dirty = True

    def mark_done(self, item: Item, output_sha256: str) -> None:
        self.entries[Path(item.output).name] = {
            "status": "done", "item": item.id, "key": item.key, "fingerprint": item.fingerprint,
            "output_sha256": output_sha256}
        self.dirty = True

    def remove_stale_temporaries(self) -> None:
        for p in _temporaries(self.path):
            p.unlink(missing_ok=True)

    def write(self) -> None:
        if not self.dirty:
            return
        data = {"format_version": FORMAT_VERSION, "outputs": dict(sorted(self.entries.items()))}
        try:
            with atomic_output(self.path, force=True) as tmp:
                # compact: with an indent, json falls back to its pure-Python encoder, which made
                # manifest writes the coordinator's main cost (pretty-print with python -m json.tool)
                tmp.write_text(json.dumps(data, sort_keys=True, separators=(",", ":")) + "\n", encoding="utf-8")
        except OSError as exc:  # the first write is before any work: an output dir below a file, read-only
            raise OutputError(f"cannot write the batch manifest {self.path}: {exc.strerror or exc}") from None
        self.dirty = False


class Manifests:
    """All manifests an item set touches, keyed by output directory; throttled flushing."""

    def __init__(self, items: Iterable[Item], flush_interval: float = 1.0):
        self.by_dir: dict[str, Manifest] = {}
        for it in items:
            d = os.path.dirname(it.output)
            if d not in self.by_dir:
                self.by_dir[d] = Manifest(Path(d))
        self.flush_interval = flush_interval
        self._last = 0.0

    def of(self, item: Item) -> Manifest:
        return self.by_dir[os.path.dirname(item.output)]

    def warnings(self) -> list[str]:
        return [m.warning for m in self.by_dir.values() if m.warning]

    def flush(self, now: bool = False) -> None:
        t = time.monotonic()
        if not now and t - self._last < self.flush_interval:
            return
        for m in self.by_dir.values():
            m.write()
        self._last = t


def stale_temporaries_of(items: Iterable[Item]) -> list[Path]:
    """Temporary files :func:`usdemo.atomic.atomic_output` left beside the items' outputs when a
    process was killed mid-write, listing each output directory once.

    They are named ``.<stem>.<random><suffix>`` beside the output; only the coordinator of the
    batch that owns the output removes them, before it remakes the output.
    """
    by_dir: dict[str, set[str]] = {}
    for it in items:
        by_dir.setdefault(os.path.dirname(it.output), set()).add(os.path.basename(it.output))
    found = []
    for d, names in by_dir.items():
        if not os.path.isdir(d):
            continue
        wanted = {(f".{Path(n).stem}.", Path(n).suffix) for n in names}
        for entry in os.listdir(d):
            if not entry.startswith("."):
                continue
            for prefix, suffix in wanted:
                if _is_temporary(entry, prefix, suffix):
                    found.append(Path(d) / entry)
                    break
    return found


def _is_temporary(name: str, prefix: str, suffix: str) -> bool:
    return (name.startswith(prefix) and name.endswith(suffix)
            and len(name) == len(prefix) + 8 + len(suffix)
            and set(name[len(prefix):len(prefix) + 8]) <= _TEMP_CHARS)  # mkstemp's 8 random characters


_TEMP_CHARS = set("abcdefghijklmnopqrstuvwxyz0123456789_")


def _temporaries(out: Path) -> list[Path]:
    if not out.parent.is_dir():
        return []
    prefix, suffix = f".{out.stem}.", out.suffix
    return [p for p in out.parent.iterdir() if _is_temporary(p.name, prefix, suffix)]
