"""Timing of a clip: duration, gait cycle period (:mod:`usdemo.motion.gait`), root speed."""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from ..motion.directions import up_vector
from ..motion.gait import gait_period
from ..motion.landmarks import body, world_m

__all__ = ["duration", "gait_period", "root_speed"]


def root_speed(clip: Clip) -> float:
    """Mean horizontal speed of the pelvis over the clip, m/s (net distance / duration)."""
    if clip.n_frames < 2:
        return 0.0
    pos, _ = world_m(clip)
    p = pos[:, body(clip).pelvis]
    d = p[-1] - p[0]
    d = d - (d @ up_vector(clip)) * up_vector(clip)
    return float(np.linalg.norm(d) / clip.duration)


def duration(clip: Clip) -> float:
    """Seconds from the first frame to the last."""
    return clip.duration
