"""Built-in estimator ``relation-aware``: every part of the component carried as far as the
target's action is related to the neutral clip's (docs/method.md, "Beyond the paper: relation-aware").

estimate(neutral B, emotional E), per joint, on the rotations of :mod:`usdemo.styletransfer.frames`
(joint-local; the pelvis heading-free), with M the mean posture and d_f = log(M^-1 q_f):
  offset (J, 4)        P = M_E M_B^-1, the change of mean posture
  amp (J, 3, 3)        K, the deviation-amplitude map in B's principal axes (gains (J, 3) beside it)
  profile_neutral,     S_B, S_E (J, N, 3): the deviations as functions of phase (:mod:`.profile`),
  profile_emotional    B and E on one phase (:mod:`.phase`: B's cycle plane, or the progress of a one-off)
  phase_plane (J, 2, 3)  B's cycle plane, to find the target's phase
  trunk (J,)           1 for the pelvis and the joints up to the head: their offset is the lean
  relation_*           B's style statistics, to measure the relation to a target (:mod:`.relation`)
  frame_ratio          P_E / P_B of gait periods, else of motion-energy durations
apply(component, target T, intensity s):
  r = relation(B, T) in [0, 1]; each part's weight w_x = base_x + (1 - base_x) r (1 within an action)
  T' = T resampled to round(ratio^(s w_timing) n_T) frames
  d_O,f = K^a d_T',f + s w_shape g_f (S_E(u_f) - K^a S_B(u_f))      a = s w_amplitude
  O_f = P^(s w_posture or s w_lean) M_T' exp(d_O,f)                 per joint and frame, no integration
  then the root's path is corrected so that planted feet do not slide, and a two-bone leg IK
  holds what is left (:mod:`usdemo.styletransfer.footlock`, :mod:`usdemo.styletransfer.footik`).
u_f is T's phase on B's plane (or its progress), g_f in [0, 1] how much of a cycle frame f holds.

E = B gives P = 1, K = I, S_E = S_B and ratio 1: O = T bit for bit. s = 0 returns T. The output's
``metadata["relation_aware"]`` holds the relation, the distance it came from and the weights used
(the CLI prints them; the provenance records them).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ... import rotations as rot
from ...clip import Clip
from ...emotion import EmotionComponent
from ...estimator_params import (Param, check_component, check_intensity, defaults, require_frames,
                                 require_same_joints, stored_params)
from ...estimator_params import resolve_params as _resolve
from ...hookspecs import hookimpl
from ...method import quat
from ...method import timing as retiming
from ...records import EstimatorSpec
from ...styletransfer import deviation, footik, footlock, frames, timing
from ...styletransfer.timing import _period
from . import phase, profile, relation, tangent

NAME = "relation-aware"
VERSION = "1"
MIN_FRAMES = 3
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
PARTS = ("posture", "lean", "amplitude", "timing", "shape")
#: a frame holds a full cycle when its projection's radius is at least this share of the clip's median
GATE_SHARE = 0.5

PARAMS: dict[str, Param] = {
    "d_half": Param(0.7, "style distance d(B, T) at which the relation is 0.5", minimum=0.0, above=True),
    "relation": Param(-1.0, "-1 = measure the relation of B to T; a number in [0, 1] fixes it (for ablations)",
                      minimum=-1.0, maximum=1.000001),
    "posture_base": Param(0.5, "weight of the posture offset (limbs) at relation 0", minimum=0.0),
    "lean_base": Param(0.5, "weight of the trunk's posture offset (the lean) at relation 0", minimum=0.0),
    "amplitude_base": Param(0.3, "weight of the amplitude map at relation 0", minimum=0.0),
    "timing_base": Param(0.0, "weight of the period ratio at relation 0", minimum=0.0),
    "shape_base": Param(0.0, "weight of the phase-aligned profile difference at relation 0", minimum=0.0),
    "harmonics": Param(4.0, "harmonics of a cycle's profile", minimum=1.0),
    "progress_harmonics": Param(6.0, "cosine terms of a one-off motion's profile", minimum=1.0),
    "foot_lock": Param("planted", "'planted' = feet O plants stay put, 'target' = feet move as in T while "
                                  "T plants them, 'off' = the root keeps T's path",
                       choices=("planted", "target", "off")),
    "foot_smoothing": Param(0.5, "frames^2: weight of the root correction's smoothness against its contacts",
                            minimum=0.0),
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


def weights(rel: float, p: Mapping[str, Any]) -> dict[str, float]:
    """Each part's weight at relation ``rel``: base + (1 - base) rel."""
    return {k: float(p[f"{k}_base"] + (1.0 - p[f"{k}_base"]) * rel) for k in PARTS}


