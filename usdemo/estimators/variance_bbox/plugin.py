"""The ``variance-bbox`` estimator's plugin glue: its parameters, record and hook (docs/method.md).

estimate(neutral, emotional, params): per joint, alpha from the RMS of the per-frame rotation
amounts (eq. 3-4), beta and gamma from the latitude/longitude widths of the rotation-axis box
(eq. 5), the posture offsets of section 2.5 (:mod:`.component`) and the ratios of eq. 9 (gait
periods and clip durations). apply(component, target, intensity, params): eq. 6-8 on the
target's features, the frame-by-frame rebuild with the target's twist, the posture offset, then
the retiming of eq. 9 (:mod:`.synthesis`). Where the paper leaves a choice open, the defaults are
the measured ones and ``LITERAL_PARAMS`` the literal reading (docs/method.md).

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
VERSION = "2"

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
    "pose_offset": Param("mean", "'mean' = mean(E) mean(B)^-1, 'initial' = E0 B0^-1 (the first frames), "
                                 "'none' = no offset", choices=("mean", "initial", "none")),
    "offset_on": Param("every-pose", "'every-pose' = the offset turns every rebuilt pose (O_f = P R_f), "
                                     "'first-pose' = only O's initial pose, the features integrate from it",
                       choices=("every-pose", "first-pose")),
    "drift_window": Param(2.0, "seconds; > 0 pulls the moving average of O's deviation from T back to "
                               "the posture offset (0 = plain integration)", minimum=0.0),
    "speed_in_alpha": Param("removed", "'removed' = alpha of E brought to B's speed by the ratio of eq. 9 "
                                       "(speed counted once, by eq. 9), 'kept' = alpha of E's own frames",
                            choices=("removed", "kept")),
    "timing": Param("period", "eq. 9's ratio: 'period' = of gait periods (else of clip durations), "
                              "'eq9' = of clip durations n_E/n_B, 'none' = keep n_T",
                    choices=("period", "eq9", "none")),
}
#: the paper read literally, where a default reads it otherwise (docs/method.md, "Decisions, measured")
LITERAL_PARAMS = {"pose_offset": "initial", "offset_on": "first-pose", "drift_window": 0.0,
                  "speed_in_alpha": "kept", "timing": "eq9"}
_ESTIMATE_KEYS = ("axis_min_ratio", "box_trim", "static_speed", "min_width", "max_ratio")


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any]) -> EmotionComponent:
    """The emotion component of ``emotional`` relative to ``neutral`` (same joint names and order);
    ``params``: every parameter, typed (the host's, or ``SPEC.resolve(...)``)."""
    p = dict(params)
    values, fallbacks = comp.estimate(neutral, emotional, **{k: p[k] for k in _ESTIMATE_KEYS})
    durations = clip_ops.duration_ratio(neutral, emotional)
    periods = {"neutral": comp.gait_period_or_nan(neutral), "emotional": comp.gait_period_or_nan(emotional)}
    found = all(math.isfinite(x) and x > 0 for x in periods.values())
    ratio = periods["emotional"] / periods["neutral"] if found else durations
    # periods of two different cycles (a harmonic found in one clip only) are not a speed change
    found = found and 1.0 / p["max_ratio"] <= ratio <= p["max_ratio"]
    ratio, ratio_from = (ratio, "periods") if found else (durations, "durations")
    periods = {k: (x if math.isfinite(x) else None) for k, x in periods.items()}  # JSON has no NaN
    _, how = bone_directions(neutral)
    mask, _ = world_oriented(neutral)
    return EmotionComponent(
        estimator=NAME, estimator_version=VERSION, joints=neutral.joints, values=values,
        frame_ratio=ratio, params=p, fallbacks=fallbacks,
        extra={"eq9_ratio": durations, "timing_from": ratio_from, "periods": periods,
               "joint_vector_rule": dict(zip(neutral.joints, how)),
               "world_oriented_joints": [n for n, m in zip(neutral.joints, mask) if m],
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames},
               "fps": {"neutral": neutral.fps, "emotional": emotional.fps}})


def apply(component: EmotionComponent, target: Clip, intensity: float, params: Mapping[str, Any]) -> Clip:
    """``target`` with ``component`` added at ``intensity``; ``params`` as for :func:`estimate`."""
    return synthesis.apply_component(component, target, float(intensity), params)


SPEC = EstimatorSpec(
    name=NAME,
    description="Higashi et al.: per-joint rotation-amount RMS ratio and rotation-axis "
                "latitude/longitude box ratios, rebuilt frame by frame, retimed by eq. 9 (gait periods)",
    estimate=estimate, apply=apply, version=VERSION, params=PARAMS,
    min_frames=3, min_frames_reason="eq. 1 measures motion between consecutive frames",
    # ratios of variances and boxes raised to s: at 2 the Bandai exhausted walk already turns a
    # run's joints by 87 degrees (95th percentile), at 3 by 142 (benchmarks/bench_intensity.py)
    intensity_range=(0.0, 2.0))


@hookimpl
def usdemo_estimators():
    return [SPEC]
