"""Reading an array attribute's values at many time codes, in bulk where possible.

:func:`sample_array` returns an (F, N, k) numpy array of an array-valued attribute (e.g. a
SkelAnimation's ``rotations``, quatf[] -> k=4) at the grid's time codes:

- no time samples: the default value, broadcast to every frame (no copy per frame);
- time samples exactly at the grid's times, all from one layer spec with no time offset and
  no value clips (the usual exported animation): the layer's whole time-sample map is fetched
  in one Sdf call and stacked into one array. That skips the per-time attribute resolution that
  ``Usd.Attribute.Get`` does; the composed values at the first and last time are compared with
  the Sdf ones, so a stronger opinion or an offset USD applied sends the read to the slow path;
- otherwise (sparse keys, keys at other times): ``Usd.AttributeQuery.Get`` at each grid time,
  which interpolates as USD does (linear, quaternions slerped, or held per the stage setting).

Quaternions come out x, y, z, w (the memory layout of GfQuatf); halfs as float16, cast by the
caller. Every sample must have ``n`` elements: a wrong length is an InputError naming the
attribute and the time code.
"""
from __future__ import annotations

import numpy as np
from pxr import Usd

from ..errors import InputError

#: components per element of the array types a SkelAnimation holds
WIDTH = {"float3[]": 3, "half3[]": 3, "double3[]": 3, "quatf[]": 4, "quath[]": 4, "quatd[]": 4,
         "float[]": 1}


def _width(attr: Usd.Attribute) -> int:
    type_name = str(attr.GetTypeName())
    if type_name not in WIDTH:
        raise InputError(f"attribute <{attr.GetPath()}> has type {type_name}, expected one of "
                         f"{', '.join(sorted(WIDTH))}")
    return WIDTH[type_name]


def _check(arr, attr: Usd.Attribute, time: float | None, n: int, k: int) -> np.ndarray:
    if arr is not None and not hasattr(arr, "__len__"):  # Tf's UnregisteredValue: an unknown type
        stack = attr.GetPropertyStack()
        declared = str(stack[0].typeName) if stack else str(attr.GetTypeName())
        raise InputError(f"attribute <{attr.GetPath()}> is authored as {declared or 'an unknown type'}, "
                         f"which USD cannot read as {attr.GetTypeName()}")
    a = np.asarray(arr)
    if a.ndim == 1 and k == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape != (n, k):
        when = "its default value" if time is None else f"time code {time:g}"
        got = len(arr) if arr is not None else 0
        raise InputError(f"attribute <{attr.GetPath()}> has {got} element(s) at {when}, but the "
                         f"SkelAnimation lists {n} joint(s)")
    return a


def _stack(values: list, attr: Usd.Attribute, times: np.ndarray, n: int, k: int) -> np.ndarray:
    """(F, n, k) from F Vt arrays; InputError at the first of the wrong size.

    The arrays' buffers are joined as bytes and viewed once (0.6x the time of ``np.array`` of
    the list, which inspects every element's shape); any surprise goes the slow, checked way.
    """
    arr = None
    try:
        views = [memoryview(v) for v in values]
        fmt = views[0].format if views else ""
        shape = (n,) if k == 1 else (n, k)  # a float[] of 3n values is not n float3s
        if views and all(m.format == fmt and m.shape == shape for m in views):
            flat = np.frombuffer(b"".join(m.cast("B") for m in views), dtype=np.dtype(fmt))
            if flat.size == len(values) * n * k:
                arr = flat.reshape(len(values), n, k)
    except (TypeError, ValueError):  # no buffer, or a format numpy does not know
        arr = None
    if arr is None:
        try:
            arr = np.array(values)
        except ValueError:  # ragged: some sample has another length
            arr = None
    if arr is None or arr.dtype == object or arr.shape[1:2] != (n,) or arr.size != len(values) * n * k:
        for v, t in zip(values, times):
            _check(v, attr, float(t), n, k)
        raise InputError(f"attribute <{attr.GetPath()}> holds values that are not {n} x {k} numbers")
    return arr.reshape(len(values), n, k)


def _bulk_from_layer(attr: Usd.Attribute, times: np.ndarray, n: int, k: int) -> np.ndarray | None:
    info = attr.GetResolveInfo()
    if info.GetSource() != Usd.ResolveInfoSourceTimeSamples:
        return None
    spec = next((s for s in attr.GetPropertyStack(Usd.TimeCode.Default())
                 if s.layer.GetNumTimeSamplesForPath(s.path) > 0), None)
    if spec is None:
        return None
    raw_times = np.asarray(spec.layer.ListTimeSamplesForPath(spec.path), dtype=np.float64)
    if len(raw_times) != len(times) or not np.array_equal(raw_times, times):
        return None  # a layer offset (or scale) maps the layer's times to others
    samples = spec.GetInfo("timeSamples")
    keys = np.fromiter(samples.keys(), dtype=np.float64, count=len(samples))
    values = list(samples.values())
    if not np.array_equal(keys, times):
        order = np.argsort(keys)
        if not np.array_equal(keys[order], times):
            return None
        values = [values[i] for i in order]
    arr = _stack(values, attr, times, n, k)
    # the layer spec must be what composition resolves to
    for i in (0, len(times) - 1):
        composed = np.asarray(attr.Get(float(times[i]))).reshape(n, k)
        if not np.array_equal(composed, arr[i]):
            return None
    return arr


def sample_array(attr: Usd.Attribute, times: np.ndarray, n: int) -> tuple[np.ndarray, str]:
    """Values (F, n, k) of array attribute ``attr`` at time codes ``times`` (F,), and how they
    were read: ``"default"``, ``"bulk"`` (one Sdf call) or ``"interpolated"`` (one query per
    frame). ``n`` is the element count every value must have."""
    times = np.asarray(times, dtype=np.float64)
    k = _width(attr)
    f = len(times)
    authored = attr.GetTimeSamples()
    if not authored:
        value = _check(attr.Get(), attr, None, n, k)
        return np.broadcast_to(value, (f, n, k)), "default"
    if len(authored) == f and np.array_equal(np.asarray(authored, dtype=np.float64), times):
        arr = _bulk_from_layer(attr, times, n, k)
        if arr is not None:
            return arr, "bulk"
    query = Usd.AttributeQuery(attr)
    values = [query.Get(float(t)) for t in times]
    return _stack(values, attr, times, n, k), "interpolated"
