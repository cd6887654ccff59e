"""Apply a relation-aware component through a carry layer (``--carry``).

1. The action of B (from the signature the component stores) and of T (from its clip) are
   recognised (:mod:`.recognise`).
2. When both are recognised, differ, and the layer has styles in both actions, the component's
   parts (:mod:`.parts`) are replaced by their prediction in T's action (:mod:`.learn`):

       posture and lean offsets (rotation vector and twist per joint) -> the predicted ones
       K_j -> g_j I, g_j = exp(predicted mean log gain), clamped to [1/max_ratio, max_ratio]
       frame ratio -> exp(predicted log ratio), clamped likewise

   the phase-aligned profile difference is dropped (a walk's phase says nothing about a run's),
   and the result is applied at full weight (the estimator's ``relation`` parameter fixed at 1:
   the layer, not the relation measure, says how much of each part carries).
3. Otherwise (the same action, a related one: the relation measure of B to T at least
   :data:`MAX_RELATION`, an action the layer does not hold, recognition unsure, no pair) the
   component is applied as it is: the relation-aware behaviour, and the reason is reported.
   Related actions stay with relation-aware because it carried them better than a layer fitted
   without the case's style on the shared data's related cases (docs/evaluation.md, "Across
   actions with a carry layer").

The output's ``metadata["estimator_report"]["carry"]`` says which happened and why.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..component.model import EmotionComponent
from ..errors import UsdemoError
from .model import CarryModel, PairMap
from .parts import PARTS, of_component
from ..estimators.relation_aware import relation
from .recognise import Recognition, recognise_signature

ESTIMATOR = "relation-aware"
REPORT_KEY = "estimator_report"
#: at this relation of B's action to T's (relation-aware's measure) and above, no layer is used
MAX_RELATION = 0.5
#: relation-aware's d_half when the component does not record one
D_HALF = 0.7


def layer_parts(component: EmotionComponent, model: CarryModel) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(the component's parts over the layer's joints (0 where the component lacks a joint),
    (J_component,) index of each component joint in the layer, -1 if absent)."""
    pc = of_component(component)
    pos = {n: i for i, n in enumerate(model.joints)}
    idx = np.array([pos.get(n, -1) for n in component.joints], dtype=np.int64)
    have = idx >= 0
    out = {}
    for part in PARTS:
        v = pc.vector(part)
        if part == "timing":
            out[part] = v
            continue
        full = np.zeros((len(model.joints), v.shape[1]))
        full[idx[have]] = v[have]
        out[part] = full
    return out, idx


def carried_component(component: EmotionComponent, pair: PairMap, model: CarryModel) -> EmotionComponent:
    """The component with its parts replaced by their prediction in the pair's target action
    (module docstring, 2); joints the layer lacks keep theirs."""
    x, idx = layer_parts(component, model)
    y = model.predict(pair, x)
    have = idx >= 0
    pc = of_component(component)
    offset = pc.vector("posture") + pc.vector("lean")
    offset[have] = (y["posture"] + y["lean"])[idx[have]]
    log_gain = pc.vector("amplitude")[:, 0].copy()
    log_gain[have] = y["amplitude"][idx[have], 0]
    max_ratio = float(component.params.get("max_ratio", 3.0))
    gain = np.clip(np.exp(log_gain), 1.0 / max_ratio, max_ratio)
    has_twist = np.linalg.norm(component.value("bone_axis"), axis=1) > 0.5
    values = dict(component.values)
    values["offset"] = rot.normalize(rot.exp(offset[:, :3]))
    values["twist_offset"] = np.where(has_twist, offset[:, 3], 0.0)
    values["amp"] = gain[:, None, None] * np.eye(3)[None]
    values["gains"] = np.repeat(gain[:, None], 3, axis=1)
    values["profile_emotional"] = component.value("profile_neutral")
    ratio = float(np.clip(np.exp(float(y["timing"].ravel()[0])), 1.0 / max_ratio, max_ratio))
    return dataclasses.replace(component, values=values, frame_ratio=ratio)


