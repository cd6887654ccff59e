"""Apply a relation-aware component through a carry layer (``--carry``).

1. The action of B (from the signature the component stores) and of T (from its clip) are
   recognised (:mod:`.recognise`).
2. When both are recognised, differ, and the layer maps B's action to T's, each part of the
   component is scaled by the layer's coefficients (per joint; :mod:`.parts`):

       offset_j  -> exp(beta_j log offset_j),  twist_j -> beta_j twist_j
                    (beta of ``lean`` on the trunk, of ``posture`` elsewhere)
       K_j       -> K_j^beta_j   (amplitude, eigenvalues raised)
       ratio     -> ratio^beta   (timing)

   the phase-aligned profile difference is dropped (a walk's phase says nothing about a run's),
   and the result is applied at full weight (the estimator's ``relation`` parameter fixed at 1:
   the layer, not the relation measure, says how much of each part carries).
3. Otherwise (the same action, an action the layer does not hold, recognition unsure, no pair)
   the component is applied as it is: the relation-aware behaviour, and the reason is reported.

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
from .recognise import Recognition, recognise, recognise_signature

ESTIMATOR = "relation-aware"
REPORT_KEY = "estimator_report"


def _power(k: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """K_j^beta_j for symmetric positive-definite (J, 3, 3) maps and (J,) exponents."""
    lam, u = np.linalg.eigh(k)
    return np.einsum("jik,jk,jlk->jil", u, np.maximum(lam, 1e-12) ** beta[:, None], u)


def joint_betas(component: EmotionComponent, pair: PairMap, model: CarryModel) -> dict[str, np.ndarray]:
    """part -> (J,) coefficients over the component's joints (a joint the layer lacks gets the
    part's overall coefficient); ``offset`` combines lean on the trunk and posture elsewhere."""
    pos = {n: i for i, n in enumerate(model.joints)}
    idx = np.array([pos.get(n, -1) for n in component.joints])
    have = idx >= 0
    out = {}
    for part in ("posture", "lean", "amplitude"):
        out[part] = np.where(have, pair.beta[part][np.maximum(idx, 0)], pair.overall[part])
    trunk = component.value("trunk") > 0.5
    out["offset"] = np.where(trunk, out["lean"], out["posture"])
    return out


def carried_component(component: EmotionComponent, pair: PairMap, model: CarryModel) -> EmotionComponent:
    """The component with each part scaled by the pair's coefficients (module docstring, 2)."""
    b = joint_betas(component, pair, model)
    off = rot.normalize(component.value("offset"))
    offset = rot.normalize(rot.exp(b["offset"][:, None] * rot.log(off)))
    values = dict(component.values)
    values["offset"] = offset
    values["twist_offset"] = b["offset"] * component.value("twist_offset")
    values["amp"] = _power(component.value("amp"), b["amplitude"])
    values["gains"] = np.maximum(component.value("gains"), 1e-12) ** b["amplitude"][:, None]
    values["profile_emotional"] = component.value("profile_neutral")
    ratio = float(component.frame_ratio) ** float(pair.beta["timing"][0])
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
                           "overall": {k: round(float(v), 4) for k, v in self.pair.overall.items()}}
        return out


def decide(model: CarryModel, component: EmotionComponent, target: Clip) -> Decision:
    """Recognise B's and T's actions and choose the layer's pair, or say why not (module docstring)."""
    if component.estimator != ESTIMATOR:
        raise UsdemoError(f"--carry maps the parts of a {ESTIMATOR!r} component (posture, lean, amplitude, "
                          f"timing); this component was made by {component.estimator!r}: extract with "
                          f"--estimator {ESTIMATOR}")
    src = recognise_signature(model, component.joints, {k: component.value(k) for k in
                                                        ("relation_sigma", "relation_posture")})
    tgt = recognise(model, target)
    fallback = "; relation-aware weights used"
    if not src.ok:
        return Decision(src, tgt, None, f"carry: the neutral clip's action is {src.describe()}{fallback}")
    if not tgt.ok:
        return Decision(src, tgt, None, f"carry: the target's action is {tgt.describe()}{fallback}")
    if src.action == tgt.action:
        return Decision(src, tgt, None, f"carry: both clips are {src.action} ({src.describe()}; target "
                                        f"{tgt.describe()}): the same action, relation-aware weights used")
    pair = model.pair(src.action, tgt.action)
    if pair is None:
        return Decision(src, tgt, None, f"carry: the layer has no style in both {src.action} and {tgt.action}"
                                        f"{fallback}")
    w = ", ".join(f"{k} {v:.2f}" for k, v in pair.overall.items())
    return Decision(src, tgt, pair, f"carry: {src.action} -> {tgt.action} (neutral: {src.describe()}; target: "
                                    f"{tgt.describe()}); learned from {len(pair.styles)} styles, overall {w}")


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
