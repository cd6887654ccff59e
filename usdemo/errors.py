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
        where = ""
        if self.path is not None:
            where = self.path
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        return where + self.message


class InputError(UsdemoError):
    """A file could not be read as what it claims to be."""


class PluginError(UsdemoError):
    """A plugin is missing, unknown, conflicting or malformed."""


class OutputError(UsdemoError):
    """An output cannot be written where asked (exists, equals an input, ...)."""


class UsdemoWarning(UserWarning):
    """A recoverable problem worth telling the user (the CLI prints ``usdemo: warning: ...``)."""
