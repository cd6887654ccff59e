"""What the posture-amplitude tests share."""
from __future__ import annotations

import numpy as np

from usdemo import rotations as rot


def max_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The largest geodesic angle (radians) between rotations ``a`` and ``b``."""
    return float(np.max(rot.angle_between(a, b)))
