"""The rotations the ``posture-amplitude`` statistics are taken on, and the way back.

Every joint but the pelvis: its joint-local rotation (parent frame), as in the paper.
The pelvis: its WORLD rotation with each frame's facing yaw removed,

    A_f = H_f^-1 W_f        H_f: yaw about the up axis from the reference forward to the facing

because the pelvis's local rotation carries the direction of travel: two takes walking in
different directions (every Bandai dataset-2 take does) would otherwise differ by a "posture"
of tens of degrees that is only where the actor walked. The facing and H_f are those of
:mod:`usdemo.metrics.style` (the evaluation measures posture the same way). Joints above the
pelvis (a static BVH root) are left out: they are not posture.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..errors import UsdemoError
from .. import rotations as rot
from . import landmarks
from .heading import heading_yaw


@dataclass(frozen=True)
class PostureFrames:
    """q: (F, J, 4) the rotations statistics use (module docstring), continuous over frames;
    pelvis: its index; heading: (F, 4) H_f; parent_world: (F, 4) world rotation of the pelvis's
    parent (identity for a root pelvis); above: (J,) bool, the pelvis's ancestors."""

    q: np.ndarray
    pelvis: int
    heading: np.ndarray
    parent_world: np.ndarray
    above: np.ndarray


def biped(clip: Clip) -> landmarks.Body | None:
    """The clip's landmarks, or None for a skeleton without a pelvis and two legs (a chain, a prop)."""
    try:
        return landmarks.body(clip)
    except UsdemoError:
        return None


def posture_frames(clip: Clip) -> PostureFrames:
    """The :class:`PostureFrames` of ``clip``; without a biped (:func:`biped`) every joint is local."""
    b = biped(clip)
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (clip.n_frames, 1))
    if b is None:
        return PostureFrames(q=np.array(clip.rotations), pelvis=-1, heading=ident, parent_world=ident,
                             above=np.zeros(clip.n_joints, dtype=bool))
    _, wq = landmarks.world_m(clip)
    pelvis = b.pelvis
    parent = int(clip.skeleton.parents[pelvis])
    parent_world = np.array(wq[:, parent]) if parent >= 0 else ident
    heading = heading_yaw(clip)
    q = np.array(clip.rotations)
    rel = rot.compose_unit(rot.inverse(heading), wq[:, pelvis])
    # continuous over frames, starting in the w >= 0 hemisphere
    q[:, pelvis] = rot.make_continuous(rel * np.where(rel[:1, 3:] < 0, -1.0, 1.0), axis=0)
    above = np.zeros(clip.n_joints, dtype=bool)
    j = parent
    while j >= 0:
        above[j] = True
        j = int(clip.skeleton.parents[j])
    return PostureFrames(q=q, pelvis=pelvis, heading=heading, parent_world=parent_world, above=above)


def to_local(frames: PostureFrames, q: np.ndarray) -> np.ndarray:
    """Joint-local rotations (F, J, 4) from rotations ``q`` in the frames of ``frames``.

    Only the pelvis differs: local = parent_world^-1 H_f A_f.
    """
    out = np.array(q)
    p = frames.pelvis
    if p < 0:
        return out
    world = rot.compose_unit(frames.heading, q[:, p])
    out[:, p] = rot.normalize(rot.compose_unit(rot.inverse(frames.parent_world), world))
    return out
