"""Small pxr helpers shared by the UsdSkel writer, the reader and ``usdemo inspect``.

- customData/customLayerData: USD dictionaries cannot hold a list of dictionaries (usda has no
  syntax for it), so :func:`to_usd_dict` stores such a list as a dictionary keyed by position,
  zero-padded to the width of the last index (``"0"`` ... ``"9"``; ``"00"`` ... ``"10"`` for 11
  items) so that usdcat, which sorts keys as strings, lists them in order;
  :func:`from_usd_dict` turns it back into a list (padded or unpadded keys).
- matrices: USD's are row-vector (``p' = p M``): the rotation block is scipy's matrix
  transposed and the translation is the last row.
- USD errors a user can read (:func:`tf_error_text`: message, line, column), one layer read
  without composing a stage (:func:`read_layer`) and its metadata (:func:`layer_info`).
"""
from __future__ import annotations

import os
import re
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
from pxr import Sdf, Tf, Vt

from .. import rotations as rot
from ..errors import InputError, OutputError, UsdemoWarning, one_line


def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def to_usd_value(v: Any) -> Any:
    """A JSON-like value as something a USD dictionary can hold and usda can write."""
    if isinstance(v, Mapping):
        return to_usd_dict(v)
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        items = list(v)
        if all(isinstance(x, str) for x in items):
            return Vt.StringArray(items)
        if all(isinstance(x, (bool, np.bool_)) for x in items):
            return Vt.BoolArray([bool(x) for x in items])
        if all(_is_int(x) for x in items) and all(-2**31 <= int(x) < 2**31 for x in items):
            return Vt.IntArray([int(x) for x in items])
        if all(isinstance(x, (int, float, np.integer, np.floating))
               and not isinstance(x, (bool, np.bool_)) for x in items):
            return Vt.DoubleArray([float(x) for x in items])
        width = len(str(len(items) - 1))
        return {str(i).zfill(width): to_usd_value(x) for i, x in enumerate(items)}
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if _is_int(v):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    if v is None:
        return ""
    return str(v)


def to_usd_dict(d: Mapping[str, Any]) -> dict[str, Any]:
    """A JSON-like dict as a USD dictionary (``None`` values are dropped)."""
    return {str(k): to_usd_value(v) for k, v in d.items() if v is not None}


def from_usd_value(v: Any) -> Any:
    """The inverse of :func:`to_usd_value` (arrays become lists; a dict keyed by the indices
    0..n-1, zero-padded or not, becomes a list in index order)."""
    if isinstance(v, Mapping):
        keys = list(v.keys())
        # an index key is at most as long as the count's digits (zero-padded); a longer run of
        # digits is a plain key (and int() of over 4,300 digits would raise)
        width = len(str(len(keys)))
        if keys and all(k.isascii() and k.isdigit() and len(k) <= width for k in keys):
            by_index = {int(k): k for k in keys}
            if sorted(by_index) == list(range(len(keys))):
                return [from_usd_value(v[by_index[i]]) for i in range(len(keys))]
        return {k: from_usd_value(x) for k, x in v.items()}
    if hasattr(v, "__len__") and not isinstance(v, str):
        return [from_usd_value(x) for x in v]
    return v


def from_usd_dict(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: from_usd_value(x) for k, x in d.items()}


def trs_matrices(translations: np.ndarray, rotations: np.ndarray,
                 scales: np.ndarray | None = None) -> np.ndarray:
    """USD row-vector 4x4 matrices (..., 4, 4) of ``T(t) R(q) S(s)`` (column-vector order).

    translations (..., 3), rotations (..., 4) xyzw, scales (..., 3) or None.
    """
    t = np.asarray(translations, dtype=np.float64)
    m = np.zeros(t.shape[:-1] + (4, 4))
    r = np.swapaxes(rot.to_matrix(rotations), -1, -2)  # row-vector: transpose
    if scales is not None:
        r = r * np.asarray(scales, dtype=np.float64)[..., :, None]
    m[..., :3, :3] = r
    m[..., 3, :3] = t
    m[..., 3, 3] = 1.0
    return m


def matrix_array(m: np.ndarray) -> Vt.Matrix4dArray:
    """(N, 4, 4) float64 -> Vt.Matrix4dArray (bulk)."""
    return Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(m, dtype=np.float64))


