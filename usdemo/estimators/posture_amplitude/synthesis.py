"""Adding a posture-amplitude component to a target (the plugin's ``apply``).

  T' = T resampled to round(ratio^s n_T) frames (same fps)
  O_f = P^(s w_P) M_T' exp(K^(s w_A) log(M_T'^-1 T'_f))      per joint and frame, no integration

The target is retimed first, so that posture and amplitude work on the frames O will have, and
the root keeps T's path; the host's feet stage (:mod:`usdemo.feet`) then keeps planted feet
planted, on those same frames. Joints the component does not name keep their motion; so do the
pelvis's ancestors (a static BVH root).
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


def _retimed(component: EmotionComponent, target: Clip, s: float, mode: str) -> Clip:
    """The target resampled to round(ratio^s n_T) frames (same fps), or the target itself."""
    ratio = {"period": component.frame_ratio, "eq9": float(component.extra.get("eq9_ratio", 1.0))}.get(mode, 1.0)
    if ratio == 1.0:
        return target
    return clip_ops.retime(target, clip_ops.output_frames(target.n_frames, ratio, s))


def _maps(component: EmotionComponent, cidx: np.ndarray, p: Mapping[str, Any], s: float
          ) -> tuple[np.ndarray, np.ndarray]:
    """(K, 4) offsets P^(s w_P) and (K, 3, 3) maps K^(s w_A) of the component joints ``cidx``."""
    n = len(cidx)
    offset = component.value("offset")[cidx] if p["posture"] else np.tile(rot.IDENTITY, (n, 1))
    offset = rot.power(offset, s * p["posture_weight"])
    k = component.value("amp")[cidx] if p["amplitude"] != "none" else np.tile(np.eye(3), (n, 1, 1))
    if p["amplitude"] == "isotropic":
        k = np.cbrt(np.abs(np.linalg.det(k)))[:, None, None] * np.eye(3)[None]
    return offset, deviation.power_map(k, s * p["amplitude_weight"])


def apply_component(component: EmotionComponent, target: Clip, s: float, p: Mapping[str, Any]) -> Clip:
    """``target`` with ``component`` added at intensity ``s`` (not 0), resolved params ``p``."""
    src = _retimed(component, target, s, p["timing"])
    pf = frames.posture_frames(src)
    pos = {n: i for i, n in enumerate(component.joints)}
    idx = np.array([j for j, n in enumerate(src.joints) if n in pos and not pf.above[j]], dtype=np.int64)
    cidx = np.array([pos[src.joints[j]] for j in idx], dtype=np.int64)
    offset, k = _maps(component, cidx, p, s)
    active = ~(np.all(np.abs(k - np.eye(3)) < 1e-12, axis=(1, 2))
               & (np.linalg.norm(offset[:, :3], axis=-1) < 1e-12))
    rotations = src.rotations
    if np.any(active):
        j, ka, oa = idx[active], k[active], offset[active]
        qt = pf.q[:, j]
        m_t = deviation.mean_posture(qt)
        d_o = np.einsum("jik,fjk->fji", ka, deviation.deviations(qt, m_t))
        q = np.array(pf.q)
        q[:, j] = rot.normalize(rot.compose_unit(rot.compose_unit(oa, m_t)[None], rot.exp(d_o)))
        rebuilt = np.zeros(src.n_joints, dtype=bool)
        rebuilt[j] = True
        # joints not rebuilt are copied bit for bit (to_local recomputes the pelvis)
        rotations = rot.make_continuous(np.where(rebuilt[None, :, None], frames.to_local(pf, q), src.rotations),
                                        axis=0)
    meta = dict(target.metadata)
    meta["posture_amplitude"] = {"intensity": s, "frames": {"target": target.n_frames, "output": src.n_frames},
                                 "passthrough_joints": [n for n in target.joints if n not in pos],
                                 "params": dict(p)}
    return src.replace(rotations=rotations, metadata=meta)
