"""The latitude/longitude of the swing axes (paper section 2.3), for eq. (5)'s box.

The swings themselves, eq. (1)-(2), are :mod:`usdemo.motion.swing`.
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
Vectors and axes are component-major, (3, n, J).
"""
from __future__ import annotations

import numpy as np

from ... import rotations as rot
from ...rotations import _kernels as qk
from ...rotations._kernels import blocks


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
        flat = a - qk.dot(a, p) * p  # projected before summing: precise when they hug the pole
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
