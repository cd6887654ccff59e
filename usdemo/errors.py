"""Exceptions that the command line turns into one-line messages and exit codes.

Every error a user can cause (bad input, bad option, refused output) is a ``UsdemoError``.
The CLI prints ``usdemo: error: <message>`` and exits with ``exit_code``; anything else is a
bug and shows a traceback.
"""
from __future__ import annotations

import os


class UsdemoError(Exception):
    """An error caused by input or options, reported without a traceback.

    ``path``, ``line`` and ``column`` (1-based) locate the problem when it is in a file.
    """

    exit_code = 1

    def __init__(self, message: str, *, path: str | os.PathLike | None = None,
                 line: int | None = None, column: int | None = None):
        self.message = message
        self.path = os.fspath(path) if path is not None else None
        self.line = line
        self.column = column
        super().__init__(self.__str__())

    def __str__(self) -> str:
        return _printable(self.location()) + one_line(self.message)

    def location(self) -> str:
        """``path:line:column: `` (what is known of it), or empty."""
        where = ""
        if self.path is not None:
            where = self.path
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        return where


#: longest message (without its path and position) an error prints; the rest is cut
MAX_MESSAGE = 300


def _printable(text: str) -> str:
    """``text`` with control characters (a newline or NUL in a file name) shown escaped."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def one_line(message: str, limit: int = MAX_MESSAGE) -> str:
    """``message`` as one line of at most ``limit`` characters: its first line (a library's
    multi-line report starts with the cause), control characters shown escaped, the rest cut."""
    lines = [ln.strip() for ln in message.replace("\r\n", "\n").replace("\r", "\n").split("\n")]
    lines = [ln for ln in lines if ln]
    text = lines[0] if lines else ""
    if len(lines) > 1:
        text += " (...)"
    text = _printable(text)
    if len(text) > limit:
        text = text[:limit - 6] + " (...)"
    return text


class InputError(UsdemoError):
    """A file could not be read as what it claims to be."""


class PluginError(UsdemoError):
    """A plugin is missing, unknown, conflicting or malformed."""


class OutputError(UsdemoError):
    """An output cannot be written where asked (exists, equals an input, ...)."""


class UsdemoWarning(UserWarning):
    """A recoverable problem worth telling the user (the CLI prints ``usdemo: warning: ...``)."""
