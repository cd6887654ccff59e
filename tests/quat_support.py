"""Random unit quaternions for the rotation tests."""
from __future__ import annotations

from scipy.spatial.transform import Rotation


def random_quats(n, k, seed):
    return Rotation.random(n * k, random_state=seed).as_quat().reshape(n, k, 4)
