"""The emotion component file (``*.emotion.usda``): an EmotionComponent as a small USD layer.

This module checks names and values and builds the component; the layer itself is made and
read by :mod:`usdemo.usd.component_layer` (pxr is imported only there).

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
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_output
from ..errors import InputError, OutputError, UsdemoError
from ..textdata import load_json
from ..usd.formats import LAYER_EXTENSIONS as USD_SUFFIXES
from .model import FORMAT_VERSION, EmotionComponent

PRIM_NAME = "EmotionComponent"
META_KEY = "usdemoEmotionComponent"
VALUE_NAMESPACE = "values:"
_HEAD_BYTES = 256 * 1024


# -- what a component file can hold ----------------------------------------------------------
def check_storable(value: Any, where: str) -> None:
    """OutputError unless ``value`` is JSON-like: strings, numbers, bools, lists of one of them,
    dictionaries and lists of dictionaries (what a USD dictionary holds)."""
    if isinstance(value, (bool, str, int, float, np.integer, np.floating)):
        return
    if isinstance(value, Mapping):
        for k, v in value.items():
            check_storable(v, f"{where}.{k}")
        return
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(np.asarray(value).tolist()) if isinstance(value, np.ndarray) else list(value)
        kinds = ((str,), (bool,), (int, float))
        if any(all(isinstance(v, k) and not (k == (int, float) and isinstance(v, bool)) for v in items)
               for k in kinds):
            return
        if all(isinstance(v, Mapping) for v in items):
            for i, v in enumerate(items):
                check_storable(v, f"{where}[{i}]")
            return
    raise OutputError(f"cannot store {where} = {value!r} in a component file "
                      "(supported: strings, numbers, bools, lists of them, dictionaries)")


def _records(d: Any, what: str, path: Path) -> list[dict[str, Any]]:
    if d is None or (isinstance(d, (Mapping, list)) and not d):
        return []
    if isinstance(d, list):
        if not all(isinstance(r, Mapping) for r in d):
            raise InputError(f"component {what} must be a list of dictionaries", path=path)
        return [dict(r) for r in d]
    if not isinstance(d, Mapping):
        raise InputError(f"component {what} must be a dictionary of records keyed 0, 1, ...; got "
                         f"{type(d).__name__} {d!r}", path=path)
    try:
        keys = sorted(d, key=int)
    except ValueError:
        raise InputError(f"component {what} must be keyed 0, 1, ...; found keys {sorted(d)}", path=path) from None
    if not all(isinstance(d[k], Mapping) for k in keys):
        raise InputError(f"component {what} must hold a dictionary per record", path=path)
    return [dict(d[k]) for k in keys]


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
    from ..usd.component_layer import write_component_layer

    check_storable(dict(component.params), "params")
    for what, records in (("sources", component.sources), ("fallbacks", component.fallbacks)):
        for i, r in enumerate(records):
            check_storable(dict(r), f"{what}[{i}]")
    if provenance:
        check_storable(dict(provenance), "provenance")
    extra = None
    if component.extra:
        try:
            extra = json.dumps(component.extra, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise OutputError(f"the component's extra data is not JSON-able: {exc}") from exc
    write_component_layer(component, path, extra=extra, provenance=provenance)


# -- reading ----------------------------------------------------------------------------------
def _check_path(p: Path) -> None:
    if not p.exists():
        raise InputError("no such component file", path=p)
    if p.is_dir():
        raise InputError("is a directory, expected a component file (.emotion.usda)", path=p)
    if p.suffix.lower() not in USD_SUFFIXES:
        raise InputError("is not an emotion component: expected a .emotion.usda file", path=p)


def load_component(path: str | os.PathLike) -> EmotionComponent:
    """Read a component file written by :func:`save_component`.

    Raises InputError for a file that is not a component, a newer format version, or
    malformed values (wrong sizes, missing shape).
    """
    from ..usd.component_layer import read_component_layer

    p = Path(path)
    _check_path(p)
    layer = read_component_layer(p)
    meta = layer.meta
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
    prim_name = layer.prim_name
    if layer.attributes is None:
        raise InputError(f"component has no prim /{prim_name}", path=p)
    attrs = layer.attributes
    if "joints" not in attrs or attrs["joints"][0] is None:
        raise InputError(f"component prim /{prim_name} has no 'joints' attribute", path=p)
    joints = tuple(str(j) for j in attrs["joints"][0])
    n = len(joints)
    if len(set(joints)) != n:
        dup = next(j for j in joints if joints.count(j) > 1)
        raise InputError(f"component joint {dup!r} is listed twice", path=p)
    values: dict[str, np.ndarray] = {}
    for name, (default, custom) in attrs.items():
        if not name.startswith(VALUE_NAMESPACE):
            continue
        key = str(custom.get("name", name[len(VALUE_NAMESPACE):]))
        if default is None:
            raise InputError(f"component value {key!r} has no data", path=p)
        try:
            flat = np.array(default, dtype=np.float64)
        except (TypeError, ValueError):  # a token[] where double[] belongs, an unregistered type
            raise InputError(f"component value {key!r} is not an array of numbers (expected "
                             "uniform double[])", path=p) from None
        if flat.ndim != 1:
            raise InputError(f"component value {key!r} is not a flat array of numbers (expected "
                             "uniform double[])", path=p)
        try:
            shape = tuple(int(s) for s in custom["shape"]) if "shape" in custom else (flat.size,)
        except (TypeError, ValueError):
            raise InputError(f"component value {key!r} has customData shape {custom['shape']!r}; expected "
                             "a list of integers (int64[])", path=p) from None
        if any(s < 0 for s in shape):
            raise InputError(f"component value {key!r} has a negative size in its shape {shape}", path=p)
        if math.prod(shape) != flat.size or not shape or shape[0] != n:
            raise InputError(f"component value {key!r} holds {flat.size} numbers with shape {shape}; "
                             f"expected a first axis of {n} joints", path=p)
        values[key] = flat.reshape(shape)
    extra: dict[str, Any] = {}
    if "extra" in meta:
        if not isinstance(meta["extra"], str):
            raise InputError("component 'extra' must be a string of JSON", path=p)
        try:
            extra = load_json(meta["extra"], p, "component's 'extra' JSON")
        except InputError as exc:  # its line and column are inside the string, not the file
            raise InputError(f"component 'extra' is not valid JSON: {exc.message} (at line {exc.line}, "
                             f"column {exc.column} of the string)", path=p) from None
        if not isinstance(extra, dict):
            raise InputError(f"component 'extra' must be a JSON object, got {type(extra).__name__}", path=p)
    params = meta.get("params", {})
    if not isinstance(params, Mapping):
        raise InputError(f"component 'params' must be a dictionary, got {type(params).__name__}", path=p)
    try:
        return EmotionComponent(
            estimator=meta["estimator"], estimator_version=meta["estimatorVersion"], joints=joints,
            values=values, frame_ratio=meta["frameRatio"], params=dict(params),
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
    from ..usd.component_layer import read_component_layer

    try:
        return isinstance(read_component_layer(p, values=False).meta, Mapping)
    except UsdemoError:
        return False