@dataclasses.dataclass(frozen=True)
class Decision:
    """What --carry does for one (component, target): ``pair`` None means the component is applied
    as it is; ``message`` says why, for the user."""

    source: Recognition
    target: Recognition
    pair: PairMap | None
    message: str

    def record(self) -> dict[str, Any]:
        out: dict[str, Any] = {"used": self.pair is not None, "neutral_action": self.source.record(),
                               "target_action": self.target.record(), "message": self.message}
        if self.pair is not None:
            out["pair"] = {"source": self.pair.source, "target": self.pair.target, "styles": len(self.pair.styles),
                           "held_out": {k: round(float(v), 4) for k, v in self.pair.held_out.items()
                                        if np.isfinite(v)}}
        return out


def decide(model: CarryModel, component: EmotionComponent, target: Clip) -> Decision:
    """Recognise B's and T's actions and choose the layer's pair, or say why not (module docstring)."""
    if component.estimator != ESTIMATOR:
        raise UsdemoError(f"--carry maps the parts of a {ESTIMATOR!r} component (posture, lean, amplitude, "
                          f"timing); this component was made by {component.estimator!r}: extract with "
                          f"--estimator {ESTIMATOR}")
    sig_b = {k: component.value(k) for k in ("relation_sigma", "relation_posture")}
    sig_t = relation.signature(target)
    src = recognise_signature(model, component.joints, sig_b)
    tgt = recognise_signature(model, target.joints, sig_t)
    fallback = "; relation-aware weights used"
    pos = {n: i for i, n in enumerate(target.joints)}
    shared = [i for i, n in enumerate(component.joints) if n in pos]
    d = relation.distance({k: v[shared] for k, v in sig_b.items()},
                          {k: v[[pos[component.joints[i]] for i in shared]] for k, v in sig_t.items()})
    rel = relation.relation_of(d, float(component.params.get("d_half", D_HALF)))
    if not src.ok:
        return Decision(src, tgt, None, f"carry: the neutral clip's action is {src.describe()}{fallback}")
    if not tgt.ok:
        return Decision(src, tgt, None, f"carry: the target's action is {tgt.describe()}{fallback}")
    if src.action == tgt.action:
        return Decision(src, tgt, None, f"carry: both clips are {src.action} ({src.describe()}; target "
                                        f"{tgt.describe()}): the same action, relation-aware weights used")
    if rel >= MAX_RELATION:
        return Decision(src, tgt, None, f"carry: {src.action} -> {tgt.action} is a related action (relation "
                                        f"{rel:.2f} >= {MAX_RELATION:g}){fallback}")
    pair = model.pair(src.action, tgt.action)
    if pair is None:
        return Decision(src, tgt, None, f"carry: the layer has no style in both {src.action} and {tgt.action}"
                                        f"{fallback}")
    return Decision(src, tgt, pair, f"carry: {src.action} -> {tgt.action} (neutral: {src.describe()}; target: "
                                    f"{tgt.describe()}); carried through the {len(pair.styles)} styles of the "
                                    "layer that hold both")


def apply(component: EmotionComponent, target: Clip, model: CarryModel, *, intensity: float = 1.0,
          params: Mapping[str, Any] | None = None, **options: Any) -> tuple[Clip, Decision]:
    """``target`` with ``component`` carried by ``model`` (module docstring) and the decision;
    ``options`` go to :func:`usdemo.emotion_transfer.apply` (joint_map, min_match, estimator)."""
    from ..emotion_transfer import apply as apply_component

    decision = decide(model, component, target)
    p = dict(params or {})
    if decision.pair is not None:
        component = carried_component(component, decision.pair, model)
        p["relation"] = 1.0
    out = apply_component(component, target, intensity=intensity, params=p, **options)
    meta = dict(out.metadata)
    report = dict(meta.get(REPORT_KEY) or {"estimator": ESTIMATOR})
    report["carry"] = decision.record()
    if decision.pair is not None:
        report["label"] = f"carried {decision.pair.source} -> {decision.pair.target}"
    meta[REPORT_KEY] = report
    return out.replace(metadata=meta), decision


def transfer(neutral: Clip, emotional: Clip, target: Clip, model: CarryModel, *,
             params: Mapping[str, Any] | None = None, intensity: float = 1.0,
             **options: Any) -> tuple[Clip, EmotionComponent, Decision]:
    """Extract the relation-aware component of (neutral, emotional) and :func:`apply` it through
    ``model``: (output, component as extracted, decision)."""
    from ..emotion_transfer import extract

    component = extract(neutral, emotional, estimator=ESTIMATOR, params=params,
                        joint_map=options.get("joint_map"))
    out, decision = apply(component, target, model, intensity=intensity, params=params, **options)
    return out, component, decision
