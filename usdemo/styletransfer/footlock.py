"""Keep planted feet planted: correct the root's horizontal translation after the rotations change.

Changing leg rotations under an unchanged root trajectory slides the feet. For the root (the
joint whose translation moves, normally the pelvis) the horizontal world velocity of O becomes

    v_root,O = v_root,T + sum_k w_k (u_k,T - u_k,O) / sum_k w_k

u_k: the frame-to-frame velocity of foot joint k relative to the root (world, horizontal);
w_k = 1 while k is in contact in T at both frames (:func:`usdemo.metrics.plausibility.foot_contacts`).
So a foot planted in T moves in O exactly as it did in T (its skating is T's). Between contacts
(flight in a run) the correction is interpolated linearly from the neighbouring contact frames.
The root position is the integral of v_root,O from T's first frame; the height is T's.
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from ..kinematics import forward_kinematics
from ..method import quat
from ..metrics import common
from ..metrics.plausibility import foot_contacts


def root_joint(clip: Clip) -> int:
    """Index of the joint whose translation carries the travel: the pelvis or its nearest moving ancestor."""
    j = common.body(clip).pelvis
    while j >= 0:
        t = clip.translations[:, j]
        if np.any(np.abs(t - t[:1]) > 0):
            return j
        j = int(clip.skeleton.parents[j])
    return common.body(clip).pelvis


def lock_root(target: Clip, rotations: np.ndarray) -> np.ndarray:
    """(F, J, 3) translations of O: T's with the root's horizontal travel corrected (module docstring)."""
    r = root_joint(target)
    feet = list(common.body(target).feet)
    contact = foot_contacts(target)
    w = (contact[1:] & contact[:-1]).astype(np.float64)       # (F-1, K)
    pos_t, _ = common.world_m(target)                          # metres
    pos_o, wq_o = forward_kinematics(target.skeleton.parents, target.translations, rotations, target.scales)
    pos_o = pos_o * target.meters_per_unit
    up = common.up_vector(target)
    rel_t = pos_t[:, feet] - pos_t[:, r:r + 1]
    rel_o = pos_o[:, feet] - pos_o[:, r:r + 1]
    du = np.diff(rel_t, axis=0) - np.diff(rel_o, axis=0)       # (F-1, K, 3)
    du -= (du @ up)[..., None] * up
    total = w.sum(axis=1)
    have = total > 0
    if not np.any(have):
        return target.translations
    corr = np.einsum("fk,fkc->fc", w, du)[have] / total[have, None]
    steps = np.arange(len(w))
    corr = np.stack([np.interp(steps, steps[have], corr[:, c]) for c in range(3)], axis=-1)
    offset = np.concatenate([np.zeros((1, 3)), np.cumsum(corr, axis=0)], axis=0)  # world metres
    parent = int(target.skeleton.parents[r])
    if parent >= 0:  # into the parent's frame, and its scale-free clip units
        offset = quat.rotate(quat.conj(wq_o[:, parent]), offset)
    out = np.array(target.translations)
    out[:, r] += offset / target.meters_per_unit
    return out
