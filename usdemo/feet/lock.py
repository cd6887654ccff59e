"""Keep planted feet planted: correct the root's horizontal translation after the rotations change.

Changing leg rotations under an unchanged root trajectory slides the feet (with the root left
alone, the Bandai cases' median foot skating went from T's 0.24 m/s to 0.66 m/s). The root (the
joint whose translation moves, normally the pelvis) gets a new horizontal velocity

    v_root = sum_k w_k (v*_k - u_k,O) / sum_k w_k

u_k,O: the frame-to-frame velocity of foot joint k relative to the root in O (world,
horizontal); v*_k: the velocity k should have while it is planted. Two modes:

``planted``  w_k = 1 while k is in contact in O at both frames, v*_k = 0: a foot O puts down
             stays where it is put;
``target``   w_k = 1 while k is in contact in T at both frames, v*_k = k's velocity in T: a foot
             moves as it did in T whenever T plants it (T's own skating is kept).

Contact is :func:`usdemo.motion.contacts.contacts_of_heights`' rule (within 3 cm of the foot's
own 5th height percentile). The correction is the change c = v_root - v_root,O of O's own root
velocity (O's travel is the estimator's: the same as T's for most, but an estimator may change
it); between contacts (the flight of a run) c is interpolated from the neighbouring contact
frames (:func:`smooth_correction`). The root position is O's plus the integral of c from the
first frame (0 there); its height is O's. Positions, heights and "horizontal" are those of
:mod:`.space` (skeleton space in world metres, the stage's up axis).
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..motion import landmarks
from ..motion.contacts import contacts_of_heights
from .space import pose, space_of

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


def lock_root(target: Clip, output: Clip, mode: str = "planted", smoothing: float = 0.0) -> np.ndarray:
    """(F, J, 3) translations of ``output`` (O) with the root corrected (module docstring).

    target: T on O's frames (same skeleton, same frame count); output: O, its rotations and
    translations as the estimator made them. Clip units, like ``output.translations``.
    """
    if mode not in MODES:
        raise ValueError(f"foot lock mode {mode!r}, expected one of {MODES}")
    r = root_joint(target)
    feet = list(landmarks.body(target).feet)
    space = space_of(target)
    pos_o, wq_o = pose(output, output.translations, output.rotations)
    u_o = np.diff(pos_o[:, feet] - pos_o[:, r:r + 1], axis=0)  # (F-1, K, 3)
    v_root_o = np.diff(pos_o[:, r], axis=0)                    # (F-1, 3)
    if mode == "planted":
        w = _pairs(contacts_of_heights(space.heights(pos_o[:, feet])))
        want = np.zeros_like(u_o)
    else:
        pos_t, _ = pose(target, target.translations, target.rotations)
        w = _pairs(contacts_of_heights(space.heights(pos_t[:, feet])))
        want = np.diff(pos_t[:, feet], axis=0)
    corr_k = space.horizontal(want - u_o - v_root_o[:, None])  # v_root - v_root,O per foot
    corr = smooth_correction(w, corr_k, smoothing)
    if corr is None:
        return output.translations
    offset = np.concatenate([np.zeros((1, 3)), np.cumsum(corr, axis=0)], axis=0)  # skeleton space, metres
    parent = int(output.skeleton.parents[r])
    if parent >= 0:  # into the parent's frame
        offset = rot.rotate(rot.inverse(wq_o[:, parent]), offset)
    out = np.array(output.translations)
    out[:, r] += offset / space.metres
    return out
