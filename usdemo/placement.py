"""Where a skeleton stands in the world: applying and baking a skeleton-to-world matrix.

A UsdSkel Skeleton's joint transforms are in the Skeleton prim's space; the prim's local-to-world
transform (its own xformOps and its ancestors') puts that space in the stage's world. glTF
conversions (CesiumMan, BrainStem) stand a Z-forward rig up by turning a ``Z_UP`` ancestor -90
degrees about X. A :class:`~usdemo.clip.Clip` keeps that matrix as ``placement``; outputs that
have a place for it author it (the UsdSkel writer, on the SkelRoot), the others bake it into the
root joints (:func:`bake_placement`, used by the BVH writer and, for an animated placement, by
the USD reader).

Matrices are USD's row-vector convention: ``p_world = p M[:3, :3] + M[3, :3]``; for the
column-vector rotation of :mod:`usdemo.rotations` the linear block is transposed.

Baking is exact for a similarity (rotation, uniform scale, translation): the root joints take the
rotation and translation, and the uniform scale multiplies every joint's translation (positions
are linear in the translations, so every joint lands where the matrix puts it). A matrix with
shear or non-uniform scale cannot be written as joint rotations and translations: its nearest
rotation (polar decomposition) and the cube root of its determinant are baked, and
:func:`bake_placement` reports the largest joint-position error that leaves.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import rotations as rot
from .clip import Clip

#: Relative deviation from a similarity under which a matrix counts as one (float32 USD data).
SIMILARITY_TOLERANCE = 1e-6


class Similarity(NamedTuple):
    """A matrix split as ``p -> translation + scale * R(rotation) p``.

    rotation: (..., 4) unit quaternions (x, y, z, w); scale: (...,) > 0; translation (..., 3);
    exact: (...,) bool, whether the matrix is that similarity (within SIMILARITY_TOLERANCE).
    """

    rotation: np.ndarray
    scale: np.ndarray
    translation: np.ndarray
    exact: np.ndarray


def similarity(m: np.ndarray) -> Similarity:
    """The similarity nearest the row-vector matrices ``m`` (..., 4, 4) (polar decomposition)."""
    m = np.asarray(m, dtype=np.float64)
    linear = np.swapaxes(m[..., :3, :3], -1, -2)  # column-vector convention
    u, sv, vt = np.linalg.svd(linear)
    flip = np.linalg.det(u @ vt) < 0  # a mirror: keep the nearest proper rotation
    u = u.copy()
    u[..., :, 2] *= np.where(flip, -1.0, 1.0)[..., None]
    r = u @ vt
    det = np.linalg.det(linear)
    scale = np.cbrt(np.abs(det))
    scale = np.where(scale > 0, scale, 1.0)
    dev = np.max(np.abs(linear - scale[..., None, None] * r), axis=(-2, -1)) / scale
    return Similarity(rotation=rot.from_matrix(r), scale=scale, translation=m[..., 3, :3].copy(),
                      exact=(dev <= SIMILARITY_TOLERANCE) & ~flip & (det > 0))


def place(positions: np.ndarray, rotations: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Skeleton-space world positions (F, J, 3) and rotations (F, J, 4) put in the stage's world
    by the row-vector matrix ``m`` (4, 4) (or one per frame, (F, 4, 4)); rotations take the
    matrix's rotation part (scale and shear removed)."""
    m = np.asarray(m, dtype=np.float64)
    if m.ndim == 2:
        pos = positions @ m[:3, :3] + m[3, :3]
    else:
        pos = np.einsum("fji,fik->fjk", positions, m[:, :3, :3]) + m[:, None, 3, :3]
    turn = similarity(m).rotation
    turn = np.broadcast_to(turn if m.ndim == 2 else turn[:, None], rotations.shape)
    return pos, rot.compose_unit(turn, rotations)


