"""estimate: the relation-aware component of an emotional clip E relative to a neutral B.

Per joint, on the rotations of :mod:`usdemo.motion.posture_frames` (joint-local,
the pelvis heading-free), split into swing and twist (:mod:`.tangent`):

  offset (J, 4)           P = M_E M_B^-1, the change of mean swing posture (parent frame)
  twist_offset (J,)       the change of mean twist about the bone, rad
  amp (J, 3, 3)           K, the swing-amplitude map in B's principal axes; gains (J, 3) beside it
                          (:func:`usdemo.motion.deviation.amplitude_map`, on the swing)
  phase_plane (J, 2, 3)   B's cycle plane (:mod:`.phase`), to put E and any target on B's phase
  profile_neutral,        S_B, S_E (J, N, 3): the swing deviations as functions of that phase
  profile_emotional       (:mod:`.profile`; a cycle's harmonics, or a one-off's cosine terms)
  bone_axis (J, 3)        the twist axes; reference (J, 4) the rotations swings are measured from;
                          trunk (J,) 1 for the pelvis up to the head (the lean)
  relation_*              B's action signature (:mod:`.relation`)
  frame_ratio             P_E / P_B of the cycle periods (E's searched within a factor 2 of B's),
                          else of motion-energy durations
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ... import rotations as rot
from ...clip import Clip
from ...component.model import EmotionComponent
from ...motion import cycle_timing as timing, deviation, posture_frames as frames
from . import phase, profile, relation, tangent


def trunk(clip: Clip) -> np.ndarray:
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


def estimate_component(neutral: Clip, emotional: Clip, p: Mapping[str, Any], name: str, version: str
                       ) -> EmotionComponent:
    """The component (module docstring) of clips with the same joints in the same order."""
    fb, fe = frames.posture_frames(neutral), frames.posture_frames(emotional)
    keep = fb.above | fe.above  # the pelvis's ancestors (static roots): not posture
    axes = tangent.bone_axes(neutral)
    ref = rot.mean_rotation(fb.q, axis=0)
    sw_b, a_b = tangent.swing_twist(fb.q, axes, ref)
    sw_e, a_e = tangent.swing_twist(fe.q, axes, ref)
    m_b, d_b = tangent.split(sw_b)
    m_e, d_e = tangent.split(sw_e)
    d_twist = tangent.wrap(tangent.mean_twist(a_e) - tangent.mean_twist(a_b))
    offset = rot.normalize(rot.compose_unit(m_e, rot.inverse(m_b)))
    c_b = deviation.second_moment(d_b)
    amp, gains = deviation.amplitude_map(c_b, deviation.second_moment(d_e), min_amplitude=p["min_amplitude"],
                                         max_ratio=p["max_ratio"], isotropic=False)
    d_b[:, keep] = 0.0
    d_e[:, keep] = 0.0
    j = neutral.n_joints
    period_b = phase.period_of(neutral)
    period_e = phase.period_near(emotional, period_b)
    cyclic = (phase.is_cyclic(period_b, neutral.n_frames, neutral.fps)
              and phase.is_cyclic(period_e, emotional.n_frames, emotional.fps))
    kind = "cycle" if cyclic else "progress"
    xb, xe = d_b.reshape(len(d_b), -1), d_e.reshape(len(d_e), -1)
    pf_b = period_b * neutral.fps if cyclic else 0.0
    pf_e = period_e * emotional.fps if cyclic else 0.0
    plane = phase.cycle_plane(xb, pf_b) if cyclic else np.zeros((2, 3 * j))
    h = int(p["harmonics"] if cyclic else p["progress_harmonics"])
    u_b, g_b = phase.phase_of(xb, kind, plane, pf_b, p["phase"])
    u_e, g_e = phase.phase_of(xe, kind, plane, pf_e, p["phase"])
    s_b = profile.fit(xb, u_b, kind, h, g_b)
    s_e = profile.aligned_fit(xe, u_e, kind, h, g_e, s_b)
    offset[keep] = rot.IDENTITY
    amp[keep] = np.eye(3)
    gains[keep] = 1.0
    d_twist[keep] = 0.0
    fallbacks = deviation.low_amplitude_fallbacks(neutral.joints, c_b, p["min_amplitude"], keep,
                                                  "principal swing directions")
    if cyclic:
        ratio, how = float(np.clip(period_e / period_b, 1.0 / p["max_ratio"], p["max_ratio"])), "period"
    else:
        ratio, how = timing.speed_ratio(neutral, emotional, p["max_ratio"])
    return EmotionComponent(
        estimator=name, estimator_version=version, joints=neutral.joints,
        values={"offset": offset, "twist_offset": d_twist, "amp": amp, "gains": gains,
                "phase_plane": plane.reshape(2, j, 3).transpose(1, 0, 2),
                "profile_neutral": s_b.reshape(-1, j, 3).transpose(1, 0, 2),
                "profile_emotional": s_e.reshape(-1, j, 3).transpose(1, 0, 2),
                "bone_axis": axes, "reference": ref, "trunk": trunk(neutral), **relation.signature(neutral)},
        frame_ratio=ratio, params=dict(p), fallbacks=fallbacks,
        extra={"timing_from": how, "phase_kind": kind,
               "period_neutral_s": period_b if cyclic else None,
               "period_emotional_s": period_e if cyclic else None,
               "pelvis": neutral.joints[fb.pelvis] if fb.pelvis >= 0 else None,
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames}})
