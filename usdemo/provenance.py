"""Provenance recorded in every layer usdemo writes (customLayerData ``usdemo``).

Deterministic by design: no timestamps or host names, so the same command on the same inputs
gives byte-identical files.
"""
from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from . import __version__
from .atomic import sha256_file

if TYPE_CHECKING:
    from .component.model import EmotionComponent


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


def component_summary(component: "EmotionComponent", *, path: str | os.PathLike | None = None,
                      sha256: str | None = None, include_values: bool = False) -> dict[str, Any]:
    """What an output layer records about the component it was made with (JSON-able).

    ``path``: the component file, recorded with its SHA-256 (``sha256``, or read from ``path``);
    ``include_values`` embeds the per-joint values instead (``transfer`` without ``--component-out``).
    """
    out: dict[str, Any] = {"estimator": component.estimator, "estimatorVersion": component.estimator_version,
                           "frameRatio": component.frame_ratio,
                           "sources": [dict(s) for s in component.sources]}
    if component.fallbacks:
        out["fallbacks"] = [dict(f) for f in component.fallbacks]
    if path is not None:
        out["path"] = os.fspath(path)
        out["sha256"] = sha256 or sha256_file(path)
    if include_values:
        out["joints"] = list(component.joints)
        out["values"] = {k: v.ravel().tolist() for k, v in component.values.items()}
        shapes = {k: list(v.shape) for k, v in component.values.items() if v.ndim > 1}
        if shapes:
            out["shapes"] = shapes
    return out
