"""Motion features, paper eq. (1)-(2), and the latitude/longitude of their axes (section 2.3).

For joint i between frames f and f+1, with joint vectors v_f = R_f d in the parent's frame
(:mod:`usdemo.method.directions`):

    (1) theta_f = angle(v_f, v_f+1)            computed as atan2(|v_f x v_f+1|, v_f . v_f+1)
    (2) r_f = v_f x v_f+1                       kept as the unit axis r_f / |r_f|

atan2 instead of arccos keeps the precision of small angles (arccos loses half the digits near
1). Where |v_f x v_f+1| is below ``DEFINED`` the axis is undefined: theta is still measured (0
or pi) and the axis is zero and masked.

Axis coordinates, per joint and per clip (the paper does not say which sphere):
  pole   = the clip's mean joint vector (every axis r_f is perpendicular to v_f, so the axes
           gather along the great circle around the bone, far from this pole);
  e1     = the principal direction of the axes projected on that great circle (lon = lat = 0);
  e2     = pole x e1.
Each axis is folded to the hemisphere r . e1 >= 0, and the sign moves into theta (a swing
back and forth flips r every half cycle; unfolded, the two halves would sit at opposite ends
of the sphere and the "bounding box" would span it). Then
  latitude  phi = asin(r . pole)            in [-pi/2, pi/2]
  longitude psi = atan2(r . e2, r . e1)     in [-pi/2, pi/2]: no wrap-around by construction.
Shapes: F frames, J joints; features have F-1 entries. Vectors are component-major,
(3, F, J) (:mod:`usdemo.component_major`: every elementwise step over contiguous planes); the
joint_vectors and features_of_vectors wrappers take and give the interleaved (F, J, 3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import component_major as cm
from .. import rotations as rot
from ..clip import Clip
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


#: frames per block for elementwise work: one block's arrays (2048 frames x 16 joints x 4
#: floats = 1 MB) stay in cache, which makes a chain of numpy operations up to 3x faster than
#: over whole clips; smaller blocks lose it again to the per-call overhead (measured with
#: benchmarks/bench_method.py: 512, 1024, 2048, 4096 frames)
BLOCK = 2048


def blocks(n: int, block: int = BLOCK) -> list[tuple[int, int]]:
    """``(start, stop)`` ranges of at most ``block`` covering ``range(n)``."""
    return [(s, min(n, s + block)) for s in range(0, n, block)]


def vectors_cm(rotations: np.ndarray, dirs: np.ndarray, joints: np.ndarray | None = None) -> np.ndarray:
    """v = R d -> (3, F, K) unit vectors, for (K, 3) directions and either component-major
    rotations (4, F, K), or (``joints`` given) a clip's interleaved rotations (F, J, 4) of
    which those joints' planes are gathered a block of frames at a time (in cache: no
    whole-clip copy)."""
    n = rotations.shape[0 if joints is not None else 1]
    out = np.empty((3, n, len(dirs)))
    d = dirs.T[:, None, :]  # (3, 1, K)
    for s, e in blocks(n):
        q = cm.gather(rotations[s:e], joints) if joints is not None else rotations[:, s:e]
        v = cm.rotate(q, d, out=out[:, s:e])
        v /= np.sqrt(cm.dot(v, v))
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
        c = cm.cross(a, b)
        sn = np.sqrt(cm.dot(c, c))
        np.arctan2(sn, cm.dot(a, b), out=theta[s:e])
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
    theta, axis, defined = steps_cm(cm.gather(v))
    return theta, np.moveaxis(axis, 0, -1), defined


def features(clip: Clip, joints: np.ndarray | None = None, dirs: np.ndarray | None = None, *,
             rotations: np.ndarray | None = None) -> Features:
    """The features of ``clip``'s joints (all, or the indices ``joints`` (K,), in that order).

    ``dirs``: the clip's (J, 3) joint-vector directions if already known (else computed);
    ``rotations``: those joints' rotations, component-major (4, F, K), if the caller already
    gathered them (:func:`usdemo.component_major.gather`).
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


