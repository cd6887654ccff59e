"""The posture-amplitude component of a neutral/emotional pair (the plugin's ``estimate``).

Per joint, on the rotations of :mod:`.frames` (joint-local; the pelvis heading-free):
  offset (J, 4)      P = M_E M_B^-1, the change of mean posture (parent frame; Unuma's constant term)
  amp (J, 3, 3)      K, the deviation-amplitude map in B's principal axes, gains (J, 3) beside it
                     (:mod:`.deviation`)
  frame_ratio        P_E / P_B of gait periods, else of motion-energy durations (:mod:`.timing`)
The pelvis's ancestors (a static BVH root) are not posture: identity offset, K = I.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ... import rotations as rot
from ...clip import Clip
from ...component.model import EmotionComponent
from ...motion import cycle_timing as timing, deviation, posture_frames as frames


def estimate_component(name: str, version: str, neutral: Clip, emotional: Clip, p: Mapping[str, Any]
                       ) -> EmotionComponent:
    """The component (labelled estimator ``name`` version ``version``) of ``emotional``
    relative to ``neutral`` (same joints, same order), for resolved params ``p``."""
    fb, fe = frames.posture_frames(neutral), frames.posture_frames(emotional)
    m_b, m_e = deviation.mean_posture(fb.q), deviation.mean_posture(fe.q)
    offset = rot.normalize(rot.compose_unit(m_e, rot.inverse(m_b)))
    c_b = deviation.second_moment(deviation.deviations(fb.q, m_b))
    c_e = deviation.second_moment(deviation.deviations(fe.q, m_e))
    amp, gains = deviation.amplitude_map(c_b, c_e, min_amplitude=p["min_amplitude"], max_ratio=p["max_ratio"],
                                         isotropic=p["amplitude"] == "isotropic")
    keep = fb.above | fe.above  # the pelvis's ancestors (static roots): not posture
    offset[keep] = rot.IDENTITY
    amp[keep] = np.eye(3)
    gains[keep] = 1.0
    fallbacks = deviation.low_amplitude_fallbacks(neutral.joints, c_b, p["min_amplitude"], keep)
    ratio, how = timing.speed_ratio(neutral, emotional, p["max_ratio"])
    return EmotionComponent(
        estimator=name, estimator_version=version, joints=neutral.joints,
        values={"offset": offset, "amp": amp, "gains": gains},
        frame_ratio=ratio, params=p, fallbacks=fallbacks,
        extra={"timing_from": how, "pelvis": neutral.joints[fb.pelvis] if fb.pelvis >= 0 else None,
               "eq9_ratio": (emotional.n_frames / emotional.fps) / (neutral.n_frames / neutral.fps),
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames}})
