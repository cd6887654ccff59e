"""Heading of a clip: which way the body faces each frame, and poses in that heading frame.

Coordinates in the heading frame are (left, up, forward) whatever the clip's up axis; the
facing is ``cross(hip_l - hip_r, up)`` from the landmarks of :mod:`usdemo.motion.landmarks`.
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from .directions import up_vector
from .landmarks import body, indices, world_m


def facing(clip: Clip, pos_m: np.ndarray | None = None) -> np.ndarray:
    """(F, 3) horizontal unit facing direction per frame, ``cross(hip_l - hip_r, up)``.

    For a Y-up clip facing +Z the left hip is on +X and the facing is +Z. Frames where the hips
    are vertically aligned (degenerate) take the clip's mean facing.
    """
    b = body(clip)
    if pos_m is None:
        pos_m, _ = world_m(clip)
    up = up_vector(clip)
    lr = pos_m[:, b.hip_l] - pos_m[:, b.hip_r]
    fwd = np.cross(lr, up)
    fwd -= np.outer(fwd @ up, up)
    n = np.linalg.norm(fwd, axis=-1, keepdims=True)
    mean = fwd.sum(axis=0)
    mean_n = np.linalg.norm(mean)
    fallback = mean / mean_n if mean_n > 1e-9 else _any_horizontal(clip)
    return np.where(n > 1e-9, fwd / np.where(n > 1e-9, n, 1.0), fallback)


def heading_forward(clip: Clip) -> np.ndarray:
    """(3,) the reference forward axis of the heading frame: +Z for Y up, +Y for Z up."""
    v = np.zeros(3)
    v[2 if clip.up_axis == "Y" else 1] = 1.0
    return v


_any_horizontal = heading_forward


def canonical_basis(clip: Clip) -> np.ndarray:
    """(3, 3) rows: the clip-space unit vectors of the canonical (left, up, forward) axes.

    Forward is :func:`heading_forward`, up the up axis, left = up x forward: X, Y, Z for a Y-up
    clip; -X, Z, Y for a Z-up clip. ``canonical_basis(clip) @ v`` gives v in canonical
    coordinates, the same for a Y-up and a Z-up version of one motion.
    """
    up = up_vector(clip)
    fwd = heading_forward(clip)
    return np.stack([np.cross(up, fwd), up, fwd])


def heading_frame_positions(clip: Clip, names: list[str] | None = None) -> np.ndarray:
    """Root-relative joint positions in metres in each frame's heading frame, (F, K, 3).

    Coordinates are (left, up, forward) whatever the clip's up axis: the pelvis's horizontal
    position is subtracted (its height is kept, so a crouch is part of the pose) and every frame
    is turned about the up axis so that the facing is the forward axis. Two clips that differ
    only by where they stand, which way they face, or their up axis give the same array.
    ``names`` selects and orders joints (default: all).
    """
    pos, _ = world_m(clip)
    b = body(clip)
    up = up_vector(clip)
    fwd = facing(clip, pos)
    left = np.cross(up, fwd)
    rel = pos - pos[:, b.pelvis:b.pelvis + 1]
    out = np.empty_like(rel)
    out[..., 0] = np.einsum("fjk,fk->fj", rel, left)
    out[..., 1] = pos @ up
    out[..., 2] = np.einsum("fjk,fk->fj", rel, fwd)
    if names is not None:
        out = out[:, indices(clip, names)]
    return out


def heading_yaw(clip: Clip) -> np.ndarray:
    """(F, 4) rotation about the up axis taking the reference forward (+Z, or +Y for Z up) to the facing."""
    fwd = facing(clip)
    up = up_vector(clip)
    f0 = heading_forward(clip)
    ang = np.arctan2(np.cross(f0, fwd) @ up, fwd @ f0)
    q = np.zeros((len(ang), 4))
    q[:, :3] = up * np.sin(ang / 2)[:, None]
    q[:, 3] = np.cos(ang / 2)
    return q
