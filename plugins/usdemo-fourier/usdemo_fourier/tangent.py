"""Rotations as rotation vectors about a per-joint mean: the space the Fourier series live in.

Euler angles wrap at +-180 degrees and quaternions have a sign; a rotation vector (log map)
of each frame's rotation *relative to the joint's mean rotation* has neither problem for the
swings a joint makes about its mean. The log is :func:`usdemo.rotations.log` with
``keep_sign=True`` (the angle from ``atan2(|v|, w)`` without forcing ``w >= 0``), so a
continuous quaternion series gives a continuous vector series even past 180 degrees from the
mean (up to 360); the exp is :func:`usdemo.rotations.exp`.

Shapes: quaternions ``(..., 4)`` scalar-last (x, y, z, w), as everywhere in usdemo; rotation
vectors ``(..., 3)`` in radians, axis times angle.
"""
from __future__ import annotations

import numpy as np

from usdemo import rotations as rot


def karcher_mean(q: np.ndarray, iterations: int = 3) -> np.ndarray:
    """Per-joint mean rotation (J, 4) of frames ``q`` (N, J, 4) whose log-map residuals average 0.

    Starts from the chordal mean (:func:`usdemo.rotations.mean_rotation`) and takes a few
    Gauss-Newton steps; motion that stays within a hemisphere converges in one or two.
    """
    mean = rot.mean_rotation(q, axis=0)
    for _ in range(iterations):
        e = relative(q, mean)
        step = e.mean(axis=0)
        mean = rot.normalize(rot.compose_unit(mean, rot.exp(step)))
    return mean


def relative(q: np.ndarray, mean: np.ndarray, window: slice = slice(None)) -> np.ndarray:
    """Continuous rotation vectors (F, J, 3) of ``mean^-1 * q`` for frames q (F, J, 4), mean (J, 4).

    The sign of each joint's relative quaternions is chosen so that their average w over the
    frames ``window`` is non-negative (the series sits around the identity there, not around
    its antipode).
    """
    rel = rot.compose_unit(rot.inverse(mean)[None], q)
    rel = rot.make_continuous(rel, axis=0)
    flip = rel[window, :, 3].sum(axis=0) < 0
    rel[:, flip] *= -1.0
    return rot.log(rel, keep_sign=True)
