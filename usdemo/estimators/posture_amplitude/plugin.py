"""The ``posture-amplitude`` estimator's plugin glue: its parameters, record and hook.

Beyond the paper (docs/method.md, "Beyond the paper: posture-amplitude"). It keeps the paper's
idea (per-joint emotion components from one neutral/emotional pair, applied to any action,
periodic or not) and replaces the measurements the Bandai captures showed to break:
estimate is :mod:`.component` (change of mean posture, deviation amplitude, cycle timing),
apply is :mod:`.synthesis` (no integration); the host's feet stage (:mod:`usdemo.feet`) keeps
planted feet planted, as for every estimator.

w_P = ``posture_weight``, w_A = ``amplitude_weight``: one pair of captures is a noisy estimate
of an emotion, so the estimate is shrunk toward "no change"; the defaults were chosen on the
shipped case files (docs/method.md: the reason and the ablation).
s = 0 returns T; E = B gives P = identity, K = I and ratio 1, so O = T exactly.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...clip import Clip
from ...component.model import EmotionComponent
from ...hookspecs import hookimpl
from ...params import Param
from ...records import EstimatorSpec
from .component import estimate_component
from .synthesis import apply_component

NAME = "posture-amplitude"
VERSION = "1"

#: parameter -> Param(default, description, checks)
PARAMS: dict[str, Param] = {
    "posture": Param(True, "add the change of mean posture P = M_E M_B^-1"),
    "posture_weight": Param(0.5, "share of P applied (an exponent: 0 = none, 1 = E's full offset)", minimum=0.0),
    "amplitude": Param("principal", "'principal' = per-axis deviation gains in B's principal axes, "
                                    "'isotropic' = one gain per joint, 'none' = keep T's amplitude",
                       choices=("principal", "isotropic", "none")),
    "amplitude_weight": Param(0.3, "share of the amplitude change applied (an exponent on K)", minimum=0.0),
    "timing": Param("none", "'period' = retime by P_E/P_B (gait periods, else motion-energy durations), "
                            "'eq9' = the paper's n_E/n_B, 'none' = keep T's timing",
                    choices=("period", "eq9", "none")),
    "min_amplitude": Param(0.02, "radians: a principal direction B moves less than this (RMS) keeps gain 1",
                           minimum=0.0, above=True),
    "max_ratio": Param(3.0, "gains and the timing ratio are clamped to [1/max_ratio, max_ratio]", minimum=1.0),
}


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any]) -> EmotionComponent:
    """The component of ``emotional`` relative to ``neutral`` (same joints, same order);
    ``params``: every parameter, typed (the host's, or ``SPEC.resolve(...)``)."""
    return estimate_component(NAME, VERSION, neutral, emotional, dict(params))


def apply(component: EmotionComponent, target: Clip, intensity: float, params: Mapping[str, Any]) -> Clip:
    """``target`` with ``component`` added at ``intensity``; ``params`` as for :func:`estimate`."""
    return apply_component(component, target, float(intensity), params)


SPEC = EstimatorSpec(
    name=NAME,
    description="per-joint mean-posture offset and deviation amplitude (no integration); the target's "
                "timing kept unless timing=period or eq9 retimes it",
    estimate=estimate, apply=apply, version=VERSION, params=PARAMS, min_frames=3,
    min_frames_reason="the deviations and the speed ratio need frame-to-frame motion",
    # offsets and gains scale about linearly with s (9 degrees per unit on the Bandai exhausted
    # walk): at 4 the largest joint change is 59 degrees, at 6 107 (benchmarks/bench_intensity.py)
    intensity_range=(0.0, 4.0))


@hookimpl
def usdemo_estimators():
    return [SPEC]
