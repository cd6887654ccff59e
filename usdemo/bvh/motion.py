"""The MOTION section of a BVH file: the ``Frames:`` / ``Frame Time:`` header and the rows.

The rows are parsed in bulk by numpy's C text reader (``np.loadtxt`` on the open file, from
the first row on): one call, no Python loop over frames, and nothing is allocated from the
``Frames:`` header (a file claiming ``Frames: 999999999`` costs only what its rows cost).
numpy's reader already refuses the malformed cases (a row with another count, a token that
is not a number, numbers run together such as ``0.0-7.5``) but its messages count rows, not
file lines; so on any failure the file is scanned again, line by line, by :func:`diagnose`,
which names the first bad line and column. That slow scan runs only for broken files.

Measured on numpy 2.4 (benchmarks/bench_bvh.py, 20,000 x 183 numbers): ``np.loadtxt`` is the
fastest numpy parser; ``np.fromstring(rows, sep=" ")`` takes ~1.3x as long and
``np.array(rows.split(), float)`` ~1.9x, and neither releases the GIL. With the ``fast`` extra
the reader first tries polars (:mod:`usdemo.bvh.fast_rows`, ~0.4x), and comes here otherwise.
"""
from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from ..errors import InputError
from .tokens import MAX_COUNT, NUMBER, Token, TokenStream, shorten, parse_count

_NONFINITE = re.compile(r"[-+]?(?:nan|inf|infinity)", re.IGNORECASE)
_GLUED = re.compile(r"[-+]?[0-9.]+(?:[eE][-+]?\d+)?(?:[-+][0-9.]+(?:[eE][-+]?\d+)?)+")
_SPACE = re.compile(r"\S+")


@dataclass(frozen=True)
class MotionHeader:
    """``frames`` as the header claims it (line ``frames_line``), ``frame_time`` in seconds,
    and ``first_row_line``, the line the rows start on."""

    frames: int
    frames_line: int
    frame_time: float
    first_row_line: int
    frame_rate: float = 0.0

    def __post_init__(self) -> None:
        if not self.frame_rate:
            object.__setattr__(self, "frame_rate", 1.0 / self.frame_time)


#: Rates a capture is really recorded at: whole frames per second and the NTSC 1000/1001 ones.
_CLEAN_RATES = np.array(sorted({float(n) for n in range(1, 1001)}
                               | {n * 1000.0 / 1001.0 for n in (24, 30, 48, 60, 120, 240)}))


def frame_rate_from_text(text: str) -> float:
    """Frames per second from a ``Frame Time:`` value as written.

    Writers print the frame time rounded (``0.0333333`` for 1/30 s), so ``1 / value`` is off by
    that rounding (30.00003 fps), which every USD viewer would then show. The written digits say
    how far the true value can be: half a unit of the last digit. When a clean rate (a whole
    number, or an NTSC n*1000/1001) has its frame time within that distance, that rate is the
    one the file means and is returned; otherwise ``1 / value`` exactly (0.0417083750417 stays
    23.97600...).
    """
    value = float(text)
    mantissa, _, exponent = text.lower().partition("e")
    decimals = len(mantissa.partition(".")[2]) - (int(exponent) if exponent else 0)
    half_unit = 0.5 * 10.0 ** (-decimals)
    times = 1.0 / _CLEAN_RATES
    close = np.abs(times - value) <= half_unit * (1 + 1e-9)
    if not np.any(close):
        return 1.0 / value
    best = np.argmin(np.where(close, np.abs(times - value), np.inf))
    return float(_CLEAN_RATES[best])


def _header_line(ts: TokenStream, label: str, pattern: str) -> tuple[str, Token]:
    tok = ts.next(f"'{label}'")
    toks = [tok] + ts.rest_of_line(tok.line)
    if not ts.line_is_done():  # a '{' on the line
        toks.append(ts.next("'{'"))
    text = " ".join(t.text for t in toks)
    m = re.fullmatch(pattern + r"\s*:\s*(\S+)", text, re.IGNORECASE)
    if m is None:
        raise ts.error(f"expected '{label} <value>', found {text!r}", tok)
    return m.group(1), toks[-1]


def parse_motion_header(ts: TokenStream) -> MotionHeader:
    """After the ``MOTION`` keyword: the ``Frames:`` and ``Frame Time:`` lines.

    Leaves the stream's file positioned at the start of the first row.
    """
    if not ts.line_is_done():
        extra = ts.next("the end of the MOTION line")
        raise ts.error(f"expected nothing after MOTION on its line, found {extra.text!r}", extra)
    value, tok = _header_line(ts, "Frames:", r"Frames")
    if not re.fullmatch(r"\+?\d+", value):
        raise ts.error(f"expected a whole number of frames after 'Frames:', found {shorten(value)!r}", tok)
    frames = parse_count(value, MAX_COUNT)
    if frames is None:
        raise ts.error(f"'Frames: {shorten(value)}' is too large; expected at most {MAX_COUNT}", tok)
    frames_line = tok.line
    value, tok = _header_line(ts, "Frame Time:", r"Frame\s*Time")
    if not NUMBER.fullmatch(value) or not (math.isfinite(float(value)) and float(value) > 0) \
            or len(value.lower().partition("e")[2].lstrip("+-")) > 4:
        raise ts.error(f"expected a positive frame time in seconds after 'Frame Time:', found "
                       f"{shorten(value)!r}", tok)
    return MotionHeader(frames, frames_line, float(value), ts.line + 1, frame_rate_from_text(value))


