"""Quaternion and vector kernels on component-major arrays (private to usdemo).

A component-major array holds its components along the FIRST axis: quaternions ``(4, ...)`` as
x, y, z, w planes, vectors ``(3, ...)``. Each component is then one contiguous plane, so every
elementwise step of a kernel runs over contiguous memory, which numpy vectorises; over a
Clip's interleaved ``(..., 4)`` layout the same step reads every fourth number
(benchmarks/README.md has the measurement). The estimators' hot paths keep their arrays
component-major from the gather to the output; the ``(..., 4)`` functions of
:mod:`usdemo.rotations` are these kernels applied to ``np.moveaxis`` views.

Conventions are :mod:`usdemo.rotations`': scalar-last (x, y, z, w), ``compose(a, b)`` applies b
first, column vectors. ``out`` arguments must not overlap the inputs.
"""
from __future__ import annotations

import numpy as np

#: the identity quaternion (x, y, z, w), read-only; component-major, ``IDENTITY[:, None]``
#: broadcasts over frames
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
IDENTITY.setflags(write=False)


#: frames per block for elementwise work: one block's arrays (2048 frames x 16 joints x 4
#: floats = 1 MB) stay in cache, which makes a chain of numpy operations faster than over whole
#: clips; smaller blocks lose it again to the per-call overhead (benchmarks/bench_method.py)
BLOCK = 2048


def blocks(n: int, block: int = BLOCK) -> list[tuple[int, int]]:
    """``(start, stop)`` ranges of at most ``block`` covering ``range(n)``."""
    return [(s, min(n, s + block)) for s in range(0, n, block)]


def sin_cos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sin x, cos x) of radians, elementwise, from one tangent: with u = tan(x/2),
    sin x = 2u / (1 + u^2) and cos x = (1 - u^2) / (1 + u^2).

    Within 2 ulp of ``np.sin`` / ``np.cos`` (tests check 1e-15 over wide ranges, and x at odd
    multiples of pi, where u is ~1e16). numpy's float64 sine and cosine are scalar loops that
    slow down with the argument, so for the pair one tangent is cheaper except at small angles
    (benchmarks/README.md); a lone sine of a small angle is cheaper with ``np.sin``.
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
    (a column gather from the rows seen flat, faster than gathering joints and transposing)."""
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
    C-contiguous, one component plane at a time through flat rows."""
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
    # einsum sums the planes without a temporary per component (adding products makes one each)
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
    """:func:`usdemo.rotations.slerp_unit`, component-major: unit q0, q1 (4, ...), t (...) in [0, 1]."""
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


def left_cumprod(q: np.ndarray, right: np.ndarray | None = None, *, block: int = 1024,
                 out: np.ndarray | None = None) -> np.ndarray:
    """Inclusive left-multiplying prefix product along axis 1 of component-major unit
    quaternions q (4, N, ...): ``out[:, k] = q[:, k] q[:, k-1] ... q[:, 0]``, times
    ``right[:, k]`` on the right when given (``right``: the shape of q). ``out``: a float64
    array of q's shape to write into (a view will do, and ``right`` itself: each block of it is
    read before it is written), returned.

    A blocked scan: the N steps are cut into N/k blocks of k = N^(1/3); one pass scans inside
    every block at once (k vectorised steps over blocks x joints), a second scans the N/k block
    totals (recursively), and one product joins them, ``block`` output frames at a time (arrays
    that stay in cache), with ``right`` in the same pass: about 2 full-size products and a few
    dozen Python-level steps for N = 20,000 instead of N steps of one frame each (a cube-root
    block keeps both scans short; benchmarks/README.md, bench_method). One normalisation at the end (each
    output is a product of some 50 unit quaternions, its norm off by a few ulp).
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[1]
    if out is None:
        out = np.empty(q.shape)
    if n <= 1:
        if right is None:
            out[...] = q
        else:
            normalize(compose(q, right), out=out)
        return out
    k = max(1, int(np.ceil(n ** (1.0 / 3.0))))
    nb = -(-n // k)
    pad = nb * k - n
    rest = q.shape[2:]
    # (4, k, nb, ...): position in block first, so every step of the inner scan is contiguous;
    # frame b * k + i at [:, i, b], the padding after the last frame the identity
    inner = np.empty((4, k, nb) + rest)
    by_frame = inner.swapaxes(1, 2)  # (4, nb, k, ...): frame b * k + i at [:, b, i]
    full = n // k
    by_frame[:, :full] = q[:, :full * k].reshape((4, full, k) + rest)
    if pad:
        by_frame[:, full, :k - pad] = q[:, full * k:]
        by_frame[:, full, k - pad:] = IDENTITY.reshape((4,) + (1,) * (1 + len(rest)))
    for i in range(1, k):  # scan within every block at once, in place
        inner[:, i] = compose(inner[:, i], inner[:, i - 1])
    carry = np.empty((4, nb) + rest)  # product of all steps before block b: a scan of block totals
    carry[:, 0] = IDENTITY.reshape((4,) + (1,) * len(rest))
    if nb > 1:
        left_cumprod(inner[:, -1, :-1], out=carry[:, 1:])
    rows = max(1, block // k)  # block rows of k frames each
    for b0 in range(0, nb, rows):
        b1 = min(nb, b0 + rows)
        f0, f1 = b0 * k, min(n, b1 * k)
        part = compose(by_frame[:, b0:b1], carry[:, b0:b1, None]).reshape((4, -1) + rest)[:, :f1 - f0]
        if right is not None:
            part = compose(part, right[:, f0:f1])
        normalize(part, out=out[:, f0:f1])
    return out
