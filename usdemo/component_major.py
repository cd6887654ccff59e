"""Quaternion and vector kernels on component-major arrays.

A component-major array holds its components along the FIRST axis: quaternions ``(4, ...)`` as
x, y, z, w planes, vectors ``(3, ...)``. Each component is then one contiguous plane, so every
elementwise step of a kernel runs over contiguous memory, which numpy vectorises; over a
Clip's interleaved ``(..., 4)`` layout the same step reads every fourth number (a product of
32k quaternion pairs: 0.39 ms component-major, 1.04 ms interleaved, measured). The method's hot
paths keep their arrays component-major from the gather to the output; the ``(..., 4)``
functions of :mod:`usdemo.rotations` are these kernels applied to ``np.moveaxis`` views.

Conventions are :mod:`usdemo.rotations`': scalar-last (x, y, z, w), ``compose(a, b)`` applies b
first, column vectors. ``out`` arguments must not overlap the inputs.
"""
from __future__ import annotations

import numpy as np

#: the identity quaternion, component-major: ``IDENTITY[:, None]`` broadcasts over frames
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def sin_cos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sin x, cos x) of radians, elementwise, from one tangent: with u = tan(x/2),
    sin x = 2u / (1 + u^2) and cos x = (1 - u^2) / (1 + u^2).

    Within 2 ulp of ``np.sin`` / ``np.cos`` (tests check 1e-15 over wide ranges, and x at odd
    multiples of pi, where u is ~1e16). numpy's float64 sine and cosine are scalar loops that
    slow down with the argument; for the pair, one tangent costs the same at |x| < 0.05 rad,
    half at |x| ~ pi (BVH Euler angles) and a third at |x| ~ 30 (measured on 1M values). A
    lone sine of a small angle is cheaper with ``np.sin``.
    """
    u = np.tan(0.5 * np.asarray(x, dtype=np.float64))
    u2 = u * u
    inv = 1.0 / (1.0 + u2)
    return 2.0 * u * inv, (1.0 - u2) * inv


def slerp_weights(dot: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slerp's weights (w0, w1) of q0 and q1 from their dot product (...) and fractions t in
    [0, 1], in any layout: ``w0 q0 + w1 q1``, normalised, is the slerp. w1 carries the sign of
    the short way (-q1 is the same rotation). Nearly equal pairs (sin of the angle below 1e-6)
    get the linear weights (normalised linear interpolation).

    With omega the angle between q0 and q1: w1 = sin(t omega) / sin omega and
    w0 = sin((1 - t) omega) / sin omega = cos(t omega) - cos omega w1, so two tangents
    (:func:`sin_cos`) stand in for three sines.
    """
    t = np.asarray(t, dtype=np.float64)
    omega = np.arccos(np.minimum(np.abs(dot), 1.0))
    sin_w, cos_w = sin_cos(omega)
    sin_t, cos_t = sin_cos(t * omega)
    small = sin_w < 1e-6
    w1 = np.asarray(sin_t / np.maximum(sin_w, 1e-300))  # omega is in [0, pi/2]: sin_w >= 0
    w0 = cos_t - cos_w * w1
    if small.any():
        w0 = np.where(small, 1.0 - t, w0)
        w1 = np.where(small, t, w1)
    np.negative(w1, out=w1, where=dot < 0)
    return w0, w1


def continuity_signs(dots: np.ndarray) -> np.ndarray | None:
    """From the dots (F-1, ...) of consecutive quaternions, the signs (F, ...) that make them
    continuous (the first frame keeps its sign); None when nothing flips."""
    flips = dots < 0
    if not flips.any():
        return None
    step = np.where(flips, -1.0, 1.0)
    return np.concatenate([np.ones((1,) + step.shape[1:]), np.cumprod(step, axis=0)], axis=0)


def _columns(n_joints: int, joints: np.ndarray | None, k: int) -> np.ndarray:
    """(k, K): where component c of joint joints[i] sits in a row of a (F, J, k) array seen as (F, J*k)."""
    j = np.arange(n_joints) if joints is None else np.asarray(joints, dtype=np.int64)
    return j[None, :] * k + np.arange(k)[:, None]


def gather(x: np.ndarray, joints: np.ndarray | None = None, block: int = 2048) -> np.ndarray:
    """The component-major copy (k, F, K) of a per-frame array x (F, J, k), of the joints
    ``joints`` (K,) or all of them; a block of frames at a time, one component plane at a time
    (a column gather from the rows seen flat: 2x faster than gathering joints and transposing)."""
    x = np.asarray(x)
    f, n_joints, k = x.shape
    cols = _columns(n_joints, joints, k)
    out = np.empty((k, f, cols.shape[1]), dtype=x.dtype)
    if not x.flags.c_contiguous:  # no flat view without a copy: joints, then a transpose
        for s in range(0, f, block):
            part = x[s:s + block] if joints is None else x[s:s + block, joints]
            out[:, s:s + block] = part.transpose(2, 0, 1)
        return out
    flat = x.reshape(f, n_joints * k)
    for s in range(0, f, block):
        rows = flat[s:s + block]
        for c in range(k):
            np.take(rows, cols[c], axis=1, out=out[c, s:s + block])
    return out


