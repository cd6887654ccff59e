"""Which vector is a joint's "joint vector" (paper section 2.2), and which joints are world-oriented.

The paper's joint vector joins a joint to its child. Here it is a fixed unit direction ``d``
(J, 3) in the joint's own frame, so the joint vector at frame f is ``v = R_f d`` expressed in
the PARENT's frame (R_f: the joint's local rotation). Choosing, per joint:

1. the normalised mean of the unit offsets of its children with a non-zero offset (one child:
   that child's direction; a spine joint with neck + two shoulders: close to the neck; a hips
   joint with spine + two legs: close to the spine);
2. if the children cancel out (|mean| < 0.25, e.g. two opposite children only), the child with
   the largest subtree, then the first one;
3. a leaf, or a joint whose children all sit on it (Bandai End Sites have OFFSET 0 0 0): the
   joint's own incoming bone continued straight, ``R_rest^-1 t`` (the bone "points on");
4. nothing at all (an isolated joint at its parent's origin): the local X axis.

Child offsets are the skeleton's rest translations, or the clip's mean translation when the
rest one is zero (a reader that leaves rest translations empty).

A joint is *world-oriented* when its local rotation is a world orientation: a root, or a joint
whose parent is world-oriented and never moves (Bandai's static ``joint_Root`` above ``Hips``).
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from .. import rotations as rot

#: below this length (clip units) an offset counts as zero
ZERO_LENGTH = 1e-9
_X = np.array([1.0, 0.0, 0.0])


def _subtree_sizes(parents: np.ndarray) -> np.ndarray:
    size = np.ones(len(parents), dtype=np.int64)
    for j in range(len(parents) - 1, -1, -1):  # children come after parents
        if parents[j] >= 0:
            size[parents[j]] += size[j]
    return size


def child_offsets(clip: Clip) -> np.ndarray:
    """(J, 3) each joint's offset from its parent: rest translation, else the clip's mean."""
    rest = np.array(clip.skeleton.rest_translations, dtype=np.float64)
    mean = clip.translations.mean(axis=0)
    zero = np.linalg.norm(rest, axis=-1) <= ZERO_LENGTH
    rest[zero] = mean[zero]
    return rest


def bone_directions(clip: Clip) -> tuple[np.ndarray, list[str]]:
    """Unit joint-vector directions d (J, 3) in each joint's own frame, and how each was chosen.

    The second value names the rule per joint: ``"children"``, ``"largest-subtree"``,
    ``"own-bone"`` or ``"x-axis"`` (see the module docstring).
    """
    sk = clip.skeleton
    parents = sk.parents
    offs = child_offsets(clip)
    lengths = np.linalg.norm(offs, axis=-1)
    units = np.where(lengths[:, None] > ZERO_LENGTH, offs / np.maximum(lengths, ZERO_LENGTH)[:, None], 0.0)
    sizes = _subtree_sizes(parents)
    rest_inv = rot.inverse(sk.rest_rotations)
    dirs = np.empty((sk.n_joints, 3))
    how: list[str] = []
    for j, kids in enumerate(sk.children()):
        kids = [c for c in kids if lengths[c] > ZERO_LENGTH]
        if kids:
            m = units[kids].mean(axis=0)
            if np.linalg.norm(m) >= 0.25:
                dirs[j] = m / np.linalg.norm(m)
                how.append("children")
                continue
            best = max(kids, key=lambda c: (sizes[c], -c))
            dirs[j] = units[best]
            how.append("largest-subtree")
        elif lengths[j] > ZERO_LENGTH:
            d = rot.rotate(rest_inv[j], units[j])
            dirs[j] = d / np.linalg.norm(d)
            how.append("own-bone")
        else:
            dirs[j] = _X
            how.append("x-axis")
    return dirs, how


def up_vector(clip: Clip) -> np.ndarray:
    """The world up axis (3,) of the clip."""
    return np.array([0.0, 1.0, 0.0]) if clip.up_axis == "Y" else np.array([0.0, 0.0, 1.0])


def world_oriented(clip: Clip, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Which joints carry a world orientation, and the world up axis in each one's parent frame.

    Returns (mask (J,) bool, up (J, 3)); ``up`` is meaningful where mask is True.
    """
    parents = clip.skeleton.parents
    q = clip.rotations
    mask = np.zeros(len(parents), dtype=bool)
    up = np.tile(up_vector(clip), (len(parents), 1))
    world_q = np.tile(rot.IDENTITY, (len(parents), 1))  # frame-0 world rotations
    static: dict[int, bool] = {}
    for j, p in enumerate(parents):
        if p < 0:
            mask[j] = True
            world_q[j] = q[0, j]
            continue
        world_q[j] = rot.compose_unit(world_q[p], q[0, j])
        if mask[p]:
            if p not in static:  # the parent's rotation never changes
                static[p] = bool(np.all(np.abs(q[:, p] - q[0, p]) <= tol))
            if static[p]:
                mask[j] = True
                up[j] = rot.rotate(rot.inverse(world_q[p]), up_vector(clip))
    return mask, up
