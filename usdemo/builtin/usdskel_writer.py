"""Built-in writer ``usdskel``: UsdSkel animation layers (.usda text, .usdc / .usd crate).

The pxr-heavy code lives in :mod:`usdemo.usd.writer`, imported only when a layer is written,
so that listing plugins stays light.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..clip import Clip
from ..hookspecs import hookimpl
from ..records import WriterSpec
from ..usd.formats import LAYER_EXTENSIONS



def write(clip: Clip, path: Path, options: Mapping[str, Any]) -> None:
    from ..usd.writer import write_usdskel
    write_usdskel(clip, path, options)


@hookimpl
def usdemo_writers():
    return [WriterSpec(name="usdskel", extensions=LAYER_EXTENSIONS, write=write,
                       description="UsdSkel animation layer: SkelRoot, Skeleton, SkelAnimation")]
