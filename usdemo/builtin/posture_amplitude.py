"""Built-in estimator ``posture-amplitude``: mean posture, deviation amplitude and cycle timing.

Beyond the paper (docs/method.md, "Beyond the paper: posture-amplitude"). It keeps the paper's
idea (per-joint emotion components from one neutral/emotional pair, applied to any action,
periodic or not) and replaces the measurements the Bandai captures showed to break.

estimate(neutral B, emotional E), per joint, on the rotations of
:mod:`usdemo.styletransfer.frames` (joint-local; the pelvis heading-free):
  offset (J, 4)      P = M_E M_B^-1, the change of mean posture (parent frame; Unuma's constant term)
  amp (J, 3, 3)      K, the deviation-amplitude map in B's principal axes, gains (J, 3) beside it
                     (:mod:`usdemo.styletransfer.deviation`)
  frame_ratio        P_E / P_B of gait periods, else of motion-energy durations
                     (:mod:`usdemo.styletransfer.timing`)
apply(component, target T, intensity s):
  T' = T resampled to round(ratio^s n_T) frames (same fps)
  O_f = P^(s w_P) M_T' exp(K^(s w_A) log(M_T'^-1 T'_f))      per joint and frame, no integration
  then the root translation is corrected so that feet O plants do not slide
  (:mod:`usdemo.styletransfer.footlock`).

w_P = ``posture_weight``, w_A = ``amplitude_weight``: one pair of captures is a noisy estimate
of an emotion (the Bandai walk's change predicts the run's per-joint direction in only ~65 % of
joints), so the estimate is shrunk toward "no change"; the defaults were chosen on the shipped
case files (docs/method.md has the ablation). s = 0 returns T; E = B gives P = identity, K = I
and ratio 1, so O = T exactly. Joints the component does not name keep their motion; so do the
pelvis's ancestors (a static BVH root).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..emotion import EmotionComponent
from ..estimator_params import (Param, check_component, check_intensity, defaults, require_frames,
                                require_same_joints, stored_params)
from ..estimator_params import resolve_params as _resolve
from ..hookspecs import hookimpl
from ..method import quat
from ..method import timing as retiming
from ..records import EstimatorSpec
from ..styletransfer import deviation, footik, footlock, frames, timing

NAME = "posture-amplitude"
VERSION = "1"
MIN_FRAMES = 3
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])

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
    "foot_lock": Param("planted", "'planted' = feet O plants stay put, 'target' = feet move as in T while "
                                  "T plants them, 'off' = the root keeps T's path",
                       choices=("planted", "target", "off")),
    "foot_smoothing": Param(0.5, "frames^2: weight of the root correction's smoothness against its contacts "
                                 "(0 = exact contacts, linear between)", minimum=0.0),
    "foot_ik": Param(True, "after the root correction, two-bone leg IK holds each planted ankle in place"),
    "foot_ik_max": Param(0.05, "metres: the IK moves an ankle at most this far", minimum=0.0),
    "min_amplitude": Param(0.02, "radians: a principal direction B moves less than this (RMS) keeps gain 1",
                           minimum=0.0, above=True),
    "max_ratio": Param(3.0, "gains and the timing ratio are clamped to [1/max_ratio, max_ratio]", minimum=1.0),
}
DEFAULT_PARAMS = defaults(PARAMS)


def resolve_params(*layers: Mapping[str, Any] | None) -> dict[str, Any]:
    """Defaults overridden by each layer in turn, coerced and checked (a UsdemoError names the key)."""
    return _resolve(NAME, PARAMS, *layers)


def _check_frames(clip: Clip, role: str) -> None:
    require_frames(NAME, clip, role, MIN_FRAMES)


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any] | None = None) -> EmotionComponent:
    """The component of ``emotional`` relative to ``neutral`` (same joints, same order)."""
    p = resolve_params(params)
    _check_frames(neutral, "neutral")
    _check_frames(emotional, "emotional")
    require_same_joints(NAME, neutral, emotional)
    fb, fe = frames.posture_frames(neutral), frames.posture_frames(emotional)
    m_b, m_e = deviation.mean_posture(fb.q), deviation.mean_posture(fe.q)
    offset = rot.normalize(rot.compose_unit(m_e, rot.inverse(m_b)))
    c_b = deviation.second_moment(deviation.deviations(fb.q, m_b))
    c_e = deviation.second_moment(deviation.deviations(fe.q, m_e))
    amp, gains = deviation.amplitude_map(c_b, c_e, min_amplitude=p["min_amplitude"], max_ratio=p["max_ratio"],
                                         isotropic=p["amplitude"] == "isotropic")
    keep = fb.above | fe.above  # the pelvis's ancestors (static roots): not posture
    offset[keep] = IDENTITY
    amp[keep] = np.eye(3)
    gains[keep] = 1.0
    low = np.sqrt(np.maximum(np.linalg.eigvalsh(c_b), 0.0)) < p["min_amplitude"]
    fallbacks = [{"joint": n, "quantity": "amp",
                  "reason": f"{int(k)} of 3 principal directions move less than {p['min_amplitude']:g} rad RMS "
                            "in the neutral clip: gain 1 there"}
                 for n, k, kept in zip(neutral.joints, low.sum(axis=1), keep) if k and not kept]
    ratio, how = timing.speed_ratio(neutral, emotional, p["max_ratio"])
    return EmotionComponent(
        estimator=NAME, estimator_version=VERSION, joints=neutral.joints,
        values={"offset": offset, "amp": amp, "gains": gains},
        frame_ratio=ratio, params=p, fallbacks=fallbacks,
        extra={"timing_from": how, "pelvis": neutral.joints[fb.pelvis] if fb.pelvis >= 0 else None,
               "eq9_ratio": (emotional.n_frames / emotional.fps) / (neutral.n_frames / neutral.fps),
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames}})


def _retimed(component: EmotionComponent, target: Clip, s: float, mode: str) -> Clip:
    """The target resampled to round(ratio^s n_T) frames (same fps), or the target itself."""
    ratio = {"period": component.frame_ratio, "eq9": float(component.extra.get("eq9_ratio", 1.0))}.get(mode, 1.0)
    if ratio == 1.0:
        return target
    return retiming.retime(target, max(2, int(round(ratio ** s * target.n_frames))))


def _maps(component: EmotionComponent, cidx: np.ndarray, p: Mapping[str, Any], s: float
          ) -> tuple[np.ndarray, np.ndarray]:
    """(K, 4) offsets P^(s w_P) and (K, 3, 3) maps K^(s w_A) of the component joints ``cidx``."""
    n = len(cidx)
    offset = component.value("offset")[cidx] if p["posture"] else np.tile(IDENTITY, (n, 1))
    offset = rot.slerp(np.broadcast_to(IDENTITY, offset.shape), offset, np.full(n, s * p["posture_weight"]))
    k = component.value("amp")[cidx] if p["amplitude"] != "none" else np.tile(np.eye(3), (n, 1, 1))
    if p["amplitude"] == "isotropic":
        k = np.cbrt(np.abs(np.linalg.det(k)))[:, None, None] * np.eye(3)[None]
    return offset, deviation.power_map(k, s * p["amplitude_weight"])


def apply(component: EmotionComponent, target: Clip, intensity: float = 1.0,
          params: Mapping[str, Any] | None = None) -> Clip:
    """``target`` with ``component`` added at ``intensity`` (0: the target itself).

    The target is retimed first, so that posture, amplitude and foot lock all work on the frames
    O will have (resampling after the foot lock would blur the planted frames again).
    """
    check_component(NAME, component)
    s = check_intensity(intensity)
    if s == 0.0:
        return target
    p = resolve_params(stored_params(PARAMS, component.params), params)
    _check_frames(target, "target")
    src = _retimed(component, target, s, p["timing"])
    pf = frames.posture_frames(src)
    pos = {n: i for i, n in enumerate(component.joints)}
    idx = np.array([j for j, n in enumerate(src.joints) if n in pos and not pf.above[j]], dtype=np.int64)
    cidx = np.array([pos[src.joints[j]] for j in idx], dtype=np.int64)
    offset, k = _maps(component, cidx, p, s)
    active = ~(np.all(np.abs(k - np.eye(3)) < 1e-12, axis=(1, 2))
               & (np.linalg.norm(offset[:, :3], axis=-1) < 1e-12))
    rotations, translations = src.rotations, src.translations
    if np.any(active):
        j, ka, oa = idx[active], k[active], offset[active]
        qt = pf.q[:, j]
        m_t = deviation.mean_posture(qt)
        d_o = np.einsum("jik,fjk->fji", ka, deviation.deviations(qt, m_t))
        q = np.array(pf.q)
        q[:, j] = rot.normalize(rot.compose_unit(rot.compose_unit(oa, m_t)[None], quat.exp(d_o)))
        rebuilt = np.zeros(src.n_joints, dtype=bool)
        rebuilt[j] = True
        # joints not rebuilt are copied bit for bit (to_local recomputes the pelvis)
        rotations = rot.make_continuous(np.where(rebuilt[None, :, None], frames.to_local(pf, q), src.rotations),
                                    axis=0)
        feet = pf.pelvis >= 0  # foot lock and IK need a biped's landmarks
        if feet and p["foot_lock"] != "off":
            translations = footlock.lock_root(src, rotations, p["foot_lock"], p["foot_smoothing"])
        if feet and p["foot_ik"]:
            rotations = rot.make_continuous(
                footik.hold_feet(src, translations, rotations, max_shift=p["foot_ik_max"]), axis=0)
    meta = dict(target.metadata)
    meta["posture_amplitude"] = {"intensity": s, "frames": {"target": target.n_frames, "output": src.n_frames},
                                 "passthrough_joints": [n for n in target.joints if n not in pos],
                                 "params": dict(p)}
    return src.replace(translations=translations, rotations=rotations, metadata=meta)


@hookimpl
def usdemo_estimators():
    return [EstimatorSpec(
        name=NAME,
        description="per-joint mean-posture offset and deviation amplitude (no integration), retimed by "
                    "the gait-period ratio, planted feet kept planted",
        estimate=estimate, apply=apply, version=VERSION, default_params=DEFAULT_PARAMS,
        check_params=resolve_params)]