def _trunk(clip: Clip) -> np.ndarray:
    """(J,) 1.0 for the pelvis and the joints from it up to the head landmark."""
    out = np.zeros(clip.n_joints)
    b = frames.biped(clip)
    if b is None:
        return out
    j = b.head
    while j >= 0:
        out[j] = 1.0
        if j == b.pelvis:
            break
        j = int(clip.skeleton.parents[j])
    return out if out[b.pelvis] else np.zeros(clip.n_joints)


def _gate(rho: np.ndarray) -> np.ndarray:
    """(F,) in [0, 1]: the share of a cycle each frame holds (radius against the clip's median)."""
    ref = GATE_SHARE * float(np.median(rho))
    return np.clip(rho / ref, 0.0, 1.0) if ref > 0 else np.ones_like(rho)


def _phase(x: np.ndarray, kind: str, plane: np.ndarray, period_frames: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """(u (F,), gate (F,)) of flattened deviations x (F, D)."""
    if kind == "cycle":
        u, rho = phase.cycle_phase(x, plane, period_frames)
        return u, _gate(rho)
    return phase.progress(x), np.ones(len(x))


def _aligned_fit(x: np.ndarray, u: np.ndarray, kind: str, harmonics: int, gate: np.ndarray,
                 reference: np.ndarray) -> np.ndarray:
    """Profile (N, D) of deviations x (F, D) at phases u, the phase first shifted (in place) so
    that the profile best matches B's ``reference`` (:func:`.profile.best_shift`): the projection
    on B's plane leaves an offset where the style changes the cycle's shape."""
    coef = profile.fit(x, u, kind, harmonics, gate)
    if kind == "cycle":
        u -= profile.best_shift(coef, reference)
        coef = profile.fit(x, u, kind, harmonics, gate)
    return coef


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any] | None = None) -> EmotionComponent:
    """The component of ``emotional`` relative to ``neutral`` (same joints, same order)."""
    p = resolve_params(params)
    require_frames(NAME, neutral, "neutral", MIN_FRAMES)
    require_frames(NAME, emotional, "emotional", MIN_FRAMES)
    require_same_joints(NAME, neutral, emotional)
    fb, fe = frames.posture_frames(neutral), frames.posture_frames(emotional)
    keep = fb.above | fe.above  # the pelvis's ancestors (static roots): not posture
    axes = tangent.bone_axes(neutral)
    s_qb, a_b = tangent.swing_twist(fb.q, axes)
    s_qe, a_e = tangent.swing_twist(fe.q, axes)
    m_b, d_b = tangent.split(s_qb)
    m_e, d_e = tangent.split(s_qe)
    d_twist = tangent.wrap(tangent.mean_twist(a_e) - tangent.mean_twist(a_b))
    offset = rot.normalize(rot.compose_unit(m_e, rot.inverse(m_b)))
    amp, gains = deviation.amplitude_map(deviation.second_moment(d_b), deviation.second_moment(d_e),
                                         min_amplitude=p["min_amplitude"], max_ratio=p["max_ratio"],
                                         isotropic=False)
    d_b[:, keep] = 0.0
    d_e[:, keep] = 0.0
    j = neutral.n_joints
    period_b = _period(neutral)
    period_e = phase.period_near(emotional, period_b)
    cyclic = (phase.is_cyclic(period_b, neutral.n_frames, neutral.fps)
              and phase.is_cyclic(period_e, emotional.n_frames, emotional.fps))
    kind = "cycle" if cyclic else "progress"
    xb, xe = d_b.reshape(len(d_b), -1), d_e.reshape(len(d_e), -1)
    pf_b = period_b * neutral.fps if cyclic else 0.0
    pf_e = period_e * emotional.fps if cyclic else 0.0
    plane = phase.cycle_plane(xb, pf_b) if cyclic else np.zeros((2, 3 * j))
    h = int(p["harmonics"] if cyclic else p["progress_harmonics"])
    u_b, g_b = _phase(xb, kind, plane, pf_b)
    u_e, g_e = _phase(xe, kind, plane, pf_e)
    s_b = profile.fit(xb, u_b, kind, h, g_b)
    s_e = _aligned_fit(xe, u_e, kind, h, g_e, s_b)
    offset[keep] = IDENTITY
    amp[keep] = np.eye(3)
    gains[keep] = 1.0
    d_twist[keep] = 0.0
    sig, lean_b = relation.signature(neutral)
    low = np.sqrt(np.maximum(np.linalg.eigvalsh(deviation.second_moment(d_b)), 0.0)) < p["min_amplitude"]
    fallbacks = [{"joint": n, "quantity": "amp",
                  "reason": f"{int(k)} of 3 principal directions move less than {p['min_amplitude']:g} rad RMS "
                            "in the neutral clip: gain 1 there"}
                 for n, k, kept in zip(neutral.joints, low.sum(axis=1), keep) if k and not kept]
    if cyclic:
        ratio, how = float(np.clip(period_e / period_b, 1.0 / p["max_ratio"], p["max_ratio"])), "period"
    else:
        ratio, how = timing.speed_ratio(neutral, emotional, p["max_ratio"])
    return EmotionComponent(
        estimator=NAME, estimator_version=VERSION, joints=neutral.joints,
        values={"offset": offset, "amp": amp, "gains": gains, "trunk": _trunk(neutral), "bone_axis": axes, "twist_offset": d_twist,
                "phase_plane": plane.reshape(2, j, 3).transpose(1, 0, 2),
                "profile_neutral": s_b.reshape(-1, j, 3).transpose(1, 0, 2),
                "profile_emotional": s_e.reshape(-1, j, 3).transpose(1, 0, 2), **sig},
        frame_ratio=ratio, params=p, fallbacks=fallbacks,
        extra={"timing_from": how, "phase_kind": kind, "relation_lean": lean_b,
               "period_neutral_s": period_b if cyclic else None,
               "period_emotional_s": period_e if cyclic else None,
               "pelvis": neutral.joints[fb.pelvis] if fb.pelvis >= 0 else None,
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames}})


