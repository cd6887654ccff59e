"""Built-in estimator ``relation-aware``: the glue (parameters, record, hook).

Every part of the emotion component (posture offset, lean, amplitude, timing, and the
phase-aligned profile difference) is carried as far as the target's action is related to the
neutral clip's, measured from the clips alone (:mod:`.relation`): in full within an action,
shrunk toward posture-amplitude's cautious defaults for an unrelated one. The algorithm is in
:mod:`.component` (estimate) and :mod:`.synthesis` (apply); docs/method.md, "Beyond the paper:
relation-aware", has the measurements behind each default.

The output's ``metadata["estimator_report"]`` holds the measured relation, its label, the distance
it came from and the weights used; ``usdemo transfer`` / ``apply`` print it and record it in the
provenance. E = B gives T bit for bit; intensity 0 returns T.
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

NAME = "relation-aware"
VERSION = "1"
#: the key of the output clip's metadata that reports the relation and the weights
REPORT_KEY = "estimator_report"

#: parameter -> Param(default, description, checks)
PARAMS: dict[str, Param] = {
    "d_half": Param(1.2, "distance d(B, T) of the action signatures at which the relation is 0.5", minimum=0.0, above=True),
    "relation": Param(-1.0, "-1 = measure the relation of B to T; a number in [0, 1] fixes it (for ablations)",
                      minimum=-1.0, maximum=1.000001),
    "posture_base": Param(0.5, "weight of the posture offset (limbs) at relation 0", minimum=0.0),
    "lean_base": Param(0.5, "weight of the trunk's posture offset (the lean) at relation 0", minimum=0.0),
    "amplitude_base": Param(0.3, "weight of the amplitude map at relation 0", minimum=0.0),
    "timing_base": Param(0.0, "weight of the period ratio at relation 0", minimum=0.0),
    "shape_base": Param(0.0, "weight of the phase-aligned profile difference at relation 0", minimum=0.0),
    "phase": Param("hilbert", "a cycle's phase: 'hilbert' = of the analytic signal of the projection on B's "
                              "first principal axis, 'plane' = the angle in B's principal plane",
                   choices=("hilbert", "plane")),
    "harmonics": Param(4, "harmonics of a cycle's profile", minimum=1),
    "progress_harmonics": Param(6, "cosine terms of a one-off motion's profile", minimum=1),
    "min_amplitude": Param(0.02, "radians: a principal direction B moves less than this (RMS) keeps gain 1",
                           minimum=0.0, above=True),
    "max_ratio": Param(3.0, "gains and the timing ratio are clamped to [1/max_ratio, max_ratio]", minimum=1.0),
}


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any]) -> EmotionComponent:
    """The component of ``emotional`` relative to ``neutral`` (same joints, same order);
    ``params``: every parameter, typed (the host's, or ``SPEC.resolve(...)``)."""
    return estimate_component(neutral, emotional, dict(params), NAME, VERSION)


def apply(component: EmotionComponent, target: Clip, intensity: float, params: Mapping[str, Any]) -> Clip:
    """``target`` with ``component`` added at ``intensity``; ``params`` as for :func:`estimate`."""
    s = float(intensity)
    if s == 0.0:
        return target
    out, report = apply_component(component, target, s, params)
    meta = dict(target.metadata)
    meta[REPORT_KEY] = report
    return out.replace(metadata=meta)


SPEC = EstimatorSpec(
    name=NAME,
    description="posture, lean, amplitude, period and the phase-aligned profile of each joint's swing, "
                "each carried as far as the target's action is related to the neutral's (measured from "
                "the clips)",
    estimate=estimate, apply=apply, version=VERSION, params=PARAMS, min_frames=3,
    min_frames_reason="the deviations, the phase and the speed ratio need frame-to-frame motion")


@hookimpl
def usdemo_estimators():
    return [SPEC]
