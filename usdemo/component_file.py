"""The emotion component file (``*.emotion.usda``): an EmotionComponent as a small USD layer.

Readable with ``usdcat`` and read back exactly (float64 values, ints, bools and strings keep
their types)::

    #usda 1.0
    (
        customLayerData = {
            dictionary usdemo = { string command = "usdemo extract ..."; string version = "0.1.0" }
            dictionary usdemoEmotionComponent = {
                string estimator = "variance-bbox"
                string estimatorVersion = "1"
                int formatVersion = 1
                double frameRatio = 1.25
                dictionary params = { double epsilon = 0.001 }
                dictionary sources = { dictionary "0" = { string path = ...; string role = "neutral"; string sha256 = ... } }
                dictionary fallbacks = { dictionary "0" = { string joint = "LeftLeg"; string quantity = "beta"; string reason = ... } }
                string extra = "{...}"          # JSON: the estimator's free-form extras
            }
        }
        defaultPrim = "EmotionComponent"
        metersPerUnit = 0.01                # inert: only so that stage validators pass
        upAxis = "Y"
    )
    def Scope "EmotionComponent"
    {
        uniform string[] joints = ["Hips", "Spine", ...]
        uniform double[] values:alpha = [...]                       # a (J,) value
        uniform double[] values:axes = [...] ( customData = { int64[] shape = [22, 2, 3] } )
    }

Per-joint values live in ``values:<name>`` attributes, flattened in C order when their rank
is above 1; a name that is not a USD identifier is sanitised and the original kept in the
attribute's ``customData["name"]``. Lists of records (sources, fallbacks) are dictionaries
keyed by their position ("0", "1", ...), because USD dictionaries hold no lists of dictionaries.
"""
from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_output
from .emotion import FORMAT_VERSION, EmotionComponent
from .errors import InputError, OutputError, UsdemoError

PRIM_NAME = "EmotionComponent"
META_KEY = "usdemoEmotionComponent"
VALUE_NAMESPACE = "values:"
USD_SUFFIXES = (".usda", ".usdc", ".usd")
_HEAD_BYTES = 256 * 1024


