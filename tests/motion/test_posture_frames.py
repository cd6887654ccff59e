"""usdemo.motion.posture_frames: joint-local rotations, the pelvis heading-free."""
from __future__ import annotations

import math

import numpy as np

from usdemo import api
from usdemo import rotations as rot
from usdemo.motion import posture_frames as frames
from usdemo.estimators.posture_amplitude import plugin as pa

from posture_support import max_angle


def test_pelvis_posture_ignores_the_direction_of_travel(clips):
    """The same walk turned 90 degrees about the up axis has no posture change."""
    b = clips[0]
    yaw = rot.from_euler("XYZ", [0.0, 90.0, 0.0])
    turned = b.replace(rotations=rot.make_continuous(
        np.concatenate([rot.compose_unit(yaw, b.rotations[:, :1]), b.rotations[:, 1:]], axis=1)),
        translations=np.concatenate([rot.rotate(yaw, b.translations[:, :1]), b.translations[:, 1:]], axis=1))
    c = api.extract(b, turned, estimator=pa.NAME)
    pelvis = frames.posture_frames(b).pelvis
    assert math.degrees(rot.angle_between(c.value("offset")[pelvis], np.array([0, 0, 0, 1.0]))) < 0.5


def test_frames_round_trip(clips):
    t = clips[2]
    pf = frames.posture_frames(t)
    back = frames.to_local(pf, pf.q)
    assert max_angle(back, t.rotations) < 1e-6  # arccos resolution near 0
