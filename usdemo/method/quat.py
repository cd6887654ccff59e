"""Raw quaternion kernels the method needs in bulk: the Hamilton product and its prefix scan.

Quaternions are scalar-last ``(x, y, z, w)`` like everywhere in usdemo (:mod:`usdemo.rotations`);
``mul(a, b)`` is the rotation "apply b, then a". These are plain numpy so that a product over
20,000 frames x 60 joints costs a few array operations instead of a scipy object per step.
"""
from __future__ import annotations

import numpy as np

_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of (..., 4) quaternions (x, y, z, w), broadcast."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (= inverse for unit quaternions), (..., 4)."""
    out = np.array(q, dtype=np.float64)
    out[..., :3] *= -1.0
    return out


def log(q: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3), angle in [0, pi], of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    q = np.where(q[..., 3:] < 0, -q, q)
    s = np.sqrt(np.einsum("...i,...i->...", q[..., :3], q[..., :3]))
    angle = 2.0 * np.arctan2(s, q[..., 3])
    # angle / s -> 2 as s -> 0
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., :3] * scale[..., None]


def exp(rv: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation vectors (..., 3)."""
    rv = np.asarray(rv, dtype=np.float64)
    angle = np.sqrt(np.einsum("...i,...i->...", rv, rv))
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([rv * scale[..., None], np.cos(half)[..., None]], axis=-1)


def from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) of rotations by ``angle`` (...,) radians about unit ``axis`` (..., 3)."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)
    return np.concatenate([np.asarray(axis, float) * np.sin(half)[..., None], np.cos(half)[..., None]],
                          axis=-1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (..., 3) vectors, broadcast (numpy's np.cross, without its axis shuffling)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4): ``v + 2 u x (u x v + w v)``."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u, w = q[..., :3], q[..., 3:]
    t = cross(u, v) + w * v
    return v + 2.0 * cross(u, t)


def normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4); inputs are assumed non-zero."""
    return q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Shortest-path spherical interpolation of (..., 4) quaternions at fractions t (...,).

    Plain numpy (the same result as :func:`usdemo.rotations.slerp`, several times faster on
    millions of quaternions); nearly equal pairs fall back to normalised linear interpolation.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    dot = np.einsum("...i,...i->...", q0, q1)
    q1 = np.where(dot[..., None] < 0, -q1, q1)
    dot = np.minimum(np.abs(dot), 1.0)
    omega = np.arccos(dot)
    sin = np.sin(omega)
    small = sin < 1e-6
    safe = np.where(small, 1.0, sin)
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / safe)
    w1 = np.where(small, t, np.sin(t * omega) / safe)
    return normalize(w0[..., None] * q0 + w1[..., None] * q1)


def left_cumprod(q: np.ndarray) -> np.ndarray:
    """Inclusive left-multiplying prefix product along axis 0: ``out[k] = q[k] q[k-1] ... q[0]``.

    q: (N, ..., 4). A blocked scan: the N steps are cut into ~sqrt(N) blocks of ~sqrt(N); one
    pass scans inside every block at once (sqrt(N) vectorised steps over blocks x joints), a
    second scans the sqrt(N) block totals (recursively), and one product joins them. About 2 full-size
    products and 2 sqrt(N) small Python steps, instead of N steps of one frame each; one
    normalisation at the end (the norm of a product of 2 sqrt(N) unit quaternions is off by
    ~sqrt(N) ulp).
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    if n <= 1:
        return q.copy()
    k = max(1, int(np.ceil(np.sqrt(n))))
    nb = -(-n // k)
    pad = nb * k - n
    rest = q.shape[1:]
    blocks = np.concatenate([q, np.broadcast_to(_IDENTITY, (pad,) + rest)], axis=0) if pad else q
    # (k, nb, ...): position in block first, so every step of the inner scan is contiguous
    blocks = np.ascontiguousarray(blocks.reshape((nb, k) + rest).swapaxes(0, 1))
    inner = np.empty_like(blocks)
    inner[0] = blocks[0]
    for i in range(1, k):  # scan within every block at once
        inner[i] = mul(blocks[i], inner[i - 1])
    carry = np.empty((nb,) + rest)  # product of all steps before block b: a scan of block totals
    carry[0] = _IDENTITY
    if nb > 1:
        carry[1:] = left_cumprod(inner[-1, :-1])
    out = mul(inner, carry[None]).swapaxes(0, 1)
    return normalize(out.reshape((nb * k,) + rest)[:n])
