"""Rotations as unit quaternions: the public, interleaved ``(..., 4)`` API of usdemo.

Conventions (the whole package uses them):
- quaternions are scalar-last ``(x, y, z, w)`` arrays of shape ``(..., 4)``, as scipy and
  numpy views of ``Vt.QuatfArray`` give them (USD's text format writes w first);
- rotations act on column vectors, ``v' = R v``; ``compose(a, b)`` is ``a * b`` (apply b first);
- Euler orders are scipy's: uppercase = intrinsic, so BVH ``Zrotation Xrotation Yrotation`` is
  ``from_euler("ZXY", [z, x, y], degrees=True)``.
All functions are vectorised over leading axes; none loops over frames in Python. They are
numpy; scipy's ``Rotation`` is used only for Euler angles and matrix-to-quaternion conversion.
The same kernels over component-major ``(4, ...)`` arrays, for hot paths that keep their arrays
in that layout, are in :mod:`usdemo.rotations._kernels` (private: its signatures may change).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

from . import _kernels as qk
from ._kernels import IDENTITY, continuity_signs, sin_cos, slerp_weights

__all__ = ["IDENTITY", "angle_between", "as_rotation", "compose", "compose_unit", "cross", "exp",
           "from_axis_angle", "from_euler", "from_matrix", "inverse", "log", "make_continuous",
           "mean_rotation", "normalize", "power", "rotate", "sin_cos", "slerp", "slerp_unit", "to_euler",
           "to_matrix"]


def _flat(q: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    # scipy's Cython kernels refuse read-only buffers (frozen clip arrays, broadcast views)
    q = np.array(q, dtype=np.float64)
    return q.reshape(-1, 4), q.shape[:-1]


def _scipy_rotation() -> type["Rotation"]:
    # imported on first use: importing scipy.spatial would be most of ``import usdemo``
    from scipy.spatial.transform import Rotation

    return Rotation


def as_rotation(q: np.ndarray) -> "Rotation":
    """A flat scipy ``Rotation`` of ``(..., 4)`` quaternions (leading axes flattened)."""
    flat, _ = _flat(q)
    return _scipy_rotation().from_quat(flat)


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quaternion product ``a * b`` (apply ``b`` first), broadcast over leading axes."""
    # inputs are normalised first, as scipy's Rotation.from_quat does
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    na = np.sqrt(np.einsum("...i,...i->...", a, a))[..., None]
    nb = np.sqrt(np.einsum("...i,...i->...", b, b))[..., None]
    if not (np.all(na > 0) and np.all(nb > 0)):
        raise ValueError("Found zero norm quaternions in `quat`.")
    return compose_unit(a / na, b / nb)


