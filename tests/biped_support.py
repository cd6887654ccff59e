"""A synthetic biped with known landmarks, lean, swing and travel, for the metrics and motion tests."""
from __future__ import annotations

import math

import numpy as np

from usdemo import rotations as rot
from usdemo.clip import Clip, Skeleton


# name, parent, offset (metres, Y up, facing +Z: left is +X)
BIPED = [
    ("Hips", -1, (0.0, 0.0, 0.0)),
    ("Spine", 0, (0.0, 0.2, 0.0)),
    ("Neck", 1, (0.0, 0.3, 0.0)),
    ("Head", 2, (0.0, 0.15, 0.0)),
    ("UpperArm_L", 1, (0.2, 0.25, 0.0)),
    ("LowerArm_L", 4, (0.0, -0.3, 0.0)),
    ("UpperArm_R", 1, (-0.2, 0.25, 0.0)),
    ("LowerArm_R", 6, (0.0, -0.3, 0.0)),
    ("UpperLeg_L", 0, (0.1, 0.0, 0.0)),
    ("LowerLeg_L", 8, (0.0, -0.45, 0.0)),
    ("Foot_L", 9, (0.0, -0.4, 0.0)),
    ("Toes_L", 10, (0.0, -0.05, 0.12)),
    ("UpperLeg_R", 0, (-0.1, 0.0, 0.0)),
    ("LowerLeg_R", 12, (0.0, -0.45, 0.0)),
    ("Foot_R", 13, (0.0, -0.4, 0.0)),
    ("Toes_R", 14, (0.0, -0.05, 0.12)),
]


HIP_HEIGHT = 0.9


def about(angle, axis):
    """Quaternions (..., 4) of rotations by ``angle`` (..., radians) about coordinate axis ``axis``."""
    q = np.zeros(np.shape(angle) + (4,))
    q[..., axis] = np.sin(np.asarray(angle) / 2)
    q[..., 3] = np.cos(np.asarray(angle) / 2)
    return q


def biped(n=90, fps=30.0, swing_deg=25.0, period=1.0, lean_deg=0.0, speed=0.0, scale=1.0,
          mpu=1.0, yaw_deg=0.0, phase=0.0) -> Clip:
    """A stick biped swinging legs and arms about X with ``period`` seconds per cycle.

    ``scale`` scales every bone (and the hip height) in metres; ``mpu`` is the clip unit in metres;
    ``speed`` m/s moves the hips along the facing; ``yaw_deg`` turns the whole clip about Y.
    """
    names = [b[0] for b in BIPED]
    parents = np.array([b[1] for b in BIPED])
    off = np.array([b[2] for b in BIPED]) * scale / mpu
    J = len(BIPED)
    t = np.arange(n) / fps
    ph = 2 * np.pi * t / period + phase
    ang = np.zeros((n, J))
    a = math.radians(swing_deg)
    ang[:, 8] = a * np.sin(ph)
    ang[:, 12] = -a * np.sin(ph)
    ang[:, 9] = -0.5 * a * (1 - np.cos(ph))
    ang[:, 13] = -0.5 * a * (1 + np.cos(ph))
    ang[:, 4] = -0.8 * a * np.sin(ph)
    ang[:, 6] = 0.8 * a * np.sin(ph)
    ang[:, 0] = math.radians(lean_deg)  # the whole body tilts forward about the hips
    q = about(ang, 0)
    yaw = about(np.full(n, math.radians(yaw_deg)), 1)
    q[:, 0] = rot.compose(yaw, q[:, 0])
    q = rot.make_continuous(q, axis=0)
    tr = np.broadcast_to(off, (n, J, 3)).copy()
    fwd = rot.rotate(yaw[0], np.array([0.0, 0.0, 1.0]))
    tr[:, 0] = (np.array([0.0, HIP_HEIGHT * scale, 0.0]) + np.outer(speed * t, fwd)) / mpu
    skel = Skeleton(joints=tuple(names), parents=parents, rest_translations=off,
                    rest_rotations=np.tile(rot.IDENTITY, (J, 1)))
    return Clip(skeleton=skel, translations=tr, rotations=q, fps=fps, meters_per_unit=mpu)


def z_up(clip: Clip) -> Clip:
    """The same motion in a Z-up frame (Y -> Z, Z -> -Y: a quarter turn about X)."""
    r = about(np.array(math.pi / 2), 0)
    q = np.array(clip.rotations)
    t = np.array(clip.translations)
    q[:, 0] = rot.compose(r, q[:, 0])
    t[:, 0] = rot.rotate(r, t[:, 0])
    return clip.replace(rotations=q, translations=t, up_axis="Z")
