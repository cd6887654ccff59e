"""Imported once by the process pool's fork server, so that every worker forked from it starts warm.

It loads what every task needs (pxr, the readers, writers and estimators, the component file
format) and builds the plugin host; a forked worker then reads its first clip without paying
for the imports (about a second on a loaded two-core machine). Importing it has no other effect.
"""
from __future__ import annotations

from .. import api, emotion_transfer  # noqa: F401
from ..component import file  # noqa: F401
from ..plugins import get_host
from . import tasks  # noqa: F401

get_host()
try:  # pxr is what the USD readers and writer import on first use
    from pxr import Sdf, Usd, UsdSkel  # noqa: F401

    from ..usd import writer  # noqa: F401
except ImportError:  # pragma: no cover - usd-core is a dependency
    pass
