"""Built-in plugin: the BVH reader (``usdemo.bvh.read_bvh``) for ``.bvh`` files."""
from __future__ import annotations

from ..bvh import read_bvh
from ..hookspecs import hookimpl
from ..records import ReaderSpec


@hookimpl
def usdemo_readers():
    return [ReaderSpec(name="bvh", extensions=(".bvh",), read=read_bvh,
                       description="BioVision Hierarchy motion capture (per-joint channel orders, "
                                   "End Sites as leaf joints; units option, default cm)")]
