"""A token stream over the text head of a BVH file (HIERARCHY and the MOTION header).

Lines are counted as Python's universal newlines split them (``\\n``, ``\\r\\n`` and a lone
``\\r`` each end one line), so CRLF, LF and mixed files number their lines as editors do.
Tokens are runs of non-blank characters, with ``{`` and ``}`` always tokens of their own
(``Hips{`` is ``Hips`` then ``{``). Line and column numbers are 1-based.
"""
from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass
from typing import IO

from ..errors import InputError

_TOKEN = re.compile(r"[{}]|[^\s{}]+")
#: A decimal number as BVH writers print them: ``-1``, ``.0083333``, ``2e-007``, ``1.``.
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_INTEGER = re.compile(r"[-+]?\d+")
#: largest count a BVH header may give (channels per joint, frames): far past any real file,
#: small enough that nothing sized from it can overflow
MAX_COUNT = 2**31 - 1


@dataclass(frozen=True)
class Token:
    text: str
    line: int
    column: int


class TokenStream:
    """Tokens read line by line from a text file object, with one line of lookahead.

    ``path`` is used in error messages. ``line`` is the number of the last line read.
    """

    def __init__(self, f: IO[str], path: str):
        self._f = f
        self.path = path
        self.line = 0
        self._buf: deque[Token] = deque()
        self._eof = False

    def _fill(self) -> bool:
        while not self._buf:
            if self._eof:
                return False
            text = self._f.readline()
            if text == "":
                self._eof = True
                return False
            self.line += 1
            self._buf.extend(Token(m.group(), self.line, m.start() + 1) for m in _TOKEN.finditer(text))
        return True

    def peek(self) -> Token | None:
        """The next token, or None at the end of the file."""
        return self._buf[0] if self._fill() else None

    def next(self, expected: str) -> Token:
        """The next token; at the end of the file an InputError saying ``expected`` was expected."""
        if not self._fill():
            raise self.error(f"expected {expected}, found the end of the file", line=self.line + 1)
        return self._buf.popleft()

    def rest_of_line(self, line: int) -> list[Token]:
        """Take the tokens still buffered from ``line`` (the current line), up to a ``{``."""
        out = []
        while self._buf and self._buf[0].line == line and self._buf[0].text != "{":
            out.append(self._buf.popleft())
        return out

    def line_is_done(self) -> bool:
        """True when no token of the current line is left in the buffer."""
        return not self._buf

    def error(self, message: str, token: Token | None = None, *, line: int | None = None,
              column: int | None = None) -> InputError:
        if token is not None:
            line, column = token.line, token.column
        return InputError(message, path=self.path, line=line, column=column)

    # -- typed tokens ----------------------------------------------------------------------
    def expect(self, word: str, what: str | None = None) -> Token:
        """The next token, which must be ``word`` (compared case-insensitively)."""
        tok = self.next(what or repr(word))
        if tok.text.upper() != word.upper():
            raise self.error(f"expected {what or repr(word)}, found {tok.text!r}", tok)
        return tok

    def number(self, what: str) -> float:
        """The next token as a finite float; ``what`` names it in the error message."""
        tok = self.next(what)
        if not NUMBER.fullmatch(tok.text):
            raise self.error(f"expected {what} (a number), found {shorten(tok.text)!r}", tok)
        value = float(tok.text)
        if not math.isfinite(value):
            raise self.error(f"{what} {tok.text!r} overflows a 64-bit float", tok)
        return value

    def integer(self, what: str, largest: int = MAX_COUNT) -> int:
        """The next token as an integer from 0 to ``largest``."""
        tok = self.next(what)
        if not _INTEGER.fullmatch(tok.text) or tok.text.startswith("-"):
            raise self.error(f"expected {what} (a whole number >= 0), found {shorten(tok.text)!r}", tok)
        value = parse_count(tok.text, largest)
        if value is None:
            raise self.error(f"{what} {shorten(tok.text)} is too large; expected at most {largest}", tok)
        return value


def shorten(text: str, limit: int = 40) -> str:
    """``text`` cut to ``limit`` characters for a one-line message."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def parse_count(text: str, largest: int) -> int | None:
    """``int(text)`` for a run of digits (optional sign) when it is at most ``largest``; None when
    it is larger (checked on the digits first: Python refuses to convert over 4,300 of them)."""
    digits = text.lstrip("+-").lstrip("0") or "0"
    if len(digits) > len(str(largest)):
        return None
    value = int(digits)
    return value if value <= largest else None
