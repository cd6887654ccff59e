"""JSON and TOML text from a user's file, parsed with every failure an InputError at a line.

:mod:`json` and :mod:`tomllib` report syntax errors with a position, but two inputs escape
them as bare Python exceptions: nesting deeper than the interpreter's recursion limit
(``[[[[...`` 100,000 deep raises RecursionError) and integers longer than Python's
4,300-digit conversion limit (ValueError). Both are caught here and reported at the line and
column where they start: digits over :data:`MAX_DIGITS`, nesting over :data:`MAX_DEPTH` levels
(a nesting the parser accepts is accepted: the limit only places the error).
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .errors import InputError

#: deepest nesting of arrays/tables/objects accepted (far beyond any real file)
MAX_DEPTH = 200
#: longest run of digits in one integer (Python's own conversion limit, 4,300 by default)
MAX_DIGITS = sys.get_int_max_str_digits() or 4300

_LONG_DIGITS = re.compile(r"\d{%d,}" % (MAX_DIGITS + 1))
_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def position(text: str, offset: int) -> tuple[int, int]:
    """1-based (line, column) of character ``offset`` in ``text`` (universal newlines)."""
    head = text[:offset]
    line = head.count("\n") + head.count("\r") - head.count("\r\n") + 1
    start = max(head.rfind("\n"), head.rfind("\r")) + 1
    return line, offset - start + 1


def too_deep(text: str, limit: int = MAX_DEPTH, comments: bool = False) -> int | None:
    """The offset of the first bracket that opens level ``limit + 1`` (``[`` or ``{``, outside
    strings; ``#`` comments skipped when ``comments``), or None. A scan of the error path."""
    depth, i, n = 0, 0, len(text)
    while i < n:
        ch = text[i]
        if ch in "[{":
            depth += 1
            if depth > limit:
                return i
        elif ch in "]}":
            depth -= 1
        elif ch == '"' or ch == "'":
            j = i + 1
            while j < n and text[j] != ch and text[j] != "\n":
                j += 2 if ch == '"' and text[j] == "\\" else 1
            i = j
        elif ch == "#" and comments:
            j = text.find("\n", i)
            i = n if j < 0 else j
        i += 1
    return None


def _limits_error(text: str, path: str | Path, what: str, comments: bool) -> InputError:
    """The InputError for a number too long or nesting too deep in ``text``."""
    m = _LONG_DIGITS.search(text)
    if m is not None:
        line, col = position(text, m.start())
        return InputError(f"a number with {len(m.group())} digits in the {what}; at most {MAX_DIGITS} "
                          "are accepted", path=path, line=line, column=col)
    at = too_deep(text, comments=comments)
    if at is not None:
        line, col = position(text, at)
        return InputError(f"arrays or tables nested more than {MAX_DEPTH} deep in the {what}; "
                          f"expected at most {MAX_DEPTH} levels", path=path, line=line, column=col)
    return InputError(f"the {what} is too deeply nested or holds a number too long to read", path=path)


def load_json(text: str, path: str | Path, what: str = "JSON file") -> Any:
    """``json.loads(text)``; any failure an InputError at its line and column in ``path``."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON: {exc.msg}", path=path, line=exc.lineno, column=exc.colno) from None
    except (RecursionError, ValueError):
        raise _limits_error(text, path, what, comments=False) from None


def load_toml(text: str, path: str | Path, what: str = "TOML file") -> dict[str, Any]:
    """``tomllib.loads(text)``; any failure an InputError at its line and column in ``path``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _TOML_AT.search(msg)
        line = col = None
        if m:
            line, col = int(m.group(1)), int(m.group(2))
            msg = msg[:m.start()]
        raise InputError(f"not valid TOML: {msg}", path=path, line=line, column=col) from None
    except (RecursionError, ValueError):
        raise _limits_error(text, path, what, comments=True) from None