def scatter(out: np.ndarray, joints: np.ndarray, x: np.ndarray, block: int = 2048) -> None:
    """``out[:, joints] = x`` back in the interleaved layout: out (N, J, k), x (k, N, K)
    component-major, joints (K,) indices; a block of frames at a time, and, when out is
    C-contiguous, one component plane at a time through flat rows (2.5x faster)."""
    n, n_joints, k = out.shape
    if not out.flags.c_contiguous:
        for s in range(0, n, block):
            out[s:s + block, joints] = x[:, s:s + block].transpose(1, 2, 0)
        return
    cols = _columns(n_joints, joints, k)
    flat = out.reshape(n, n_joints * k)
    for s in range(0, n, block):
        rows = flat[s:s + block]
        for c in range(k):
            rows[:, cols[c]] = x[c, s:s + block]


def compose(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Quaternion products ``a * b`` of unit quaternions (4, ...), broadcast; into ``out`` if given."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    if out is None:
        out = np.empty((4,) + np.broadcast_shapes(ax.shape, bx.shape), dtype=np.result_type(a, b))
    out[0] = aw * bx + ax * bw + ay * bz - az * by
    out[1] = aw * by - ax * bz + ay * bw + az * bx
    out[2] = aw * bz + ax * by - ay * bx + az * bw
    out[3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def rotate(q: np.ndarray, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Vectors v (3, ...) rotated by unit quaternions q (4, ...), broadcast: ``v + w t + u x t``
    with ``u = q.xyz`` and ``t = 2 u x v``."""
    ux, uy, uz, w = q
    vx, vy, vz = v
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    if out is None:
        out = np.empty((3,) + np.broadcast_shapes(ux.shape, vx.shape))
    out[0] = vx + w * tx + (uy * tz - uz * ty)
    out[1] = vy + w * ty + (uz * tx - ux * tz)
    out[2] = vz + w * tz + (ux * ty - uy * tx)
    return out


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component sums of a * b, (n, ...) x (n, ...) -> (...), broadcast."""
    # einsum sums the planes without a temporary per component: 3x faster than adding products
    return np.einsum("i...,i...->...", a, b)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of vectors (3, ...), broadcast."""
    ax, ay, az = a
    bx, by, bz = b
    out = np.empty((3,) + np.broadcast_shapes(ax.shape, bx.shape))
    out[0] = ay * bz - az * by
    out[1] = az * bx - ax * bz
    out[2] = ax * by - ay * bx
    return out


def normalize(q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Unit quaternions (4, ...); a zero one becomes the identity. ``out`` may be q itself."""
    n = np.sqrt(dot(q, q))
    if out is None:
        out = np.empty(q.shape)
    if np.all(n > 0):  # the usual case: one division per component, no masks
        np.divide(q, n, out=out)
        return out
    np.divide(q, np.where(n > 0, n, 1.0), out=out)
    out[:, n == 0] = IDENTITY[:, None]
    return out


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """:func:`usdemo.rotations.slerp_unit` component-major: unit q0, q1 (4, ...), t (...) in [0, 1]."""
    w0, w1 = slerp_weights(dot(q0, q1), t)
    out = q0 * w0
    out += q1 * w1
    return normalize(out, out=out)


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along axis 1 (frames) of q (4, F, ...) in place so that consecutive
    quaternions have a non-negative dot; returns q."""
    if q.shape[1] >= 2:
        sign = continuity_signs(dot(q[:, 1:], q[:, :-1]))
        if sign is not None:
            q *= sign
    return q


def from_axis_angle(axis: np.ndarray, angle: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Quaternions (4, ...) of rotations by ``angle`` (...) radians about unit axes (3, ...)."""
    shape = np.broadcast_shapes(axis.shape[1:], np.shape(angle))
    # leading axes of angle beyond axis's go after the component axis, not onto it
    axis = axis.reshape((3,) + (1,) * (len(shape) - axis.ndim + 1) + axis.shape[1:])
    s, c = sin_cos(0.5 * np.broadcast_to(angle, shape))
    if out is None:
        out = np.empty((4,) + shape)
    np.multiply(axis, s, out=out[:3])
    out[3] = c
    return out
