"""An optional faster parse of the MOTION rows with polars (the ``fast`` extra).

polars' CSV reader parses the rows on every core, straight from the file: 0.07-0.14 s for the
benchmark's 20,000 x 183 numbers against 0.19-0.24 s for ``np.loadtxt`` on 2 cores (on one core
it is no faster), with the same float64 bits (checked on all 258 BVH files of the shared data). It only splits on single spaces,
so it is used only where its answer cannot differ from numpy's: every other layout, and every
malformed file, falls back to :func:`usdemo.bvh.motion.read_rows`, which also writes the errors.

:func:`polars_rows` returns None ("use numpy") when polars is not installed, when
``USDEMO_BVH_PARSER=numpy`` is set, for files under :data:`MIN_BYTES` or rows over
:data:`MAX_COLUMNS` channels, when the header's line
endings are ones polars would count differently (a lone CR), when the first row is not
``n_channels`` single-space separated numbers, or when polars reports anything but a clean
table: a parse error, a panic, a missing value (a short row, two spaces, a blank line between
rows) or an extra field. Blank lines after the last row are dropped, as numpy drops them. The
result is then exactly what numpy would have read.

polars is imported on the first file big enough to use it; when this module imports it, it
first sets ``_RJEM_MALLOC_CONF`` (if unset) so that polars' allocator returns freed memory at
once (see :func:`_polars`).
"""
from __future__ import annotations

import importlib.util
import os
import re
import sys
from pathlib import Path

import numpy as np

#: ``numpy`` forces the numpy parser (for comparisons); anything else lets polars be used
PARSER_VARIABLE = "USDEMO_BVH_PARSER"
#: files smaller than this are left to numpy: importing polars (~0.12 s) would cost more than
#: it saves (numpy parses about 0.2 s per 38 MB)
MIN_BYTES = 4 << 20

#: more channels than this go to numpy: polars' memory grows with the columns (a row of 3e6
#: numbers took 4.8 GB against numpy's fraction of it), and real skeletons have a few hundred
MAX_COLUMNS = 4096

_ROW = re.compile(rb"[^ \t\r\n]+(?: [^ \t\r\n]+)*( ?)\r?\n?")


def available() -> bool:
    """True when polars is installed and not switched off by ``USDEMO_BVH_PARSER=numpy``."""
    if os.environ.get(PARSER_VARIABLE, "").strip().lower() == "numpy":
        return False
    return "polars" in sys.modules or importlib.util.find_spec("polars") is not None


def _polars():
    """The polars module, imported on first use (an optional extra: ``usdemo[fast]``)."""
    if "polars" not in sys.modules:
        # polars' allocator (jemalloc) keeps freed pages for 10 s by default, so a read would
        # hold the rows' size again after it is done (measured: peak RSS 6.5x the motion's
        # float64 size instead of 3.9x). Return them at once, unless the process set a policy.
        os.environ.setdefault("_RJEM_MALLOC_CONF", "dirty_decay_ms:0")
    import polars

    return polars


def _rows_start(path: Path, first_row_line: int, n_channels: int) -> tuple[int, bool] | None:
    """(lines before the first row, whether rows end in one space), or None for numpy.

    Lines are counted by LF, as polars counts them; a CR not followed by LF in the header
    would make that count differ from the hierarchy parser's, so it sends the file to numpy.
    """
    with open(path, "rb") as f:
        for _ in range(first_row_line - 1):
            line = f.readline()
            if line.count(b"\r") != (1 if line.endswith(b"\r\n") else 0):
                return None
        skipped = first_row_line - 1
        while True:
            line = f.readline()
            if not line:
                return None
            if line.strip():
                break
            if b"\r" in line.rstrip(b"\r\n") or line.count(b"\r") > 1:
                return None
            skipped += 1
    spaces = line.count(b" ")
    if not n_channels - 1 <= spaces <= n_channels:  # before the regex: a row of millions of
        return None                                 # numbers would cost it gigabytes
    m = _ROW.fullmatch(line)
    if m is None or spaces + (0 if m.group(1) else 1) != n_channels:
        return None
    return skipped, bool(m.group(1))


def polars_rows(path: str | os.PathLike, first_row_line: int, n_channels: int, *,
                min_bytes: int | None = None) -> np.ndarray | None:
    """The motion rows (F, n_channels) float64 parsed by polars, or None to use numpy.

    first_row_line: the 1-based line after the ``Frame Time:`` line (as the header parser
    reports it). min_bytes: the smallest file to use polars for (default :data:`MIN_BYTES`).
    The array is column-major (polars' layout, often without a copy); values are not checked
    for finiteness here.
    """
    path = Path(path)
    if min_bytes is None:
        min_bytes = MIN_BYTES
    if not available() or not 1 <= n_channels <= MAX_COLUMNS or path.stat().st_size < min_bytes:
        return None
    try:
        pl = _polars()
    except ImportError:  # installed but broken (e.g. a wheel for another CPU): numpy reads it
        return None
    start = _rows_start(path, first_row_line, n_channels)
    if start is None:
        return None
    skip, trailing_space = start
    schema = {f"c{i}": pl.Float64 for i in range(n_channels)}
    if trailing_space:
        schema["trailing"] = pl.String
    # polars reports a bug in itself as a PanicException, a BaseException: catch it too
    failures = (Exception, getattr(pl.exceptions, "PanicException", Exception))
    try:
        return _clean_table(pl, path, skip, schema, n_channels, trailing_space)
    except failures:  # any refusal means "let numpy read it and explain"
        return None


def _clean_table(pl, path: Path, skip: int, schema: dict, n_channels: int,
                 trailing_space: bool) -> np.ndarray | None:
    """polars' table of the rows as float64 (F, n_channels), or None unless it is clean."""
    df = pl.read_csv(path, has_header=False, separator=" ", quote_char=None, skip_lines=skip,
                     schema=schema, raise_if_empty=False)
    nulls = df.null_count().row(0)
    blank_tail = nulls[0]
    if blank_tail:  # blank lines after the last row read as all-null rows: drop only those
        if any(n != blank_tail for n in nulls[:n_channels]):
            return None
        tail = df.tail(blank_tail)
        if tail.null_count().row(0)[:n_channels] != (blank_tail,) * n_channels:
            return None
        df = df.head(df.height - blank_tail)
    elif any(nulls[:n_channels]):
        return None
    if trailing_space:
        if df["trailing"].null_count() != df.height:
            return None  # a row with more fields than the first
        df = df.drop("trailing")
    rows = df.to_numpy(order="fortran")  # polars' own column layout: no transposing copy
    return rows if rows.dtype == np.float64 else None
