"""Quality metrics on Clips: numpy and scipy only, each module documents its formulas.

- :mod:`.style`: per-joint sigma (rad/frame, rad/s), axis-box widths, mean posture, trunk lean;
- :mod:`.timing`: duration, gait period (autocorrelation), root speed;
- :mod:`.alignment`: DTW on root-relative positions, joint position and rotation errors after it;
- :mod:`.plausibility`: foot skating, ground penetration, bone length deviation, jerk;
- :mod:`.distance`: the style distance d(X, G), the noise floor and the share of the gap closed;

What they share with the estimators (landmarks, heading frames, joint-vector swings, gait
period, foot contacts) is :mod:`usdemo.motion`; a metric never imports an estimator, so the
judge cannot share code with what it judges (an import-linter contract in pyproject.toml).
"""
from __future__ import annotations

from .alignment import Alignment, align, dtw
from .distance import StyleDistance, gap_closed, mean_distance, noise_floor, style_distance
from .plausibility import Plausibility
from .style import StyleStats, style_stats
from .timing import gait_period, root_speed

__all__ = ["Alignment", "Plausibility", "StyleDistance", "StyleStats", "align", "dtw", "gait_period",
           "gap_closed", "mean_distance", "noise_floor", "root_speed",
           "style_distance", "style_stats"]
