"""Each joint's motion as a mean posture and a swing about it, in the PARENT's frame.

For one joint with rotations q_f (F, 4) (:mod:`usdemo.styletransfer.frames`):

    M    = mean_f q_f                       chordal mean: the posture
    e_f  = log(q_f M^-1)                     (3,) rotation vector in the parent's frame, rad
    q_f  = exp(e_f) M                        exactly: rebuilt without integration or drift

In the parent's frame a hinge (an elbow, a knee) turns about one fixed axis whatever the joint's
mean twist about its bone; in the joint's own frame (M^-1 q_f, as :mod:`usdemo.styletransfer.deviation`
takes it) that axis turns with the twist, so the deviations of two takes whose forearms are
twisted differently point along different axes, and mixing them (adding E's profile to T's
motion) would make the hinge wobble off its plane.

Twist and swing. The statistics are taken on the SWING only: each rotation is split exactly as

    q_f = s_f t_f      t_f = rotation by a_f about the bone axis o (the joint's own frame)

(o: the offset of the joint's bone child, :func:`usdemo.metrics.style.bone_children`; no bone,
no twist). The bone points along q_f o = s_f o: the twist does not move it. Kept inside the
deviations, T's twist would turn the bone as soon as the swing changes under it (a rotation
about the MEAN bone direction moves a bone that is elsewhere), so an elbow that is a hinge in
T, E and G wobbles off its plane in O. The estimator changes the swing and T's twist angle gets
only E's change of mean twist (a posture).
"""
from __future__ import annotations

import numpy as np

from ... import rotations as rot
from ...clip import Clip
from ...method import quat
from ...metrics import style
from ...styletransfer import deviation


def bone_axes(clip: Clip) -> np.ndarray:
    """(J, 3) unit direction of each joint's bone in the joint's own frame; 0 for a joint without one."""
    kids = style.bone_children(clip)
    off = style.bone_offsets(clip)[np.maximum(kids, 0)]
    n = np.linalg.norm(off, axis=-1, keepdims=True)
    return np.where((kids[:, None] >= 0) & (n > 0), off / np.where(n > 0, n, 1.0), 0.0)


def split(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M (J, 4), e (F, J, 3)) of rotations q (F, J, 4): mean posture and parent-frame deviations."""
    m = deviation.mean_posture(q)
    return m, quat.log(rot.compose_unit(q, rot.inverse(m)[None]))


def rebuild(e: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(F, J, 4) rotations exp(e_f) M from deviations e (F, J, 3) and postures m (J, 4)."""
    return rot.normalize(rot.compose_unit(quat.exp(e), m[None]))


def swing_twist(q: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s (F, J, 4) swings, a (F, J) twist angles, rad, continuous over frames) of rotations q
    (F, J, 4) about bone axes (J, 3) (0: no twist)."""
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
