"""Keep planted feet planted: correct the root's horizontal translation after the rotations change.

Changing leg rotations under an unchanged root trajectory slides the feet (with the root left
alone, the Bandai cases' median foot skating went from T's 0.24 m/s to 0.66 m/s). The root (the
joint whose translation moves, normally the pelvis) gets a new horizontal world velocity

    v_root,O = sum_k w_k (v*_k - u_k,O) / sum_k w_k

u_k,O: the frame-to-frame velocity of foot joint k relative to the root in O (world,
horizontal); v*_k: the velocity k should have while it is planted. Two modes:

``planted``  w_k = 1 while k is in contact in O at both frames, v*_k = 0: a foot O puts down
             stays where it is put;
``target``   w_k = 1 while k is in contact in T at both frames, v*_k = k's velocity in T: a foot
             moves as it did in T whenever T plants it (T's own skating is kept).

Contact is :func:`usdemo.motion.contacts.foot_contacts`' rule (within 3 cm of the foot's
own 5th height percentile). Between contacts (the flight of a run) the correction
v_root,O - v_root,T is interpolated linearly from the neighbouring contact frames. The root
position is the integral of v_root,O from T's first frame; its height is T's.
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from ..kinematics import forward_kinematics
from .. import rotations as rot
from . import directions, landmarks
from .contacts import contacts_of_heights, foot_contacts

MODES = ("planted", "target")


def root_joint(clip: Clip) -> int:
    """Index of the joint whose translation carries the travel: the pelvis or its nearest moving ancestor."""
    j = landmarks.body(clip).pelvis
    while j >= 0:
        t = clip.translations[:, j]
        if np.any(t != t[:1]):
            return j
        j = int(clip.skeleton.parents[j])
    return landmarks.body(clip).pelvis


def _pairs(contact: np.ndarray) -> np.ndarray:
    """(F-1, K) float: 1 where a foot is in contact at both frames of a step."""
    return (contact[1:] & contact[:-1]).astype(np.float64)


def smooth_correction(w: np.ndarray, corr_k: np.ndarray, smoothing: float) -> np.ndarray | None:
    """(N, 3) correction velocities c: argmin sum_f,k w_fk |c_f - corr_fk|^2 + smoothing sum_f |c_f+1 - c_f|^2.

    w: (N, K) contact weights; corr_k: (N, K, 3). One tridiagonal solve per coordinate
    ((W + smoothing L) c = sum_k w_k corr_k, L the path Laplacian): between contacts c runs
    linearly from one contact to the next, and at a change of planted foot it turns over a few
    frames instead of in one (a step in the root's velocity is a spike of jerk). None when no
    foot is ever in contact.
    """
    from scipy.linalg import solve_banded  # imported on use: it costs start-up time of every command
    total = w.sum(axis=1)
    if not np.any(total > 0):
        return None
    n = len(total)
    rhs = np.einsum("fk,fkc->fc", w, corr_k)
    if smoothing <= 0 or n < 2:
        have = total > 0
        steps = np.arange(n)
        c = rhs[have] / total[have, None]
        return np.stack([np.interp(steps, steps[have], c[:, i]) for i in range(3)], axis=-1)
    lap = np.full(n, 2.0)
    lap[0] = lap[-1] = 1.0
    ab = np.zeros((3, n))
    ab[0, 1:] = -smoothing          # super-diagonal
    ab[1] = total + smoothing * lap
    ab[2, :-1] = -smoothing         # sub-diagonal
    return solve_banded((1, 1), ab, rhs)


def lock_root(target: Clip, rotations: np.ndarray, mode: str = "planted", smoothing: float = 0.0) -> np.ndarray:
    """(F, J, 3) translations of O = ``target`` posed with ``rotations`` (F, J, 4); see the module docstring."""
    if mode not in MODES:
        raise ValueError(f"foot lock mode {mode!r}, expected one of {MODES}")
    r = root_joint(target)
    feet = list(landmarks.body(target).feet)
    pos_t, _ = landmarks.world_m(target)                          # metres
    pos_o, wq_o = forward_kinematics(target.skeleton.parents, target.translations, rotations, target.scales)
    pos_o = pos_o * target.meters_per_unit
    up = directions.up_vector(target)
    u_o = np.diff(pos_o[:, feet] - pos_o[:, r:r + 1], axis=0)  # (F-1, K, 3)
    v_root_t = np.diff(pos_t[:, r], axis=0)                    # (F-1, 3)
    if mode == "planted":
        h = pos_o[:, feet, landmarks.up_index(target)]
        w = _pairs(contacts_of_heights(h))
        want = np.zeros_like(u_o)
    else:
        w = _pairs(foot_contacts(target))
        want = np.diff(pos_t[:, feet], axis=0)
    corr_k = want - u_o - v_root_t[:, None]                    # v_root,O - v_root,T per foot
    corr_k -= (corr_k @ up)[..., None] * up
    corr = smooth_correction(w, corr_k, smoothing)
    if corr is None:
        return target.translations
    offset = np.concatenate([np.zeros((1, 3)), np.cumsum(corr, axis=0)], axis=0)  # world metres
    parent = int(target.skeleton.parents[r])
    if parent >= 0:  # into the parent's frame
        offset = rot.rotate(rot.inverse(wq_o[:, parent]), offset)
    out = np.array(target.translations)
    out[:, r] += offset / target.meters_per_unit
    return out
