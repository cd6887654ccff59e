"""The USD side of the carry layer: a CarryModel as an ``Sdf.Layer`` and back.

:mod:`usdemo.carry.layer` documents the layout and checks what is read; pxr is imported here only.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from pxr import Sdf, Vt

from .stage_util import export_layer, from_usd_value, read_layer, to_usd_dict


def write_layer(meta_key: str, prim_name: str, meta: Mapping[str, Any], provenance: Mapping[str, Any],
                joints: list[str], arrays: Mapping[str, np.ndarray], path: str | os.PathLike) -> None:
    """Export a layer whose customLayerData holds ``meta`` (under ``meta_key``) and ``provenance``
    (under ``usdemo``), with a Scope ``prim_name`` holding ``joints`` and each array (flattened,
    its shape in customData)."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.customLayerData = {meta_key: to_usd_dict(dict(meta)), "usdemo": to_usd_dict(dict(provenance))}
    prim = Sdf.PrimSpec(layer, prim_name, Sdf.SpecifierDef, "Scope")
    layer.defaultPrim = prim_name
    a = Sdf.AttributeSpec(prim, "joints", Sdf.ValueTypeNames.StringArray, Sdf.VariabilityUniform)
    a.default = Vt.StringArray(list(joints))
    for name, arr in arrays.items():
        a = Sdf.AttributeSpec(prim, name, Sdf.ValueTypeNames.DoubleArray, Sdf.VariabilityUniform)
        a.default = Vt.DoubleArray.FromNumpy(np.ascontiguousarray(arr, dtype=np.float64).ravel())
        a.customData = {"shape": Vt.Int64Array([int(n) for n in np.shape(arr)])}
    export_layer(layer, path, "the carry layer")


def read_layer_values(path: str | os.PathLike, meta_key: str
                      ) -> tuple[Any, Any, str, dict[str, tuple[Any, dict[str, Any]]] | None]:
    """(meta under ``meta_key`` or None, provenance or None, default prim name, that prim's
    attributes name -> (default, customData) or None when it is missing)."""
    layer = read_layer(path)
    data = dict(layer.customLayerData)
    meta = from_usd_value(dict(data[meta_key])) if isinstance(data.get(meta_key), Mapping) else None
    prov = from_usd_value(dict(data["usdemo"])) if isinstance(data.get("usdemo"), Mapping) else None
    name = layer.defaultPrim or ""
    prim = layer.GetPrimAtPath("/" + name) if name else None
    attrs = None
    if prim is not None:
        attrs = {a.name: (a.default, from_usd_value(dict(a.customData))) for a in prim.attributes}
    return meta, prov, name, attrs
