"""Each joint's motion as a mean posture and a swing about it, in the PARENT's frame.

For one joint with rotations q_f (F, 4) (:mod:`usdemo.motion.posture_frames`):

    M    = mean_f q_f                       chordal mean: the posture
    e_f  = log(q_f M^-1)                     (3,) rotation vector in the parent's frame, rad
    q_f  = exp(e_f) M                        exactly: rebuilt without integration or drift

In the parent's frame a hinge (an elbow, a knee) turns about one fixed axis whatever the joint's
mean twist about its bone; in the joint's own frame (M^-1 q_f, as posture-amplitude's deviations
takes it) that axis turns with the twist, so the deviations of two takes whose forearms are
twisted differently point along different axes, and mixing them (adding E's profile to T's
motion) would make the hinge wobble off its plane.

Twist and swing. The statistics are taken on the SWING only: each rotation is split exactly as

    q_f = R s_f t_f    t_f = rotation by a_f about the bone axis o (the joint's own frame)

R, the reference, is B's mean rotation of the joint, the same for B, E and every target, so that
a hinge's axis is one axis in all of them, and s_f stays far from the half turn at which the
split is singular (a Bandai hip is turned about 180 degrees from its parent: split from the
identity, its twist flipped by pi between frames).

(o: the joint-vector direction of :func:`usdemo.motion.directions.bone_directions`, for joints
with children; a leaf has no twist). The bone points along q_f o = R s_f o: the twist does not move it. Kept inside the
deviations, T's twist would turn the bone as soon as the swing changes under it (a rotation
about the MEAN bone direction moves a bone that is elsewhere), so an elbow that is a hinge in
T, E and G wobbles off its plane in O. The estimator changes the swing and T's twist angle gets
only E's change of mean twist (a posture).
"""
from __future__ import annotations

import numpy as np

from ... import rotations as rot
from ...clip import Clip
from ...motion.directions import bone_directions

#: direction rules of bone_directions that name a real bone (a leaf's is a guess: no twist there)
BONE_RULES = ("children", "largest-subtree")


def bone_axes(clip: Clip) -> np.ndarray:
    """(J, 3) unit direction of each joint's bone in the joint's own frame; 0 for a leaf."""
    dirs, rules = bone_directions(clip)
    has = np.array([r in BONE_RULES for r in rules], dtype=bool)
    return np.where(has[:, None], dirs, 0.0)


def split(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M (J, 4), e (F, J, 3)) of rotations q (F, J, 4): mean posture and parent-frame deviations."""
    m = rot.mean_rotation(q, axis=0)
    return m, rot.log(rot.compose_unit(q, rot.inverse(m)[None]))


def rebuild(e: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(F, J, 4) rotations exp(e_f) M from deviations e (F, J, 3) and postures m (J, 4)."""
    return rot.normalize(rot.compose_unit(rot.exp(e), m[None]))


def swing_twist(q: np.ndarray, axes: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s (F, J, 4) swings, a (F, J) twist angles, rad, continuous over frames) of rotations q
    (F, J, 4) about bone axes (J, 3) (0: no twist), measured from ``reference`` (J, 4):
    q_f = reference s_f twist(a_f)."""
    q = rot.compose_unit(rot.inverse(reference)[None], q)
    c = np.sum(q[..., :3] * axes, axis=-1)
    a = np.unwrap(2.0 * np.arctan2(c, q[..., 3]), axis=0)
    return rot.normalize(rot.compose_unit(q, twist(-a, axes))), a


def twist(a: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(F, J, 4) rotations by angles a (F, J) about bone axes (J, 3)."""
    h = 0.5 * np.asarray(a)[..., None]
    return np.concatenate([np.sin(h) * axes, np.cos(h)], axis=-1)


def mean_twist(a: np.ndarray) -> np.ndarray:
    """(J,) circular mean of twist angles a (F, J), rad."""
    return np.arctan2(np.sin(a).mean(axis=0), np.cos(a).mean(axis=0))


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles in [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
