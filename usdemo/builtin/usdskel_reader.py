"""Built-in plugin: the UsdSkel reader (``usdemo.usd.reader``) for .usda/.usdc/.usd/.usdz."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..hookspecs import hookimpl
from ..records import ReaderSpec
from ..usd.formats import READ_EXTENSIONS



def _read(path: Path, options: Mapping[str, Any]):
    from ..usd.reader import read_usdskel  # pxr is imported only when a USD file is read
    return read_usdskel(path, options)


@hookimpl
def usdemo_readers():
    return [ReaderSpec(name="usdskel", extensions=READ_EXTENSIONS, read=_read,
                       description="UsdSkel: the animation a Skeleton plays (option skeleton=PRIM_PATH "
                                   "when a stage has several)")]