def read_rows(f: IO[str], n_channels: int, header: MotionHeader, path: str | Path) -> np.ndarray:
    """All motion rows from ``f`` (positioned at the first row): (F, n_channels) float64.

    Blank lines are skipped. Any malformed row raises the InputError :func:`diagnose` builds.
    """
    try:
        # find the first row ourselves: np.loadtxt warns on an empty input, and silencing
        # that with warnings.catch_warnings would not be thread-safe
        for first in f:
            if first.strip():
                break
        else:
            return np.empty((0, n_channels))
        if len(first.split(None, n_channels)) != n_channels:
            # a first row of the wrong length (one row of millions of numbers) is refused before
            # np.loadtxt parses it whole (the split stops after n_channels + 1 tokens)
            raise diagnose(path, header, n_channels, None)
        rows = np.loadtxt(itertools.chain([first], f), dtype=np.float64, comments=None, ndmin=2)
    except (ValueError, UnicodeDecodeError) as exc:
        raise diagnose(path, header, n_channels, exc) from None
    if rows.shape[1] != n_channels or not np.isfinite(rows).all():
        raise diagnose(path, header, n_channels, None)
    return rows


_WHITESPACE = np.frombuffer(b" \t\n\r\v\f", dtype=np.uint8)


def count_tokens(text: str) -> int:
    """The number of whitespace-separated tokens in ``text`` (vectorised: no Python object per
    token, so a row of millions of numbers costs a few bytes per character)."""
    b = np.frombuffer(text.encode("utf-8", "replace"), dtype=np.uint8)
    if b.size == 0:
        return 0
    space = np.isin(b, _WHITESPACE)
    starts = ~space
    starts[1:] &= space[:-1]
    return int(np.count_nonzero(starts))


def _token_problem(tok: str) -> str | None:
    if _NONFINITE.fullmatch(tok):
        return f"non-finite value {tok!r}; expected a finite number"
    if NUMBER.fullmatch(tok):
        if not math.isfinite(float(tok)):
            return f"{tok!r} overflows a 64-bit float; expected a finite number"
        return None
    if _GLUED.fullmatch(tok):
        return f"numbers run together in {tok!r}; expected whitespace between numbers"
    return f"expected a number, found {tok!r}"


def _lines_from(path: str | Path, first_line: int):
    with open(path, encoding="utf-8-sig", errors="replace", newline=None) as f:
        for lineno, text in enumerate(f, start=1):
            if lineno >= first_line:
                yield lineno, text


_ROW = re.compile(r"\s*(?:%s\s+)*(?:%s)?\s*" % (NUMBER.pattern, NUMBER.pattern))


def diagnose(path: str | Path, header: MotionHeader, n_channels: int,
             cause: Exception | None) -> InputError:
    """The InputError for the first bad motion row (line by line; error path only).

    A row is checked at C speed (a token count, one regular expression over the row, ``float``
    mapped over its tokens); only the row found bad is looked at token by token, and only up to
    its ``n_channels + 1``-th token, so the scan stays within a few times np.loadtxt's time.
    """
    for lineno, text in _lines_from(path, header.first_row_line):
        head = text.split(None, n_channels)  # at most n_channels + 1 tokens
        if not head:
            continue
        if len(head) == n_channels and _ROW.fullmatch(text) and all(map(math.isfinite, map(float, head))):
            continue
        n = len(head) if len(head) <= n_channels else len(text.split()) if len(text) < 1 << 20 \
            else count_tokens(text)
        for k, m in enumerate(_SPACE.finditer(text)):
            if k > n_channels:
                break
            problem = _token_problem(m.group())
            if problem is not None:
                return InputError(problem, path=path, line=lineno, column=m.start() + 1)
            if k == n_channels:
                return InputError(f"expected {n_channels} numbers on this motion row (one per channel), "
                                  f"found {n}", path=path, line=lineno, column=m.start() + 1)
        return InputError(f"expected {n_channels} numbers on this motion row (one per channel), found {n} "
                          "(truncated row?)", path=path, line=lineno)
    detail = f": {cause}" if cause is not None else ""
    return InputError(f"cannot parse the motion rows{detail}", path=path, line=header.first_row_line)


def last_row_line(path: str | Path, header: MotionHeader) -> int:
    """The line number of the last non-blank motion row (or the line before the rows)."""
    last = header.first_row_line - 1
    for lineno, text in _lines_from(path, header.first_row_line):
        if text.strip():
            last = lineno
    return last