def _perpendicular(n: np.ndarray) -> np.ndarray:
    """Some unit vector perpendicular to each unit n (J, 3)."""
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    p = np.cross(n, helper)
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def axis_frames(v: np.ndarray, axis: np.ndarray, use: np.ndarray) -> np.ndarray:
    """Per-joint latitude/longitude frames (J, 3, 3): rows e1, e2, pole.

    v: (3, F, J) joint vectors; axis: (3, F-1, J) unit axes; use: (F-1, J) which axes count.
    e1 is the principal direction of the used axes projected on the pole's great circle.
    """
    pole = v.mean(axis=1).T  # (J, 3)
    n = np.linalg.norm(pole, axis=-1)
    pole = np.where(n[:, None] > 1e-6, pole / np.maximum(n, 1e-300)[:, None], v[:, 0].T)  # bone spins round
    scatter = np.zeros((len(pole), 3, 3))
    p = pole.T[:, None, :]  # (3, 1, J)
    for s, e in blocks(axis.shape[1]):
        a = axis[:, s:e]
        flat = a - cm.dot(a, p) * p  # projected before summing: precise when they hug the pole
        flat *= use[s:e]
        scatter += np.matmul(flat.transpose(2, 0, 1), flat.transpose(2, 1, 0))  # (J, 3, 3)
    w, vecs = np.linalg.eigh(scatter)
    e1 = vecs[..., -1]
    e1 = e1 - np.sum(e1 * pole, axis=-1, keepdims=True) * pole
    ok = (w[:, -1] > 1e-24) & (np.linalg.norm(e1, axis=-1) > 1e-6)
    e1 = np.where(ok[:, None], e1 / np.maximum(np.linalg.norm(e1, axis=-1, keepdims=True), 1e-300),
                  _perpendicular(pole))
    e2 = np.cross(pole, e1)
    return np.stack([e1, e2, pole], axis=1)


def folded_coordinates(axis: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fold axes (3, n, J) to r . e1 >= 0: (sign (n, J), coordinates (3, n, J) along e1, e2,
    pole, the first >= 0)."""
    c = np.empty(axis.shape)
    for m in range(3):  # c_m = r . frames[:, m]
        f = frames[:, m]
        np.multiply(axis[0], f[:, 0], out=c[m])
        c[m] += axis[1] * f[:, 1]
        c[m] += axis[2] * f[:, 2]
    sign = np.where(c[0] < 0, -1.0, 1.0)
    c *= sign
    return sign, c


def lat_lon(axis: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fold axes (3, n, J) to r . e1 >= 0 and give (sign (n, J), latitude, longitude) radians."""
    sign, lat, lon = (np.empty(axis.shape[1:]) for _ in range(3))
    for s, e in blocks(axis.shape[1]):
        sign[s:e], c = folded_coordinates(axis[:, s:e], frames)
        np.arcsin(np.clip(c[2], -1.0, 1.0), out=lat[s:e])
        np.arctan2(c[1], c[0], out=lon[s:e])
    return sign, lat, lon


def longitude_slope(c: np.ndarray) -> np.ndarray:
    """tan(longitude) of folded coordinates (3, ...): c_e2 / c_e1 (+-inf on the e1 = 0 great
    circle, 0 at the poles). Increasing with the longitude, so a box over it is the box over
    the longitude, through arctan of its two ends."""
    x, y = np.abs(c[0]), c[1]  # abs: x >= 0 after folding, but may be -0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((x == 0) & (y == 0), 0.0, y / x)


def from_lat_lon(lat: np.ndarray, lon: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Unit axes (3, n, J) from latitude/longitude (n, J) in per-joint frames (J, 3, 3)."""
    s_lat, c_lat = rot.sin_cos(lat)
    s_lon, c_lon = rot.sin_cos(lon)
    coords = (c_lat * c_lon, c_lat * s_lon, s_lat)  # along e1, e2, pole
    out = np.empty((3,) + np.shape(lat))
    for i in range(3):  # r_i = sum_m coords_m frames[:, m, i]
        np.multiply(coords[0], frames[:, 0, i], out=out[i])
        out[i] += coords[1] * frames[:, 1, i]
        out[i] += coords[2] * frames[:, 2, i]
    return out