# -- conversion between JSON-like Python values and USD dictionary values ----------------------
def _to_usd(value: Any, where: str) -> Any:
    from pxr import Vt

    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, Mapping):
        return {str(k): _to_usd(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(np.asarray(value).tolist()) if isinstance(value, np.ndarray) else list(value)
        if all(isinstance(v, str) for v in items):
            return Vt.StringArray(items)
        if all(isinstance(v, bool) for v in items):
            return Vt.BoolArray(items)
        if all(isinstance(v, int) and not isinstance(v, bool) for v in items):
            return Vt.Int64Array(items)
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
            return Vt.DoubleArray([float(v) for v in items])
        if all(isinstance(v, Mapping) for v in items):
            return {str(i): _to_usd(v, f"{where}[{i}]") for i, v in enumerate(items)}
    raise OutputError(f"cannot store {where} = {value!r} in a component file "
                      "(supported: strings, numbers, bools, lists of them, dictionaries)")


def _from_usd(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _from_usd(v) for k, v in value.items()}
    if isinstance(value, (bool, str, int, float)):
        return value
    try:  # Vt arrays
        return list(value)
    except TypeError:
        return value


def _records(d: Mapping[str, Any] | None, what: str, path: Path) -> list[dict[str, Any]]:
    if not d:
        return []
    try:
        keys = sorted(d, key=int)
    except ValueError:
        raise InputError(f"component {what} must be keyed 0, 1, ...; found keys {sorted(d)}", path=path) from None
    return [_from_usd(d[k]) for k in keys]


def _attr_name(key: str) -> str:
    from pxr import Sdf

    if Sdf.Path.IsValidIdentifier(key):
        return VALUE_NAMESPACE + key
    clean = re.sub(r"[^A-Za-z0-9_]", "_", key)
    if not clean or clean[0].isdigit():
        clean = "_" + clean
    return VALUE_NAMESPACE + clean


# -- writing ----------------------------------------------------------------------------------
def _indexed(records: Any, what: str) -> dict[str, Any]:
    """A list of records as a USD dictionary keyed by zero-padded indices, so usdcat lists them in order."""
    width = len(str(max(len(records) - 1, 0)))
    return {str(i).zfill(width): _to_usd(dict(r), f"{what}[{i}]") for i, r in enumerate(records)}


def component_layer(component: EmotionComponent, provenance: Mapping[str, Any] | None = None):
    """An anonymous ``Sdf.Layer`` holding ``component`` (see the module docstring)."""
    from pxr import Sdf, Vt

    layer = Sdf.Layer.CreateAnonymous(".usda")
    meta: dict[str, Any] = {
        "formatVersion": int(component.format_version),
        "estimator": component.estimator,
        "estimatorVersion": str(component.estimator_version),
        "frameRatio": float(component.frame_ratio),
        "params": _to_usd(dict(component.params), "params"),
        "sources": _indexed(component.sources, "sources"),
        "fallbacks": _indexed(component.fallbacks, "fallbacks"),
    }
    if component.extra:
        try:
            meta["extra"] = json.dumps(component.extra, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise OutputError(f"the component's extra data is not JSON-able: {exc}") from exc
    data: dict[str, Any] = {META_KEY: meta}
    if provenance:
        data["usdemo"] = _to_usd(dict(provenance), "provenance")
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


def check_component_name(path: str | os.PathLike) -> Path:
    """``path`` as a Path; OutputError unless it ends in one of :data:`USD_SUFFIXES` (any
    name is accepted: ``NAME.emotion.usda`` is only the convention)."""
    out = Path(path)
    if out.suffix.lower() not in USD_SUFFIXES:
        raise OutputError(f"a component file is a {', '.join(USD_SUFFIXES[:-1])} or {USD_SUFFIXES[-1]} "
                          f"layer (NAME.emotion.usda by convention), not {out.suffix or 'no extension'!r}",
                          path=out)
    return out


def save_component(component: EmotionComponent, path: str | os.PathLike, force: bool = False,
                   inputs: Iterable[str | os.PathLike] = (),
                   provenance: Mapping[str, Any] | None = None) -> Path:
    """Write ``component`` to ``path`` (``.usda``, ``.usdc`` or ``.usd``) atomically; returns the path.

    Refuses to overwrite one of ``inputs``, or an existing file unless ``force``.
    ``provenance`` (the usdemo version and command) goes to customLayerData ``usdemo``.
    """
    out = check_component_name(path)
    with atomic_output(out, inputs=inputs, force=force) as tmp:
        export_component(component, tmp, provenance)
    return out


def export_component(component: EmotionComponent, path: str | os.PathLike,
                     provenance: Mapping[str, Any] | None = None) -> None:
    """Write ``component`` straight to ``path`` (no checks, not atomic: for a temporary file
    from :func:`usdemo.atomic.atomic_output`, e.g. to commit a component with another output)."""
    from .usd.stage_util import export_layer

    export_layer(component_layer(component, provenance), path, "the component layer")


# -- reading ----------------------------------------------------------------------------------
def _open_layer(p: Path):
    from .usd.stage_util import read_layer

    if not p.exists():
        raise InputError("no such component file", path=p)
    if p.is_dir():
        raise InputError("is a directory, expected a component file (.emotion.usda)", path=p)
    if p.suffix.lower() not in USD_SUFFIXES:
        raise InputError("is not an emotion component: expected a .emotion.usda file", path=p)
    return read_layer(p)


def load_component(path: str | os.PathLike) -> EmotionComponent:
    """Read a component file written by :func:`save_component`.

    Raises InputError for a file that is not a component, a newer format version, or
    malformed values (wrong sizes, missing shape).
    """
    p = Path(path)
    layer = _open_layer(p)
    meta = dict(layer.customLayerData).get(META_KEY)
    if not isinstance(meta, Mapping):
        raise InputError("is not an emotion component: its customLayerData has no "
                         f"{META_KEY!r} dictionary (write one with 'usdemo extract')", path=p)
    version = meta.get("formatVersion")
    if not isinstance(version, int) or isinstance(version, bool):
        raise InputError(f"component formatVersion must be an integer, got {version!r}", path=p)
    if version > FORMAT_VERSION:
        raise InputError(f"component format version {version} is newer than this usdemo reads "
                         f"(up to {FORMAT_VERSION}); upgrade usdemo", path=p)
    if version < 1:
        raise InputError(f"component format version {version} is not valid", path=p)
    for key, kind in (("estimator", str), ("estimatorVersion", str), ("frameRatio", float)):
        if not isinstance(meta.get(key), kind):
            raise InputError(f"component metadata {key!r} is missing or not a {kind.__name__}", path=p)
    prim_name = layer.defaultPrim or PRIM_NAME
    prim = layer.GetPrimAtPath("/" + prim_name)
    if prim is None:
        raise InputError(f"component has no prim /{prim_name}", path=p)
    attrs = prim.attributes
    if "joints" not in attrs or attrs["joints"].default is None:
        raise InputError(f"component prim /{prim_name} has no 'joints' attribute", path=p)
    joints = tuple(str(j) for j in attrs["joints"].default)
    n = len(joints)
    if len(set(joints)) != n:
        dup = next(j for j in joints if joints.count(j) > 1)
        raise InputError(f"component joint {dup!r} is listed twice", path=p)
    values: dict[str, np.ndarray] = {}
    for a in attrs:
        if not a.name.startswith(VALUE_NAMESPACE):
            continue
        custom = dict(a.customData)
        key = str(custom.get("name", a.name[len(VALUE_NAMESPACE):]))
        if a.default is None:
            raise InputError(f"component value {key!r} has no data", path=p)
        flat = np.array(a.default, dtype=np.float64)
        try:
            shape = tuple(int(s) for s in custom["shape"]) if "shape" in custom else (flat.size,)
        except (TypeError, ValueError):
            raise InputError(f"component value {key!r} has customData shape {custom['shape']!r}; expected "
                             "a list of integers (int64[])", path=p) from None
        if int(np.prod(shape)) != flat.size or not shape or shape[0] != n:
            raise InputError(f"component value {key!r} holds {flat.size} numbers with shape {shape}; "
                             f"expected a first axis of {n} joints", path=p)
        values[key] = flat.reshape(shape)
    extra: dict[str, Any] = {}
    if "extra" in meta:
        try:
            extra = json.loads(meta["extra"])
        except (TypeError, json.JSONDecodeError) as exc:
            raise InputError(f"component 'extra' is not valid JSON: {exc}", path=p) from None
    try:
        return EmotionComponent(
            estimator=meta["estimator"], estimator_version=meta["estimatorVersion"], joints=joints,
            values=values, frame_ratio=meta["frameRatio"], params=_from_usd(meta.get("params", {})),
            sources=_records(meta.get("sources"), "sources", p),
            fallbacks=_records(meta.get("fallbacks"), "fallbacks", p), extra=extra,
            format_version=version)
    except UsdemoError as exc:
        raise InputError(f"invalid component: {exc.message}", path=p) from None


def is_component_file(path: str | os.PathLike) -> bool:
    """True when ``path`` is a USD layer carrying component metadata (cheap: no value parsing)."""
    p = Path(path)
    if p.suffix.lower() not in USD_SUFFIXES or not p.is_file():
        return False
    try:
        with open(p, "rb") as f:
            head = f.read(_HEAD_BYTES)
    except OSError:
        return False
    # text layers write their metadata first: a big clip layer is ruled out without parsing it
    if head.startswith(b"#usda") and META_KEY.encode() not in head:
        return False
    try:
        layer = _open_layer(p)
    except UsdemoError:
        return False
    return isinstance(dict(layer.customLayerData).get(META_KEY), Mapping)
