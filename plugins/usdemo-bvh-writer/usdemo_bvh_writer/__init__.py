"""usdemo-bvh-writer: write clips back to BVH, so pipelines built on BVH tools can use usdemo.

A usdemo plugin distribution, registered through the ``usdemo`` entry-point group (see this
folder's pyproject.toml). It provides one writer, ``bvh``, chosen by the ``.bvh`` extension
of ``-o`` in every command that writes::

    usdemo convert walk.usda -o walk.bvh
    usdemo transfer walk.bvh tired_walk.bvh run.bvh -o tired_run.bvh

Conventions are in :mod:`usdemo_bvh_writer.writer` and :mod:`usdemo_bvh_writer.layout`. Only
usdemo's public API is imported, so this package is a template for writer plugins.
"""
from __future__ import annotations

import usdemo
from usdemo.records import WriterSpec

from .writer import write_bvh

__version__ = "0.1.0"

__all__ = ["write_bvh", "usdemo_writers"]


@usdemo.hookimpl
def usdemo_writers():
    return [WriterSpec(name="bvh", extensions=(".bvh",), write=write_bvh,
                       description="BioVision Hierarchy (channel orders and End Sites kept from BVH "
                                   "input, ZXY otherwise; centimetres)")]