def measured_relation(component: EmotionComponent, target: Clip, p: Mapping[str, Any]) -> tuple[float, float]:
    """(relation, d(B, T)); the ``relation`` parameter, when set, replaces the measured one."""
    stats = relation.stats_of(component.joints, dict(component.values),
                              float(component.extra.get("relation_lean", 0.0)))
    rel, dist = relation.measure(stats, target, p["d_half"])
    if p["relation"] >= 0:
        rel = min(1.0, float(p["relation"]))
    return rel, dist


def _target_phase(component: EmotionComponent, cidx: np.ndarray, x: np.ndarray, fps: float, clip: Clip
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(u, gate) of the target's flattened deviations x (F, 3K) on the component joints cidx."""
    kind = component.extra.get("phase_kind", "progress")
    if kind != "cycle":
        return phase.progress(x), np.ones(len(x))
    period_t = phase.period_near(clip, float(component.extra["period_neutral_s"]))
    if not phase.is_cyclic(period_t, clip.n_frames, clip.fps):
        period_t = float(component.extra["period_neutral_s"])
    plane = component.value("phase_plane")[cidx].transpose(1, 0, 2).reshape(2, -1)
    return _phase(x, kind, plane, period_t * fps)


def apply(component: EmotionComponent, target: Clip, intensity: float = 1.0,
          params: Mapping[str, Any] | None = None) -> Clip:
    """``target`` with ``component`` added at ``intensity`` (0: the target itself); see the module docstring."""
    check_component(NAME, component)
    s = check_intensity(intensity)
    if s == 0.0:
        return target
    p = resolve_params(stored_params(PARAMS, component.params), params)
    require_frames(NAME, target, "target", MIN_FRAMES)
    rel, dist = measured_relation(component, target, p)
    w = weights(rel, p)
    ratio = component.frame_ratio ** (s * w["timing"])
    src = target if ratio == 1.0 else retiming.retime(target, max(2, int(round(ratio * target.n_frames))))
    pf = frames.posture_frames(src)
    pos = {n: i for i, n in enumerate(component.joints)}
    idx = np.array([j for j, n in enumerate(src.joints) if n in pos and not pf.above[j]], dtype=np.int64)
    cidx = np.array([pos[src.joints[j]] for j in idx], dtype=np.int64)
    trunk = component.value("trunk")[cidx] > 0.5
    offset = component.value("offset")[cidx]
    t_off = np.where(trunk, s * w["lean"], s * w["posture"])
    offset = rot.slerp(np.broadcast_to(IDENTITY, offset.shape), offset, t_off)
    a = s * w["amplitude"]
    k = deviation.power_map(component.value("amp")[cidx], a)
    shape = s * w["shape"]
    s_b, s_e = component.value("profile_neutral")[cidx], component.value("profile_emotional")[cidx]
    joint_shape = np.any(s_b != s_e, axis=(1, 2)) if shape > 0 else np.zeros(len(cidx), dtype=bool)
    has_shape = bool(np.any(joint_shape))
    active = joint_shape | ~(np.all(np.abs(k - np.eye(3)) < 1e-12, axis=(1, 2))
                             & (np.linalg.norm(offset[:, :3], axis=-1) < 1e-12)
                             & (np.abs(component.value("twist_offset")[cidx]) < 1e-12))
    rotations, translations = src.rotations, src.translations
    if np.any(active):
        qt = pf.q[:, idx]
        axes_t = component.value("bone_axis")[cidx]
        s_t, a_t = tangent.swing_twist(qt, axes_t)
        m_t, d_t = tangent.split(s_t)
        d_o = np.einsum("jik,fjk->fji", k, d_t)
        if has_shape:
            kind = component.extra.get("phase_kind", "progress")
            x_t = d_t.reshape(len(d_t), -1)
            u, g = _target_phase(component, cidx, x_t, src.fps, src)
            if kind == "cycle":
                _aligned_fit(x_t, u, kind, (s_b.shape[1] - 1) // 2, g, s_b.transpose(1, 0, 2).reshape(s_b.shape[1], -1))
            ks_b = np.einsum("jik,jnk->jni", k, s_b)
            delta = (s_e - ks_b).transpose(1, 0, 2).reshape(s_b.shape[1], -1)   # (N, 3K)
            d_o = d_o + (shape * g[:, None] * profile.evaluate(delta, u, kind)).reshape(d_o.shape)
        q = np.array(pf.q)
        a_o = a_t + t_off * component.value("twist_offset")[cidx]
        q[:, idx] = rot.compose_unit(tangent.rebuild(d_o, rot.compose_unit(offset, m_t)), tangent.twist(a_o, axes_t))
        rebuilt = np.zeros(src.n_joints, dtype=bool)
        rebuilt[idx[active]] = True
        rotations = rot.make_continuous(np.where(rebuilt[None, :, None], frames.to_local(pf, q), src.rotations),
                                        axis=0)
        if pf.pelvis >= 0 and p["foot_lock"] != "off":
            translations = footlock.lock_root(src, rotations, p["foot_lock"], p["foot_smoothing"])
        if pf.pelvis >= 0 and p["foot_ik"]:
            rotations = rot.make_continuous(
                footik.hold_feet(src, translations, rotations, max_shift=p["foot_ik_max"]), axis=0)
    meta = dict(target.metadata)
    meta["relation_aware"] = {"relation": rel, "label": relation.label(rel), "distance": dist,
                              "weights": w, "intensity": s, "phase": component.extra.get("phase_kind"),
                              "frames": {"target": target.n_frames, "output": src.n_frames}}
    return src.replace(translations=translations, rotations=rotations, metadata=meta)


@hookimpl
def usdemo_estimators():
    return [EstimatorSpec(
        name=NAME,
        description="posture, lean, amplitude, period and the phase-aligned profile of each joint, each "
                    "carried as far as the target's action is related to the neutral's (measured from the "
                    "clips); planted feet kept planted",
        estimate=estimate, apply=apply, version=VERSION, default_params=DEFAULT_PARAMS,
        check_params=resolve_params)]