def bake_placement(clip: Clip, matrices: np.ndarray | None = None) -> tuple[Clip, float]:
    """``clip`` with its placement baked into the joints: (clip with ``placement=None``,
    largest joint-position error in clip units, 0 for a similarity).

    matrices: the skeleton-to-world matrix, (4, 4), or one per frame (F, 4, 4); default the
    clip's ``placement`` (the identity when it has none: the clip comes back unchanged).
    Roots take the rotation and translation; a uniform scale other than 1 multiplies every
    joint's translation (and the rest translations), so joint positions scale with it.
    """
    m = clip.placement if matrices is None else np.asarray(matrices, dtype=np.float64)
    if m is None:
        return clip.replace(placement=None), 0.0
    per_frame = m.ndim == 3
    sim = similarity(m)
    roots = np.flatnonzero(clip.skeleton.parents < 0)
    t = np.array(clip.translations)
    q = np.array(clip.rotations)
    skeleton = clip.skeleton
    scale = sim.scale[:, None, None] if per_frame else sim.scale
    if not np.allclose(sim.scale, 1.0, rtol=0, atol=SIMILARITY_TOLERANCE):
        t *= scale
        if not per_frame:
            import dataclasses
            skeleton = dataclasses.replace(skeleton, rest_translations=skeleton.rest_translations * sim.scale)
    turn = sim.rotation[:, None] if per_frame else sim.rotation
    shift = sim.translation[:, None] if per_frame else sim.translation
    q[:, roots] = rot.compose_unit(np.broadcast_to(turn, q[:, roots].shape), q[:, roots])
    t[:, roots] = rot.rotate(np.broadcast_to(turn, q[:, roots].shape), t[:, roots]) + shift
    baked = clip.replace(skeleton=skeleton, translations=t, rotations=rot.make_continuous(q, axis=0),
                         placement=None)
    error = 0.0
    if not np.all(sim.exact):
        want, _ = place(*clip.world(), m)
        got, _ = baked.world()
        error = float(np.max(np.abs(got - want)))
    return baked, error


def _polar_rotation(linear: np.ndarray) -> np.ndarray:
    """(..., 3, 3) nearest proper rotations of the column-vector matrices ``linear``."""
    u, _, vt = np.linalg.svd(linear)
    u = u.copy()
    u[..., :, 2] *= np.where(np.linalg.det(u @ vt) < 0, -1.0, 1.0)[..., None]
    return u @ vt


def bake_scales(clip: Clip) -> Clip:
    """``clip`` without joint scales, every joint where UsdSkel puts it.

    UsdSkel composes joint matrices, ``world_k = world_parent @ T R S`` (column vectors), so a
    joint's scale (negative ones too) scales and mirrors everything below it. Here each joint's
    world position comes from those matrices; its world rotation is the nearest rotation of its
    world matrix; local translations and rotations are then taken back from them, so joint
    positions are exact and the scale is carried by the translations (animated wherever a
    scale is). For outputs without scale (BVH).
    """
    if clip.scales is None:
        return clip
    f, j = clip.n_frames, clip.n_joints
    local = np.zeros((f, j, 4, 4))
    local[..., :3, :3] = rot.to_matrix(clip.rotations) * clip.scales[..., None, :]
    local[..., :3, 3] = clip.translations
    local[..., 3, 3] = 1.0
    world = np.empty_like(local)
    parents = clip.skeleton.parents
    for k, p in enumerate(parents):
        world[:, k] = local[:, k] if p < 0 else world[:, p] @ local[:, k]
    pos = world[..., :3, 3]
    r = _polar_rotation(world[..., :3, :3])  # (F, J, 3, 3)
    t = np.array(pos)
    rl = np.array(r)
    for k, p in enumerate(parents):
        if p >= 0:
            rp_t = np.swapaxes(r[:, p], -1, -2)
            t[:, k] = np.einsum("fab,fb->fa", rp_t, pos[:, k] - pos[:, p])
            rl[:, k] = rp_t @ r[:, k]
    q = rot.make_continuous(rot.from_matrix(rl), axis=0)
    return clip.replace(translations=t, rotations=q, scales=None)
