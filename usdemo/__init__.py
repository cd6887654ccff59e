"""usdemo: give character animation an emotion, as UsdSkel animation layers.

Public API (imports are light: pxr is loaded only when a USD file is read or written)::

    clip = usdemo.read_clip("walk.bvh")
    component = usdemo.extract(neutral, emotional)          # default estimator: variance-bbox
    tired_run = usdemo.apply(component, run, intensity=1.0)
    usdemo.write_clip(tired_run, "tired_run.usda")
"""
from __future__ import annotations

__version__ = "0.1.0"

from .hookspecs import hookimpl  # noqa: E402
from .clip import Clip, ClipSource, Skeleton  # noqa: E402
from .errors import UsdemoError  # noqa: E402

__all__ = ["Clip", "ClipSource", "Skeleton", "UsdemoError", "hookimpl", "read_clip", "write_clip",
           "extract", "apply", "transfer", "__version__"]


def __getattr__(name: str):
    if name in ("read_clip", "write_clip", "extract", "apply", "transfer"):
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module 'usdemo' has no attribute {name!r}")
