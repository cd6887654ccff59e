"""The USD side of the emotion component file: the layer written and read back.

:mod:`usdemo.component.file` documents the layout and checks everything; this module only
turns a component into an ``Sdf.Layer`` and a layer back into plain Python values.
"""
from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pxr import Sdf, Vt

from ..component.file import META_KEY, PRIM_NAME, VALUE_NAMESPACE
from ..component.model import EmotionComponent
from ..errors import OutputError
from .stage_util import export_layer, from_usd_value, read_layer, to_usd_dict, to_usd_value


def _attr_name(key: str) -> str:
    if Sdf.Path.IsValidIdentifier(key):
        return VALUE_NAMESPACE + key
    clean = re.sub(r"[^A-Za-z0-9_]", "_", key)
    if not clean or clean[0].isdigit():
        clean = "_" + clean
    return VALUE_NAMESPACE + clean


def component_layer(component: EmotionComponent, *, extra: str | None = None,
                    provenance: Mapping[str, Any] | None = None) -> Sdf.Layer:
    """An anonymous layer holding ``component``; ``extra``: its extras as JSON text."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    meta: dict[str, Any] = {
        "formatVersion": int(component.format_version),
        "estimator": component.estimator,
        "estimatorVersion": str(component.estimator_version),
        "frameRatio": float(component.frame_ratio),
        "params": to_usd_dict(dict(component.params)),
        "sources": to_usd_value([dict(s) for s in component.sources]) if component.sources else {},
        "fallbacks": to_usd_value([dict(f) for f in component.fallbacks]) if component.fallbacks else {},
    }
    if extra is not None:
        meta["extra"] = extra
    data: dict[str, Any] = {META_KEY: meta}
    if provenance:
        data["usdemo"] = to_usd_dict(dict(provenance))
    layer.customLayerData = data
    prim = Sdf.PrimSpec(layer, PRIM_NAME, Sdf.SpecifierDef, "Scope")
    layer.defaultPrim = PRIM_NAME
    # A component holds no geometry and its values are unit-free (ratios, joint-local
    # rotations); these are authored only because stage validators require them of any layer.
    layer.pseudoRoot.SetInfo("upAxis", "Y")
    layer.pseudoRoot.SetInfo("metersPerUnit", 0.01)
    joints = Sdf.AttributeSpec(prim, "joints", Sdf.ValueTypeNames.StringArray, Sdf.VariabilityUniform)
    joints.default = Vt.StringArray(list(component.joints))
    used: dict[str, str] = {}
    for key, arr in component.values.items():
        name = _attr_name(key)
        if name in used or name == "joints":
            raise OutputError(f"component values {used.get(name)!r} and {key!r} would share the "
                              f"attribute {name!r}; rename one")
        used[name] = key
        a = Sdf.AttributeSpec(prim, name, Sdf.ValueTypeNames.DoubleArray, Sdf.VariabilityUniform)
        a.default = Vt.DoubleArray.FromNumpy(np.ascontiguousarray(arr, dtype=np.float64).ravel())
        custom: dict[str, Any] = {}
        if arr.ndim > 1:
            custom["shape"] = Vt.Int64Array([int(n) for n in arr.shape])
        if name != VALUE_NAMESPACE + key:
            custom["name"] = key
        if custom:
            a.customData = custom
    return layer


def write_component_layer(component: EmotionComponent, path: str | os.PathLike, *, extra: str | None = None,
                          provenance: Mapping[str, Any] | None = None) -> None:
    """Export :func:`component_layer` to ``path`` (OutputError naming it when USD cannot)."""
    export_layer(component_layer(component, extra=extra, provenance=provenance), path, "the component layer")


@dataclass(frozen=True)
class ComponentLayer:
    """What a component file holds, as plain values.

    meta: customLayerData's component dictionary (None when there is none); prim_name: the
    default prim's name; attributes: name -> (default value or None, customData dict) of that
    prim's attributes, None when the prim is missing (or when not read).
    """

    meta: Any
    prim_name: str
    attributes: dict[str, tuple[Any, dict[str, Any]]] | None


def read_component_layer(path: str | os.PathLike, *, values: bool = True) -> ComponentLayer:
    """The component metadata and (``values``) attributes of the layer in ``path``."""
    layer = read_layer(path)
    meta = dict(layer.customLayerData).get(META_KEY)
    if isinstance(meta, Mapping):
        meta = from_usd_value(dict(meta))
    prim_name = layer.defaultPrim or PRIM_NAME
    attrs = None
    prim = layer.GetPrimAtPath("/" + prim_name) if values else None
    if prim is not None:
        attrs = {a.name: (a.default, from_usd_value(dict(a.customData))) for a in prim.attributes}
    return ComponentLayer(meta=meta, prim_name=prim_name, attributes=attrs)
