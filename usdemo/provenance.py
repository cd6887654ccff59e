"""Provenance recorded in every layer usdemo writes (customLayerData ``usdemo``).

Deterministic by design: no timestamps or host names, so the same command on the same inputs
gives byte-identical files.
"""
from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Iterable, Mapping
from typing import Any

from . import __version__
from .atomic import sha256_file


def source_entry(path: str | os.PathLike, role: str | None = None, *,
                 sha256: str | None = None) -> dict[str, str]:
    """``{"path": ..., "sha256": ...}`` (plus ``role`` when given) for one input file; the file
    is hashed unless its ``sha256`` (hex) is given."""
    entry = {"path": os.fspath(path), "sha256": sha256 or sha256_file(path)}
    if role:
        entry["role"] = role
    return entry


def command_line(argv: Iterable[str] | None = None) -> str:
    """The command as a shell would take it, ``usdemo`` for the program name."""
    args = list(sys.argv[1:] if argv is None else argv)
    return shlex.join(["usdemo", *args])


def make_provenance(sources: Iterable[Mapping[str, str]] = (), *, argv: Iterable[str] | None = None,
                    **extra: Any) -> dict[str, Any]:
    """The ``usdemo`` dictionary for customLayerData: version, command, sources, and ``extra``."""
    out: dict[str, Any] = {"version": __version__, "command": command_line(argv),
                           "sources": [dict(s) for s in sources]}
    out.update({k: v for k, v in extra.items() if v is not None})
    return out
