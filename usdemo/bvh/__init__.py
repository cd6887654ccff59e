"""The BVH reader: HIERARCHY/MOTION text to a :class:`~usdemo.clip.Clip`.

Modules, one job each: :mod:`.tokens` (line/column token stream), :mod:`.hierarchy` (the
joint tree), :mod:`.motion` (the MOTION header and bulk row parsing, with line-precise
diagnostics), :mod:`.euler` (rotation channels to quaternions), :mod:`.convert` (to a Clip),
:mod:`.reader` (``read_bvh``, options, warnings).
"""
from __future__ import annotations

from .reader import UNITS, BvhWarning, read_bvh

__all__ = ["UNITS", "BvhWarning", "read_bvh"]
