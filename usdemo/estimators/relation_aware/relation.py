"""How related the neutral clip B's action is to the target T's, measured from the clips alone.

An action signature per joint, from :mod:`usdemo.motion`:

    sigma_j   RMS over frames of the joint vector's frame-to-frame turn (the paper's eq. 1, 4),
              times fps: how fast the joint swings, rad/s
    M_j       the mean posture (chordal mean of the rotations of
              :mod:`usdemo.motion.posture_frames`: joint-local, the pelvis heading-free)

and the distance between two signatures, two dimensionless terms averaged (1 = a clearly visible
difference, the scales of the evaluation's style distance):

    swing term    mean_j |ln(max(sigma_B,j, 0.1) / max(sigma_T,j, 0.1))| / ln 1.5   (joints that move in either)
    posture term  mean_j angle(M_B,j, M_T,j) / 10 deg
    d = (swing + posture) / 2,       relation = 1 / (1 + (d / d_half)^4)   in [0, 1]

On the Bandai captures two takes of one action are at d = 0.13-0.31 (relation 0.99-1.00 with
the default d_half = 1.2), a walk and a walk turning left at 0.2 (1.00), a walk and a run at
1.7-1.8 (0.15-0.2), a walk and a wave at 2.7 (0.04). The fourth power keeps the relation flat
near both ends, so take-to-take noise does not move the weights; ``d_half`` (where it is 0.5)
was chosen on the tune split (docs/method.md, the ablation). B's signature is stored in the
component so that ``apply`` needs no clip but the target. Every step is vectorised over frames;
a clip longer than 4096 frames is measured on its middle 4096.

Labels, for messages only: "same action" (relation >= 0.9), "related action" (>= 0.5),
"loosely related" (>= 0.25), "other action".
"""
from __future__ import annotations

import math

import numpy as np

from ... import rotations as rot
from ...clip import Clip
from ...motion.swing import features
from ...motion import posture_frames as frames
from .phase import window

SWING_FLOOR = 0.1                 # rad/s: slower joints count as still
RATIO_SCALE = math.log(1.5)
POSTURE_SCALE = math.radians(10.0)
LABELS = ((0.9, "same action"), (0.5, "related action"), (0.25, "loosely related"))


def signature(clip: Clip) -> dict[str, np.ndarray]:
    """Component values of the clip's signature: ``relation_sigma`` (J,) rad/s and
    ``relation_posture`` (J, 4) (a zero quaternion for the pelvis's ancestors: not posture),
    measured on the clip's middle :data:`.phase.PERIOD_WINDOW` frames."""
    clip = window(clip)
    theta = features(clip).theta
    sigma = np.sqrt(np.mean(theta ** 2, axis=0)) * clip.fps if len(theta) else np.zeros(clip.n_joints)
    pf = frames.posture_frames(clip)
    post = rot.mean_rotation(pf.q, axis=0)
    post[pf.above] = 0.0
    return {"relation_sigma": sigma, "relation_posture": post}


def distance(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
    """d between two signatures over the same joints (module docstring)."""
    sa, sb = a["relation_sigma"], b["relation_sigma"]
    moving = (sa >= SWING_FLOOR) | (sb >= SWING_FLOOR)
    swing = np.abs(np.log(np.maximum(sa, SWING_FLOOR) / np.maximum(sb, SWING_FLOOR)))[moving]
    pa, pb = a["relation_posture"], b["relation_posture"]
    ok = (np.linalg.norm(pa, axis=-1) > 0.5) & (np.linalg.norm(pb, axis=-1) > 0.5)
    ang = rot.angle_between(pa[ok], pb[ok])
    terms = [float(swing.mean()) / RATIO_SCALE if swing.size else 0.0,
             float(ang.mean()) / POSTURE_SCALE if ang.size else 0.0]
    return 0.5 * (terms[0] + terms[1])


def relation_of(d: float, d_half: float) -> float:
    """relation in [0, 1] from the distance (module docstring)."""
    if not math.isfinite(d):
        return 0.0
    return float(1.0 / (1.0 + (max(d, 0.0) / d_half) ** 4))


def label(relation: float) -> str:
    """A word for the relation, for messages."""
    return next((name for lo, name in LABELS if relation >= lo), "other action")
