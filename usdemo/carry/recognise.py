"""Which action of the library a clip does, from its motion alone (never its file name).

The clip's action signature (:func:`usdemo.estimators.relation_aware.relation.signature`: how fast
each joint swings, the mean posture) is compared with every labelled neutral clip of the layer
by the relation measure's distance d (over the joints both have). The nearest action wins:

    d1 = distance to the nearest clip of the best action, d2 = to the nearest of any other action
    confidence = 1 - d1 / d2          (0: a tie, 1: only the best action is near)

and the clip is "unknown" when d1 > MAX_DISTANCE (two takes of one action are at 0.1-0.3, a walk
and a run at 1.3-2.5) and "unsure" when the confidence is below MIN_CONFIDENCE. Emotional takes
are never compared with: an emotional walk can be nearer a neutral run than a neutral walk is.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..estimators.relation_aware import relation
from .model import CarryModel

#: d above this from every labelled clip: an action the library does not hold
MAX_DISTANCE = 0.6
#: below this confidence the answer is "unsure"
MIN_CONFIDENCE = 0.25


@dataclass(frozen=True)
class Recognition:
    """action: the nearest action (None if the library has none); status: "recognised", "unsure" or
    "unknown"; distance d1, runner_up (the other action's nearest, None if none), confidence."""

    action: str | None
    status: str
    distance: float
    confidence: float
    runner_up: str | None

    @property
    def ok(self) -> bool:
        return self.status == "recognised"

    def describe(self) -> str:
        if self.action is None:
            return "no labelled neutral clip shares its joints"
        near = f"nearest {self.action!r} at d = {self.distance:.2f}"
        other = f", then {self.runner_up!r}" if self.runner_up else ""
        if self.status == "unknown":
            return f"not an action of the library ({near} > {MAX_DISTANCE:g}{other})"
        if self.status == "unsure":
            return f"unsure ({near}{other}, confidence {self.confidence:.2f} < {MIN_CONFIDENCE:g})"
        return f"{self.action} (d = {self.distance:.2f}, confidence {self.confidence:.2f}{other})"

    def record(self) -> dict:
        return {"action": self.action, "status": self.status, "distance": round(self.distance, 4),
                "confidence": round(self.confidence, 4), "runner_up": self.runner_up}


def recognise_signature(model: CarryModel, joints: tuple[str, ...] | list[str],
                        signature: Mapping[str, np.ndarray]) -> Recognition:
    """Recognise a signature (``relation_sigma`` (J,), ``relation_posture`` (J, 4)) over ``joints``."""
    pos = {n: i for i, n in enumerate(joints)}
    shared = [i for i, n in enumerate(model.joints) if n in pos]
    if not shared or not model.recognition:
        return Recognition(None, "unknown", float("inf"), 0.0, None)
    mine = {"relation_sigma": np.asarray(signature["relation_sigma"])[[pos[model.joints[i]] for i in shared]],
            "relation_posture": np.asarray(signature["relation_posture"])[[pos[model.joints[i]] for i in shared]]}
    best: dict[str, float] = {}
    for ref in model.recognition:  # one distance per labelled neutral clip (a few dozen)
        d = relation.distance({"relation_sigma": ref.sigma[shared], "relation_posture": ref.posture[shared]}, mine)
        best[ref.action] = min(best.get(ref.action, float("inf")), d)
    ranked = sorted(best.items(), key=lambda kv: kv[1])
    action, d1 = ranked[0]
    runner, d2 = ranked[1] if len(ranked) > 1 else (None, float("inf"))
    conf = 1.0 - d1 / d2 if d2 > 0 and np.isfinite(d2) else (1.0 if d2 > 0 else 0.0)
    status = "unknown" if d1 > MAX_DISTANCE else "unsure" if conf < MIN_CONFIDENCE else "recognised"
    return Recognition(action, status, float(d1), float(conf), runner)


def recognise(model: CarryModel, clip: Clip) -> Recognition:
    """Recognise the action of ``clip`` (module docstring)."""
    return recognise_signature(model, clip.joints, relation.signature(clip))
