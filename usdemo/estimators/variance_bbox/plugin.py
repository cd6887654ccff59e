"""The ``variance-bbox`` estimator's plugin glue: its parameters, record and hook (docs/method.md).

estimate(neutral, emotional, params): per joint, alpha from the RMS of the per-frame rotation
amounts (eq. 3-4), beta and gamma from the latitude/longitude widths of the rotation-axis box
(eq. 5), the posture offsets of section 2.5 (:mod:`.component`) and the duration ratio of eq. 9.
apply(component, target, intensity, params): eq. 6-8 on the target's features, the paper's
frame-by-frame rebuild with the target's twist, then the retiming of eq. 9 (:mod:`.synthesis`).

Intensity s scales every factor multiplicatively: alpha^s, beta^s, gamma^s, ratio^s and the
posture offset P^s (slerp from identity). s = 0 returns the target itself, s = 1 the paper's
result; s > 1 extrapolates and s < 0 goes the other way.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ... import clip_ops
from ...clip import Clip
from ...component.model import EmotionComponent
from ...hookspecs import hookimpl
from ...motion.directions import bone_directions, world_oriented
from ...params import Param
from ...records import EstimatorSpec
from . import component as comp
from . import synthesis

NAME = "variance-bbox"
VERSION = "1"

#: the parameters estimate records and apply reads
PARAMS: dict[str, Param] = {
    "axis_min_ratio": Param(0.1, "axes of steps with theta below this fraction of the joint's RMS theta are "
                                 "left out of the box (their direction is noise)", minimum=0.0, maximum=1.0),
    "box_trim": Param(0.0, "0 = the paper's bounding box (min/max); q > 0 = the q and 1-q quantiles",
                      minimum=0.0, maximum=0.5),
    "static_speed": Param(0.05, "rad/s: a joint with RMS angular speed below this is static (alpha floor)",
                          minimum=0.0, above=True),
    "min_width": Param(math.radians(2.0), "radians: floor for box widths (hinge joints have ~0)",
                       minimum=0.0, above=True),
    "max_ratio": Param(4.0, "alpha, beta and gamma are clamped to [1/max_ratio, max_ratio]", minimum=1.0),
    "pose_offset": Param("initial", "'initial' = E0 B0^-1 (the paper), 'mean' = mean(E) mean(B)^-1, "
                                    "'none' = O starts from T's first pose",
                         choices=("initial", "mean", "none")),
    "drift_window": Param(0.0, "seconds; > 0 pulls the moving average of O's deviation from T back to "
                               "the posture offset (0 = the paper's plain integration)", minimum=0.0),
    "timing": Param("eq9", "'eq9' = resample to (n_E/n_B) n_T frames, 'none' = keep n_T",
                    choices=("eq9", "none")),
}
_ESTIMATE_KEYS = ("axis_min_ratio", "box_trim", "static_speed", "min_width", "max_ratio")


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any]) -> EmotionComponent:
    """The emotion component of ``emotional`` relative to ``neutral`` (same joint names and order);
    ``params``: every parameter, typed (the host's, or ``SPEC.resolve(...)``)."""
    p = dict(params)
    values, fallbacks = comp.estimate(neutral, emotional, **{k: p[k] for k in _ESTIMATE_KEYS})
    _, how = bone_directions(neutral)
    mask, _ = world_oriented(neutral)
    return EmotionComponent(
        estimator=NAME, estimator_version=VERSION, joints=neutral.joints, values=values,
        frame_ratio=clip_ops.duration_ratio(neutral, emotional), params=p, fallbacks=fallbacks,
        extra={"joint_vector_rule": dict(zip(neutral.joints, how)),
               "world_oriented_joints": [n for n, m in zip(neutral.joints, mask) if m],
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames},
               "fps": {"neutral": neutral.fps, "emotional": emotional.fps}})


def apply(component: EmotionComponent, target: Clip, intensity: float, params: Mapping[str, Any]) -> Clip:
    """``target`` with ``component`` added at ``intensity``; ``params`` as for :func:`estimate`."""
    return synthesis.apply_component(component, target, float(intensity), params)


SPEC = EstimatorSpec(
    name=NAME,
    description="Higashi et al.: per-joint rotation-amount RMS ratio and rotation-axis "
                "latitude/longitude box ratios, rebuilt frame by frame, retimed by n_E/n_B",
    estimate=estimate, apply=apply, version=VERSION, params=PARAMS,
    min_frames=3, min_frames_reason="eq. 1 measures motion between consecutive frames",
    # ratios of variances and boxes raised to s: at 2 the Bandai exhausted walk already turns a
    # run's joints by 87 degrees (95th percentile), at 3 by 142 (benchmarks/bench_intensity.py)
    intensity_range=(0.0, 2.0))


@hookimpl
def usdemo_estimators():
    return [SPEC]
