"""Joint-vector swings, paper eq. (1)-(2): how far and about which axis each joint vector turns.

For joint i between frames f and f+1, with joint vectors v_f = R_f d in the parent's frame
(d from :func:`usdemo.motion.directions.bone_directions`):

    (1) theta_f = angle(v_f, v_f+1)            computed as atan2(|v_f x v_f+1|, v_f . v_f+1)
    (2) r_f = v_f x v_f+1                       kept as the unit axis r_f / |r_f|

atan2 instead of arccos keeps the precision of small angles (arccos loses half the digits near
1). Where |v_f x v_f+1| is below ``DEFINED`` the axis is undefined: theta is still measured (0
or pi) and the axis is zero and masked. The variance-bbox estimator and the style metrics
measure the same swings, so both take them from here.

Shapes: F frames, J joints; features have F-1 entries. Vectors are component-major,
(3, F, J) (:mod:`usdemo.rotations._kernels`: every elementwise step over contiguous planes); the
joint_vectors and features_of_vectors wrappers take and give the interleaved (F, J, 3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..rotations import _kernels as qk
from ..rotations._kernels import blocks
from .directions import bone_directions

#: |v_f x v_f+1| below this leaves the axis undefined (theta ~ 0 or ~ pi)
DEFINED = 1e-12


@dataclass(frozen=True)
class Features:
    """Eq. (1)-(2) for every joint and pair of consecutive frames, component-major.

    dirs: (J, 3) joint-vector direction in each joint's own frame.
    v: (3, F, J) unit joint vectors in the parent's frame.
    theta: (F-1, J) rotation amount, radians, >= 0.
    axis: (3, F-1, J) unit rotation axes (parent's frame), 0 where undefined.
    defined: (F-1, J) bool, the axis is defined.
    """

    dirs: np.ndarray
    v: np.ndarray
    theta: np.ndarray
    axis: np.ndarray
    defined: np.ndarray


def vectors_cm(rotations: np.ndarray, dirs: np.ndarray, joints: np.ndarray | None = None) -> np.ndarray:
    """v = R d -> (3, F, K) unit vectors, for (K, 3) directions and either component-major
    rotations (4, F, K), or (``joints`` given) a clip's interleaved rotations (F, J, 4) of
    which those joints' planes are gathered a block of frames at a time (in cache: no
    whole-clip copy)."""
    n = rotations.shape[0 if joints is not None else 1]
    out = np.empty((3, n, len(dirs)))
    d = dirs.T[:, None, :]  # (3, 1, K)
    for s, e in blocks(n):
        q = qk.gather(rotations[s:e], joints) if joints is not None else rotations[:, s:e]
        v = qk.rotate(q, d, out=out[:, s:e])
        v /= np.sqrt(qk.dot(v, v))
    return out


def steps_cm(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (1)-(2) from joint vectors (3, F, J): theta (F-1, J), unit axis (3, F-1, J), defined;
    a block of frames at a time."""
    n = v.shape[1] - 1
    shape = (max(n, 0),) + v.shape[2:]
    theta = np.empty(shape)
    defined = np.empty(shape, dtype=bool)
    axis = np.empty((3,) + shape)
    for s, e in blocks(n):
        a, b = v[:, s:e], v[:, s + 1:e + 1]
        c = qk.cross(a, b)
        sn = np.sqrt(qk.dot(c, c))
        np.arctan2(sn, qk.dot(a, b), out=theta[s:e])
        ok = np.greater(sn, DEFINED, out=defined[s:e])
        np.multiply(c, np.divide(1.0, sn, out=np.zeros_like(sn), where=ok), out=axis[:, s:e])
    return theta, axis, defined


def joint_vectors(rotations: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """v = R d: (F, J, 4) local rotations and (J, 3) directions -> (F, J, 3) unit vectors."""
    rotations = np.asarray(rotations, dtype=np.float64)
    v = vectors_cm(rotations, np.asarray(dirs, dtype=np.float64), np.arange(rotations.shape[1]))
    return np.moveaxis(v, 0, -1)


def features_of_vectors(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (1)-(2) from joint vectors (F, J, 3): theta (F-1, J), unit axis (F-1, J, 3), defined."""
    theta, axis, defined = steps_cm(qk.gather(v))
    return theta, np.moveaxis(axis, 0, -1), defined


def features(clip: Clip, joints: np.ndarray | None = None, dirs: np.ndarray | None = None, *,
             rotations: np.ndarray | None = None) -> Features:
    """The features of ``clip``'s joints (all, or the indices ``joints`` (K,), in that order).

    ``dirs``: the clip's (J, 3) joint-vector directions if already known (else computed);
    ``rotations``: those joints' rotations, component-major (4, F, K), if the caller already
    gathered them (:func:`usdemo.rotations._kernels.gather`).
    """
    if dirs is None:
        dirs, _ = bone_directions(clip)
    if joints is not None:
        dirs = dirs[joints]
    if rotations is None:
        v = vectors_cm(clip.rotations, dirs, np.arange(clip.n_joints) if joints is None else joints)
    else:
        v = vectors_cm(rotations, dirs)
    theta, axis, defined = steps_cm(v)
    return Features(dirs=dirs, v=v, theta=theta, axis=axis, defined=defined)
