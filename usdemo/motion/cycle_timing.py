"""The speed ratio of an emotion: how much longer (> 1) or shorter one cycle of E takes than of B.

    ratio = P_E / P_B          P: gait period, seconds (:func:`usdemo.metrics.timing.gait_period`)

The paper's eq. 9 uses clip lengths n_E / n_B, which count how many cycles a take happens to
hold as much as how fast they are. When either clip has no gait period (a bow, a punch), the
ratio of motion-energy durations is used instead:

    e_f = sum_j |log(q_j,f^-1 q_j,f+1)| * fps        total angular speed of all joints, rad/s
    active = e_f >= ``energy_share`` * P95(e)         frames where the body clearly moves
    duration = (last active - first active + 1) / fps

so a take's still lead-in and tail do not count. The ratio is clamped to [1/max_ratio, max_ratio].
"""
from __future__ import annotations

import math

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..errors import UsdemoError
from .gait import gait_period

ENERGY_SHARE = 0.25


def energy_duration(clip: Clip, energy_share: float = ENERGY_SHARE) -> float:
    """Seconds between the first and the last frame of clear motion (module docstring)."""
    q = clip.rotations
    if clip.n_frames < 2:
        return clip.n_frames / clip.fps
    step = np.linalg.norm(rot.log(rot.compose_unit(rot.inverse(q[:-1]), q[1:])), axis=-1).sum(axis=1) * clip.fps
    hi = float(np.percentile(step, 95))
    if not hi > 0:
        return clip.n_frames / clip.fps
    active = np.flatnonzero(step >= energy_share * hi)
    return float(active[-1] - active[0] + 1) / clip.fps


def _period(clip: Clip) -> float:
    """The gait period, NaN when there is none or the skeleton has no legs to find it from."""
    try:
        return gait_period(clip)
    except UsdemoError:
        return math.nan


def speed_ratio(neutral: Clip, emotional: Clip, max_ratio: float) -> tuple[float, str]:
    """(ratio, how): ``how`` is "period" or "energy" (module docstring)."""
    p_b, p_e = _period(neutral), _period(emotional)
    if math.isfinite(p_b) and math.isfinite(p_e) and p_b > 0 and p_e > 0:
        ratio, how = p_e / p_b, "period"
    else:
        ratio, how = energy_duration(emotional) / energy_duration(neutral), "energy"
    return float(np.clip(ratio, 1.0 / max_ratio, max_ratio)), how