_TF_ERROR = re.compile(r"Error in '[^']*'(?: at line \d+ in file [^:]*)? : '(.*?)'\s*$", re.S | re.M)
#: USD's versioned C++ namespaces: ``pxrInternal_v0_26_11__pxrReserved__::`` and the text
#: parser's ``pxrInternal_v0_26_11__pxrReserved___pegtl::``
_NAMESPACE = re.compile(r"pxrInternal_v\d+_\d+_\d+__pxrReserved__\w*?::")
_LOCATION = re.compile(r"^(?P<path>.*?):(?P<line>\d+):(?P<col>\d+):\s*(?P<msg>.*)$", re.S)


def tf_error_text(exc: BaseException) -> tuple[str, int | None, int | None]:
    """(message, line, column) of a ``Tf.ErrorException``: the first USD error, without the
    C++ function names; line and column when the text parser reported them."""
    try:
        raw = str(exc)
    except UnicodeDecodeError:  # USD quotes the offending bytes, which need not be UTF-8
        raw = _commentary(exc)
    parts = [m.group(1).strip() for m in _TF_ERROR.finditer(raw)]
    msg = usd_message(parts[0] if parts else raw.strip())
    loc = _LOCATION.match(msg)
    if loc:
        return _NAMESPACE.sub("", loc.group("msg")), int(loc.group("line")), int(loc.group("col"))
    return _NAMESPACE.sub("", msg), None, None


_ANON = re.compile(r"anon:0x[0-9a-fA-F]+:")
_POINTER = re.compile(r"\s*<0x[0-9a-fA-F]+>")


def usd_message(text: str) -> str:
    """A USD diagnostic as one stable line: its lines joined by spaces, the addresses of
    anonymous layers and objects (which change from run to run) removed."""
    text = " ".join(part.strip() for part in text.splitlines() if part.strip())
    return _POINTER.sub("", _ANON.sub("anon:", text))


def _commentary(exc: BaseException) -> str:
    """The first Tf error's text, its bytes that are not UTF-8 replaced (U+FFFD)."""
    for err in getattr(exc, "args", ()):
        try:
            text = str(getattr(err, "commentary", err))
        except UnicodeDecodeError as bad:
            raw = bad.object if isinstance(bad.object, bytes) else b""
            text = raw.decode("utf-8", "replace")
        if text.strip():
            return _NAMESPACE.sub("", usd_message(text))
    return "USD reported an error it could not describe"


def export_layer(layer: Sdf.Layer, path: str | os.PathLike, what: str = "the layer") -> None:
    """``layer.Export(path)``; a failure is an OutputError naming ``path`` with USD's reason."""
    try:
        ok = layer.Export(os.fspath(path))
    except Tf.ErrorException as exc:
        raise OutputError(f"cannot write {what}: {tf_error_text(exc)[0]}", path=path) from None
    if not ok:
        raise OutputError(f"cannot write {what}", path=path)


_LAYER_KEYS = ("defaultPrim", "upAxis", "metersPerUnit", "timeCodesPerSecond", "framesPerSecond",
               "startTimeCode", "endTimeCode")


def read_layer(path: str | os.PathLike) -> Sdf.Layer:
    """The layer in the file ``path``, read afresh as an anonymous layer (not composed, not
    shared with Sdf's registry of open layers); InputError naming ``path``, with the text
    parser's line and column, when USD cannot read it."""
    from .opening import captured_stderr, usd_diagnostics  # opening imports this module

    try:
        with captured_stderr() as noise:  # the text parser's warnings (an integer out of range)
            layer = Sdf.Layer.OpenAsAnonymous(os.fspath(path))
    except Tf.ErrorException as exc:
        msg, line, col = tf_error_text(exc)
        raise InputError(f"not a readable USD layer: {msg}", path=path, line=line, column=col) from None
    for msg in usd_diagnostics(noise):
        warnings.warn(f"{path}: USD: {one_line(msg)}", UsdemoWarning, stacklevel=2)
    if layer is None:
        raise InputError("not a readable USD layer", path=path)
    return layer


def layer_info(path: str | os.PathLike) -> dict[str, Any]:
    """Root-layer metadata of a USD file: each of :data:`_LAYER_KEYS` (None where not authored)
    and ``usdemo`` (the provenance in customLayerData, if any)."""
    layer = read_layer(path)
    root = layer.pseudoRoot
    out: dict[str, Any] = {}
    for key in _LAYER_KEYS:
        value = root.GetInfo(key) if root.HasInfo(key) else None
        out[key] = value if value is None or isinstance(value, (int, float)) else str(value)
    custom = layer.customLayerData
    if "usdemo" in custom:
        out["usdemo"] = from_usd_value(custom["usdemo"])
    return out
