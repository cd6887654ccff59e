"""apply: a relation-aware component added to a target T at intensity s.

    r = relation(B, T) in [0, 1] (:mod:`.relation`); each part's weight w_x = base_x + (1 - base_x) r
    T' = T resampled to round(ratio^(s w_timing) n_T) frames (same fps)
    per joint, on T''s swing (:mod:`.tangent`; M_T' its mean, e_f its deviations, a_f its twist):
      e_O,f = K^a e_f + s w_shape g_f (S_E(u_f) - K^a S_B(u_f))          a = s w_amplitude
      O_f   = R exp(e_O,f) P^(s w_P) M_T'  twist(a_f + s w_P dtwist)        w_P = w_lean on the trunk, else w_posture
    the root keeps T''s path: the host's feet stage (:mod:`usdemo.feet`) then keeps planted feet
    planted, as for every estimator.

u_f is T''s phase on B's cycle plane, shifted to B's profile (or its progress through a one-off
motion), g_f in [0, 1] how much of a cycle frame f holds (0 while standing). Every step is per
frame and relative to T''s own poses: nothing is integrated, nothing drifts. A joint whose parts
are all identity (E = B) is copied bit for bit.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ... import clip_ops
from ... import rotations as rot
from ...clip import Clip
from ...component.model import EmotionComponent
from ...motion import deviation, posture_frames as frames
from . import phase, profile, relation, tangent

PARTS = ("posture", "lean", "amplitude", "timing", "shape")
TOL = 1e-12


def weights(rel: float, p: Mapping[str, Any]) -> dict[str, float]:
    """Each part's weight at relation ``rel``: base + (1 - base) rel (1 within an action)."""
    return {k: float(p[f"{k}_base"] + (1.0 - p[f"{k}_base"]) * rel) for k in PARTS}


def measured_relation(component: EmotionComponent, target: Clip, p: Mapping[str, Any]) -> tuple[float, float]:
    """(relation, d(B, T)) over the joints both have; the ``relation`` parameter, when >= 0, replaces
    the measured relation (the distance is still reported)."""
    sig_t = relation.signature(target)
    pos = {n: i for i, n in enumerate(target.joints)}
    shared = [i for i, n in enumerate(component.joints) if n in pos]
    tidx = [pos[component.joints[i]] for i in shared]
    sig_b = {k: component.value(k)[shared] for k in sig_t}
    d = relation.distance(sig_b, {k: v[tidx] for k, v in sig_t.items()})
    rel = relation.relation_of(d, p["d_half"])
    if p["relation"] >= 0:
        rel = min(1.0, float(p["relation"]))
    return rel, d


def _target_phase(component: EmotionComponent, cidx: np.ndarray, x: np.ndarray, clip: Clip, method: str
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(u, gate) of the target's flattened swing deviations x (F, 3K) on the component joints cidx,
    a cycle's phase shifted to B's profile (:func:`.profile.aligned_fit`)."""
    kind = component.extra.get("phase_kind", "progress")
    s_b = component.value("profile_neutral")[cidx]
    ref = s_b.transpose(1, 0, 2).reshape(s_b.shape[1], -1)
    n = s_b.shape[1]
    if kind != "cycle":
        return phase.phase_of(x, kind, np.zeros((2, x.shape[1])), 0.0)
    ref_s = float(component.extra["period_neutral_s"])
    period_t = phase.period_near(clip, ref_s)
    if not phase.is_cyclic(period_t, clip.n_frames, clip.fps):
        period_t = ref_s
    plane = component.value("phase_plane")[cidx].transpose(1, 0, 2).reshape(2, -1)
    u, g = phase.phase_of(x, kind, plane, period_t * clip.fps, method)
    profile.aligned_fit(x, u, kind, (n - 1) // 2, g, ref)
    return u, g


def apply_component(component: EmotionComponent, target: Clip, s: float, p: Mapping[str, Any]
                    ) -> tuple[Clip, dict[str, Any]]:
    """(O, report): ``target`` with the component at intensity s > 0 (module docstring); report holds
    the relation, its label, the distance it came from and the weights used."""
    rel, dist = measured_relation(component, target, p)
    w = weights(rel, p)
    ratio = component.frame_ratio ** (s * w["timing"])
    src = target if ratio == 1.0 else clip_ops.retime(target, max(2, int(round(ratio * target.n_frames))))
    pf = frames.posture_frames(src)
    pos = {n: i for i, n in enumerate(component.joints)}
    idx = np.array([j for j, n in enumerate(src.joints) if n in pos and not pf.above[j]], dtype=np.int64)
    cidx = np.array([pos[src.joints[j]] for j in idx], dtype=np.int64)
    t_off = np.where(component.value("trunk")[cidx] > 0.5, s * w["lean"], s * w["posture"])
    offset = rot.slerp(np.broadcast_to(rot.IDENTITY, (len(cidx), 4)), component.value("offset")[cidx], t_off)
    twist_off = t_off * component.value("twist_offset")[cidx]
    k = deviation.power_map(component.value("amp")[cidx], s * w["amplitude"])
    shape = s * w["shape"]
    s_b, s_e = component.value("profile_neutral")[cidx], component.value("profile_emotional")[cidx]
    joint_shape = np.any(s_b != s_e, axis=(1, 2)) if shape > 0 else np.zeros(len(cidx), dtype=bool)
    active = joint_shape | ~(np.all(np.abs(k - np.eye(3)) < TOL, axis=(1, 2))
                             & (np.linalg.norm(offset[:, :3], axis=-1) < TOL) & (np.abs(twist_off) < TOL))
    rotations, translations = src.rotations, src.translations
    if np.any(active):
        axes = component.value("bone_axis")[cidx]
        ref = component.value("reference")[cidx]
        sw, a_t = tangent.swing_twist(pf.q[:, idx], axes, ref)
        m_t, e_t = tangent.split(sw)
        e_o = np.einsum("jik,fjk->fji", k, e_t)
        if np.any(joint_shape):
            kind = component.extra.get("phase_kind", "progress")
            x_t = e_t.reshape(len(e_t), -1)
            u, g = _target_phase(component, cidx, x_t, src, p["phase"])
            delta = (s_e - np.einsum("jik,jnk->jni", k, s_b)).transpose(1, 0, 2).reshape(s_b.shape[1], -1)
            e_o += (shape * g[:, None] * profile.evaluate(delta, u, kind)).reshape(e_o.shape)
        q = np.array(pf.q)
        q[:, idx] = rot.compose_unit(rot.compose_unit(ref[None], tangent.rebuild(e_o, rot.compose_unit(offset, m_t))),
                                     tangent.twist(a_t + twist_off, axes))
        rebuilt = np.zeros(src.n_joints, dtype=bool)
        rebuilt[idx[active]] = True
        # joints not rebuilt are copied bit for bit (to_local recomputes the pelvis)
        rotations = rot.make_continuous(np.where(rebuilt[None, :, None], frames.to_local(pf, q), src.rotations),
                                        axis=0)
    report = {"estimator": "relation-aware", "relation": round(rel, 6), "label": relation.label(rel), "distance": round(dist, 6),
              "weights": {k_: round(v, 6) for k_, v in w.items()}, "intensity": s,
              "phase": component.extra.get("phase_kind"),
              "frames": {"target": target.n_frames, "output": src.n_frames}}
    return src.replace(translations=translations, rotations=rotations), report