def compose_unit(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``compose`` for inputs already known to be unit quaternions (no normalisation, no checks).

    The hot path of forward kinematics, where every input comes from a validated Clip.
    """
    a, b = np.asarray(a), np.asarray(b)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    qk.compose(np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0), out=np.moveaxis(out, -1, 0))
    return out


def inverse(q: np.ndarray) -> np.ndarray:
    """Inverse (conjugate) of unit quaternions, shape kept."""
    q = np.asarray(q, dtype=np.float64)
    out = q.copy()
    out[..., :3] *= -1.0
    return out


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4), broadcast over leading axes.

    Closed form ``v + w t + u x t`` with ``u = q.xyz``, ``t = 2 u x v``: the same result as
    scipy's ``Rotation.apply`` (to rounding).
    """
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    out = np.empty(np.broadcast_shapes(q.shape[:-1], v.shape[:-1]) + (3,))
    qk.rotate(np.moveaxis(q, -1, 0), np.moveaxis(v, -1, 0), out=np.moveaxis(out, -1, 0))
    return out


def from_euler(order: str, angles_deg: np.ndarray) -> np.ndarray:
    """Quaternions from intrinsic Euler angles in degrees; ``angles_deg`` (..., 3) in ``order``."""
    a = np.array(angles_deg, dtype=np.float64)
    shape = a.shape[:-1]
    return _scipy_rotation().from_euler(order.upper(), a.reshape(-1, 3), degrees=True).as_quat().reshape(shape + (4,))


def to_euler(order: str, q: np.ndarray) -> np.ndarray:
    """Intrinsic Euler angles in degrees (..., 3) in ``order``, from quaternions (..., 4)."""
    flat, shape = _flat(q)
    return _scipy_rotation().from_quat(flat).as_euler(order.upper(), degrees=True).reshape(shape + (3,))


def normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; a zero quaternion becomes the identity."""
    q = np.asarray(q, dtype=np.float64)
    out = np.empty(q.shape)
    qk.normalize(np.moveaxis(q, -1, 0), out=np.moveaxis(out, -1, 0))
    return out


def make_continuous(q: np.ndarray, axis: int = 0, *, in_place: bool = False) -> np.ndarray:
    """Flip quaternion signs along ``axis`` (frames) so consecutive ones have a non-negative dot.

    q and -q are the same rotation; statistics and interpolation need a continuous sign.
    The first frame keeps its sign (w >= 0 is never forced). ``in_place``: flip ``q`` itself (a
    writable float64 array, e.g. a buffer the caller owns) and return it, instead of a copy.
    """
    q = np.moveaxis(q if in_place else np.asarray(q, dtype=np.float64), axis, 0)
    if q.shape[0] < 2:
        return np.moveaxis(q if in_place else q.copy(), 0, axis)
    dots = np.einsum("...i,...i->...", q[1:], q[:-1])  # no (F-1, ..., 4) product temporary
    sign = continuity_signs(dots)
    if sign is None:  # already continuous (e.g. read back from a layer usdemo wrote)
        return np.moveaxis(q if in_place else q.copy(), 0, axis)
    if in_place:
        q *= sign[..., None]
        return np.moveaxis(q, 0, axis)
    return np.moveaxis(q * sign[..., None], 0, axis)


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation from ``q0`` to ``q1`` (..., 4) at fractions ``t`` (...,), broadcast.

    Takes the short way (q1 is sign-aligned to q0); t outside [0, 1] extrapolates along the same
    great circle. Inputs are normalised first; the result is in q0's hemisphere (continuous with
    the inputs).
    """
    q0 = normalize(q0)
    out = slerp_unit(q0, normalize(q1), t)
    # extrapolating past half a turn leaves q0's hemisphere: flip back (the same rotation)
    return np.where(np.einsum("...i,...i->...", out, q0)[..., None] < 0, -out, out)


def power(q: np.ndarray, s: float | np.ndarray) -> np.ndarray:
    """q^s for unit quaternions q (..., 4) and exponents s (scalar or (...,)): the slerp from
    the identity, extrapolating for s > 1 (s = 0: identity, 1: q, -1: q's inverse)."""
    q = np.asarray(q, dtype=np.float64)
    return slerp(np.broadcast_to(IDENTITY, q.shape), q, np.broadcast_to(np.asarray(s, dtype=np.float64), q.shape[:-1]))


def slerp_unit(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``slerp`` for unit quaternions and fractions in [0, 1] (no normalisation of the inputs, no
    hemisphere check: for t in [0, 1] the result is in q0's hemisphere anyway).

    The hot path of resampling. Nearly equal pairs (sin of the angle below 1e-6) fall back to
    normalised linear interpolation.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    w0, w1 = slerp_weights(np.einsum("...i,...i->...", q0, q1), t)
    out = q0 * w0[..., None]
    out += q1 * w1[..., None]
    return normalize(out)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angle in radians between rotations ``a`` and ``b`` (..., 4) -> (...,)."""
    d = np.abs(np.sum(normalize(a) * normalize(b), axis=-1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def mean_rotation(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Chordal L2 mean of rotations along ``axis`` (scipy's ``Rotation.mean``), sign-robust."""
    q = np.moveaxis(np.asarray(q, float), axis, 0)
    n = q.shape[0]
    rest = q.shape[1:-1]
    flat = q.reshape(n, -1, 4)
    # Markley's method: principal eigenvector of sum q q^T, vectorised over the other axes;
    # matmul over blocks of frames keeps the operands in cache
    m = np.zeros((flat.shape[1], 4, 4))
    for s in range(0, n, 2048):
        part = flat[s:s + 2048]
        m += np.matmul(part.transpose(1, 2, 0), part.transpose(1, 0, 2))  # (K, 4, 4)
    _, vecs = np.linalg.eigh(m)
    mean = vecs[..., -1]
    return normalize(mean).reshape(rest + (4,))


def to_matrix(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrices (..., 3, 3), column-vector convention; q is normalised first, and
    a zero quaternion is a ValueError (as in scipy).

    The standard closed form (what scipy's ``as_matrix`` computes), in numpy so that writing a
    layer does not import scipy.spatial.
    """
    q = np.asarray(q, dtype=np.float64)
    if not np.all(np.einsum("...i,...i->...", q, q) > 0):
        raise ValueError("found zero norm quaternions")
    x, y, z, w = np.moveaxis(normalize(q), -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    m = np.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
                  2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
                  2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], axis=-1)
    return m.reshape(m.shape[:-1] + (3, 3))


def from_matrix(m: np.ndarray) -> np.ndarray:
    """Quaternions from 3x3 rotation matrices (..., 3, 3), column-vector convention."""
    m = np.asarray(m, float)
    shape = m.shape[:-2]
    return _scipy_rotation().from_matrix(m.reshape(-1, 3, 3)).as_quat().reshape(shape + (4,))


def log(q: np.ndarray, *, keep_sign: bool = False) -> np.ndarray:
    """Rotation vectors (..., 3) of unit quaternions (..., 4) (the log map).

    The angle is in [0, pi]: q and -q give the same vector. ``keep_sign``: the sign of w is
    kept instead, so that the angle is in [0, 2 pi] and a quaternion series continuous over
    frames gives a continuous vector series even past half a turn (:func:`exp` inverts both).
    """
    q = np.asarray(q, dtype=np.float64)
    if not keep_sign:
        q = np.where(q[..., 3:] < 0, -q, q)
    s = np.sqrt(np.einsum("...i,...i->...", q[..., :3], q[..., :3]))
    angle = 2.0 * np.arctan2(s, q[..., 3])
    # angle / s -> 2 / w as s -> 0 (w is then +-1)
    small = s <= 1e-12
    near = 2.0 / np.where(small, q[..., 3], 1.0) if keep_sign else 2.0
    scale = np.where(small, near, angle / np.where(small, 1.0, s))
    return q[..., :3] * scale[..., None]


def exp(rv: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation vectors (..., 3) (the exp map, inverse of :func:`log`)."""
    rv = np.asarray(rv, dtype=np.float64)
    angle = np.sqrt(np.einsum("...i,...i->...", rv, rv))
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([rv * scale[..., None], np.cos(half)[..., None]], axis=-1)


def from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) of rotations by ``angle`` (...,) radians about unit ``axis`` (..., 3)."""
    axis = np.asarray(axis, dtype=np.float64)
    angle = np.asarray(angle, dtype=np.float64)
    shape = np.broadcast_shapes(axis.shape[:-1], angle.shape)
    axis = np.moveaxis(np.broadcast_to(axis, shape + (3,)), -1, 0)
    return np.moveaxis(qk.from_axis_angle(axis, angle), 0, -1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (..., 3) vectors, broadcast (numpy's np.cross, without its axis shuffling)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.moveaxis(qk.cross(np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0)), 0, -1)
