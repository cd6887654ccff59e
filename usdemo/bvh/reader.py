"""``read_bvh(path, options) -> Clip``: the built-in BVH reader.

Options (the standard read options of :mod:`usdemo.records`):
  ``units``: what one BVH length unit is: ``"cm"`` (default), ``"m"``, ``"mm"`` or ``"inch"``;
    sets ``clip.meters_per_unit``. Positions stay in file units (never rescaled).
  ``drop_end_sites``: bool; End Sites are dropped instead of becoming ``<Parent>_End`` leaves.
  ``warn``: callable(str) for recoverable problems; without it they are ``BvhWarning``\\ s.

The up axis is always ``"Y"``: BVH has no up-axis field and Y-up is its convention. A file
whose skeleton was built Z-up (e.g. pybvh's bvh_example.bvh) is still reported Y-up: the
file gives no way to know, and guessing from the pose would make the reader's answer depend
on the motion. fps is the clean rate the written ``Frame Time`` rounds (0.0333333 s -> 30 fps,
0.0083333 -> 120), else ``1 / Frame Time`` at full precision (0.0417083750417 s -> 23.976 fps);
see :func:`usdemo.bvh.motion.frame_rate_from_text`.

The text is decoded as UTF-8 (an optional BOM skipped); a NUL byte stops the read as a binary
file. The rows are parsed by polars when the ``fast`` extra is installed and the layout allows
(:mod:`usdemo.bvh.fast_rows`), else by numpy (:mod:`usdemo.bvh.motion`); both give the same
bits, and every error message comes from numpy's path. ``clip.source.sha256`` is computed in a
thread beside the parse (it costs about a tenth of the parse and needs no Python). The input is
opened read-only and never modified.
"""
from __future__ import annotations

import io
import os
import threading
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..units import METERS_PER_UNIT
from ..atomic import sha256_file
from ..clip import Clip, ClipSource
from ..errors import InputError, UsdemoError, UsdemoWarning
from .convert import joint_motion, make_clip
from .fast_rows import polars_rows
from .hierarchy import parse_hierarchy
from .motion import last_row_line, parse_motion_header, read_rows
from .tokens import TokenStream

#: metres per file unit for the ``units`` option
UNITS = METERS_PER_UNIT


class BvhWarning(UsdemoWarning):
    """A recoverable problem in a BVH file (e.g. more motion rows than ``Frames:`` says)."""


class _BinaryFile(Exception):
    def __init__(self, offset: int):
        self.offset = offset


class _CheckedRaw(io.RawIOBase):
    """A raw reader that refuses NUL bytes (binary files) as it reads."""

    def __init__(self, raw: io.RawIOBase):
        self._raw = raw
        self.offset = 0

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:  # noqa: ANN001 (a writable buffer)
        n = self._raw.readinto(b) or 0
        if n:
            nul = memoryview(b)[:n].tobytes().find(b"\0")
            if nul >= 0:
                raise _BinaryFile(self.offset + nul)
            self.offset += n
        return n


class _Sha256Thread(threading.Thread):
    """SHA-256 of a file, computed beside the parse (hashlib and file reads release the GIL)."""

    def __init__(self, path: Path):
        super().__init__(name="usdemo-bvh-sha256", daemon=True)
        self._path = path
        self.digest: str | None = None
        self.error: OSError | None = None

    def run(self) -> None:
        try:
            self.digest = sha256_file(self._path)
        except OSError as exc:  # reported by the main read, which fails the same way
            self.error = exc

    def result(self) -> str:
        self.join()
        if self.error is not None:
            raise self.error
        assert self.digest is not None
        return self.digest


def _line_of_offset(path: Path, offset: int) -> int:
    with open(path, "rb") as f:
        head = f.read(offset)
    return head.count(b"\n") + head.count(b"\r") - head.count(b"\r\n") + 1


def _first_invalid_utf8(path: Path) -> tuple[int, str]:
    data = path.read_bytes()  # error path only
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return exc.start, exc.reason
    return 0, "undecodable"


def _units(options: Mapping[str, Any]) -> float:
    units = options.get("units") or "cm"
    if units not in UNITS:
        raise UsdemoError(f"unknown BVH units {units!r}; expected one of {', '.join(UNITS)}")
    return UNITS[units]


def _warner(options: Mapping[str, Any]) -> Callable[[str], None]:
    warn = options.get("warn")
    if warn is not None:
        return warn
    return lambda message: warnings.warn(message, BvhWarning, stacklevel=4)


def read_bvh(path: str | os.PathLike, options: Mapping[str, Any] | None = None) -> Clip:
    """Read a BVH file as a Clip (see the module docstring for options and conventions).

    Raises InputError naming the file, line (and column where it applies) of the first
    problem: a missing section, a bad token, a row with the wrong count, non-finite values,
    a truncated file, a binary file.
    """
    options = dict(options or {})
    path = Path(path)
    meters_per_unit = _units(options)
    drop = bool(options.get("drop_end_sites", False))
    warn = _warner(options)
    hasher = _Sha256Thread(path)
    hasher.start()
    try:
        with open(path, "rb", buffering=0) as raw_file:
            text = io.TextIOWrapper(io.BufferedReader(_CheckedRaw(raw_file), 1 << 16),
                                    encoding="utf-8-sig", newline=None)
            text._CHUNK_SIZE = 1 << 20  # fewer, larger reads through the NUL check
            ts = TokenStream(text, os.fspath(path))
            hierarchy = parse_hierarchy(ts)
            header = parse_motion_header(ts)
            n_channels = hierarchy.n_channels
            if n_channels == 0:
                raise InputError("the hierarchy declares no CHANNELS: there is no motion to read; "
                                 "expected at least one channel", path=path,
                                 line=hierarchy.joints[0].line)
            rows = polars_rows(path, header.first_row_line, n_channels)
            if rows is None or not np.isfinite(rows.sum()):  # NaN/inf: numpy finds and names it
                rows = read_rows(text, n_channels, header, path)
    except _BinaryFile as exc:
        raise InputError("binary data (a NUL byte); expected a BVH text file", path=path,
                         line=_line_of_offset(path, exc.offset)) from None
    except UnicodeDecodeError:
        offset, reason = _first_invalid_utf8(path)
        raise InputError(f"not UTF-8 text ({reason} at byte {offset}); expected a BVH text file",
                         path=path, line=_line_of_offset(path, offset)) from None
    finally:
        hasher.join()
    n = rows.shape[0]
    if n < header.frames:
        after = last_row_line(path, header)
        raise InputError(f"truncated file: 'Frames: {header.frames}' (line {header.frames_line}) but "
                         f"only {n} motion row{'s' if n != 1 else ''} follow; expected "
                         f"{header.frames}", path=path, line=after + 1)
    if n == 0:
        raise InputError("no motion rows after the MOTION header; expected at least one frame",
                         path=path, line=header.first_row_line)
    if n > header.frames:
        warn(f"{path}:{header.frames_line}: 'Frames: {header.frames}' but {n} complete motion rows "
             f"follow; reading all {n}")
    keep, translations, rotations = joint_motion(hierarchy, rows, drop)
    del rows  # the clip is 2-3x the size of the rows: do not hold both
    return make_clip(hierarchy, keep, translations, rotations, header.frame_rate,
                     meters_per_unit=meters_per_unit,
                     source=ClipSource(path=str(path), format="bvh", sha256=hasher.result()))
