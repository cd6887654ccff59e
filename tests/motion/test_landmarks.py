"""usdemo.motion.landmarks: pelvis, legs, feet and sides found by name and by structure; world
positions follow the USD skeleton placement."""
from __future__ import annotations

import math

import pytest

from usdemo.metrics import style
from usdemo.motion import landmarks

from biped_support import biped


def test_landmarks_found_by_name_and_structure():
    b = landmarks.body(biped())
    names = biped().joints
    assert names[b.pelvis] == "Hips" and names[b.head] == "Head"
    assert (names[b.hip_l], names[b.hip_r]) == ("UpperLeg_L", "UpperLeg_R")
    assert {names[f] for f in b.feet} == {"Foot_L", "Toes_L", "Foot_R", "Toes_R"}
    assert b.sided
    assert landmarks.side_of("LHipJoint") == "L" and landmarks.side_of("LowerBack") is None
    assert landmarks.side_of("RightFoot") == "R" and landmarks.side_of("mixamorig:LeftArm") == "L"


def test_unnamed_sides_take_the_facing_from_the_travel():
    c = biped(speed=1.0, lean_deg=10.0)
    renamed = c.replace(skeleton=c.skeleton.__class__(
        joints=tuple(f"j{i}" for i in range(c.n_joints)), parents=c.skeleton.parents,
        rest_translations=c.skeleton.rest_translations, rest_rotations=c.skeleton.rest_rotations))
    assert not landmarks.body(renamed).sided
    assert math.degrees(style.mean_trunk_lean(renamed)) == pytest.approx(10.0, abs=1e-6)


def test_world_positions_follow_the_usd_skeleton_placement():
    """A USD Skeleton under a transform (glTF rigs stood up by -90 deg about X) is measured as the stage shows it."""
    import numpy as np
    from usdemo import Clip, Skeleton
    from usdemo.motion.landmarks import world_m
    skel = Skeleton(("root", "tip"), [-1, 0], [[0, 0, 0], [0, 0, 1.0]], [[0, 0, 0, 1.0]] * 2)
    t = np.broadcast_to(skel.rest_translations, (3, 2, 3))
    q = np.tile([0, 0, 0, 1.0], (3, 2, 1))
    plain = Clip(skel, t, q, fps=24, meters_per_unit=1.0)
    # row-vector matrix: rotate -90 deg about X (z -> y), scale 2, move up by 5
    m = np.array([[2, 0, 0, 0], [0, 0, -2, 0], [0, 2, 0, 0], [0, 5, 0, 1.0]])
    placed = plain.replace(placement=m)
    np.testing.assert_allclose(world_m(plain)[0][0, 1], [0, 0, 1])
    np.testing.assert_allclose(world_m(placed)[0][0, 1], [0, 7, 0], atol=1e-12)
    np.testing.assert_allclose(world_m(placed)[0][0, 0], [0, 5, 0], atol=1e-12)
