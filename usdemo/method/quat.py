"""Quaternion kernels the method needs beyond :mod:`usdemo.rotations`: log/exp maps, axis-angle,
the cross product and the prefix product of a sequence of rotations.

Quaternions are scalar-last ``(x, y, z, w)`` like everywhere in usdemo; the product, inverse,
rotate, normalize and slerp are :mod:`usdemo.rotations`' (``compose_unit(a, b)`` is the rotation
"apply b, then a"). All plain numpy, so that work over 20,000 frames x 60 joints costs a few
array operations instead of a scipy object per step. The prefix product is component-major,
(4, N, ...) (:mod:`usdemo.component_major`), like the rest of the method's rebuild; the others
take the interleaved (..., 4) and (..., 3) layout.
"""
from __future__ import annotations

import numpy as np

from .. import component_major as cm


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
    axis = np.asarray(axis, dtype=np.float64)
    angle = np.asarray(angle, dtype=np.float64)
    shape = np.broadcast_shapes(axis.shape[:-1], angle.shape)
    axis = np.moveaxis(np.broadcast_to(axis, shape + (3,)), -1, 0)
    return np.moveaxis(cm.from_axis_angle(axis, angle), 0, -1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (..., 3) vectors, broadcast (numpy's np.cross, without its axis shuffling)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.moveaxis(cm.cross(np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0)), 0, -1)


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
    that stay in cache), with ``right`` in the same pass. About 2 full-size products and ~80
    Python-level steps for N = 20,000 (k = sqrt(N) took ~165, and the scan 1.4x as long: each
    step's overhead outweighs its arithmetic), instead of N steps of one frame each; one
    normalisation at the end (each output is a product of some 50 unit quaternions, its norm off
    by a few ulp).
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[1]
    if out is None:
        out = np.empty(q.shape)
    if n <= 1:
        if right is None:
            out[...] = q
        else:
            cm.normalize(cm.compose(q, right), out=out)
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
        by_frame[:, full, k - pad:] = cm.IDENTITY.reshape((4,) + (1,) * (1 + len(rest)))
    for i in range(1, k):  # scan within every block at once, in place
        inner[:, i] = cm.compose(inner[:, i], inner[:, i - 1])
    carry = np.empty((4, nb) + rest)  # product of all steps before block b: a scan of block totals
    carry[:, 0] = cm.IDENTITY.reshape((4,) + (1,) * len(rest))
    if nb > 1:
        left_cumprod(inner[:, -1, :-1], out=carry[:, 1:])
    rows = max(1, block // k)  # block rows of k frames each
    for b0 in range(0, nb, rows):
        b1 = min(nb, b0 + rows)
        f0, f1 = b0 * k, min(n, b1 * k)
        part = cm.compose(by_frame[:, b0:b1], carry[:, b0:b1, None]).reshape((4, -1) + rest)[:, :f1 - f0]
        if right is not None:
            part = cm.compose(part, right[:, f0:f1])
        cm.normalize(part, out=out[:, f0:f1])
    return out
