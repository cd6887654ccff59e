"""BVH rotation channels to quaternions: intrinsic Euler angles in the file's channel order.

``euler_to_quat("ZXY", angles)`` is the rotation ``Rotation.from_euler("ZXY", angles,
degrees=True)`` (uppercase = intrinsic: R = Rz(a0) Rx(a1) Ry(a2), acting on column vectors),
as ``(x, y, z, w)`` quaternions. It is computed here as the Hamilton product of the elementary
half-angle quaternions, in numpy, because scipy's ``from_euler`` costs about a microsecond per
rotation (benchmarks/README.md, bench_bvh). tests/test_bvh_reader.py checks it against scipy
for every order. The sign of the result is not canonicalised (the reader
makes each joint continuous over frames afterwards).
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def _distinct3(order: str, half: np.ndarray) -> np.ndarray:
    """q_i * q_j * q_k for three distinct axes, in closed form (no zero-padded products).

    With u_i x u_j = eps u_k (eps = +1 for a cyclic order), expanding the product gives
    w = c1c2c3 - eps s1s2s3, q_i = s1c2c3 + eps c1s2s3, q_j = c1s2c3 - eps s1c2s3,
    q_k = c1c2s3 + eps s1s2c3.
    """
    i, j, k = (_AXIS[a] for a in order)
    eps = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    s, c = rot.sin_cos(half)
    s1, s2, s3 = s.T
    c1, c2, c3 = c.T
    c1c2, s1s2, s1c2, c1s2 = c1 * c2, s1 * s2, s1 * c2, c1 * s2
    q = np.empty((len(half), 4))
    q[:, 3] = c1c2 * c3 - eps * s1s2 * s3
    q[:, i] = s1c2 * c3 + eps * c1s2 * s3
    q[:, j] = c1s2 * c3 - eps * s1c2 * s3
    q[:, k] = c1c2 * s3 + eps * s1s2 * c3
    return q


def euler_to_quat(order: str, angles_deg: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) xyzw from intrinsic Euler angles ``angles_deg`` (N, k) in degrees.

    order: k axis letters (1 <= k <= 3, each of X, Y, Z; case-insensitive), the order the
    channels appear in the file; column i of ``angles_deg`` is the angle about ``order[i]``.
    """
    order = order.upper()
    angles = np.asarray(angles_deg, dtype=np.float64)
    if (angles.ndim != 2 or angles.shape[1] != len(order) or not 1 <= len(order) <= 3
            or set(order) - set(_AXIS)):
        raise ValueError(f"angles of shape {angles.shape} do not match Euler order {order!r}")
    half = np.radians(angles) * 0.5
    if len(set(order)) == len(order):
        # pad to three distinct axes with zero angles: the same rotation, one closed form
        missing = [a for a in "XYZ" if a not in order]
        full = order + "".join(missing[:3 - len(order)])
        if len(order) < 3:
            half = np.concatenate([half, np.zeros((len(half), 3 - len(order)))], axis=1)
        return _distinct3(full, half)
    s, c = rot.sin_cos(half)
    q = None
    for i, axis in enumerate(order):  # a repeated axis (e.g. "ZXZ"): the general product
        e = np.zeros((len(angles), 4))
        e[:, _AXIS[axis]] = s[:, i]
        e[:, 3] = c[:, i]
        q = e if q is None else rot.compose_unit(q, e)
    return q
