"""usdemo.motion.directions: each joint's joint-vector direction, the world-oriented joints."""
from __future__ import annotations

import numpy as np

from usdemo.motion import directions

from clip_support import branchy, clip_of_rotvecs


def test_bone_directions_follow_the_documented_rules():
    joints, parents, offsets = branchy()
    clip = clip_of_rotvecs(joints, parents, offsets, np.zeros((3, len(joints), 3)))
    d, how = directions.bone_directions(clip)
    assert how == ["children", "children", "children", "children", "own-bone", "x-axis", "own-bone",
                   "children", "own-bone"]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    # chest: mean of neck (up) and shoulder (up-right) directions, between the two
    neck, shoulder = np.array([0, 1.0, 0]), np.array([12, 6, 0]) / np.hypot(12, 6)
    m = (neck + shoulder) / np.linalg.norm(neck + shoulder)
    np.testing.assert_allclose(d[2], m)
    # hips: spine up + leg down-right; head: its own bone continued (up); knee: down
    np.testing.assert_allclose(d[4], [0, 1, 0])
    np.testing.assert_allclose(d[8], [0, -1, 0])


def test_bone_directions_with_opposite_children_take_the_largest_subtree():
    joints = ["root", "a", "a2", "b"]
    parents = [-1, 0, 1, 0]
    offsets = [[0, 0, 0], [5, 0, 0], [5, 0, 0], [-5, 0, 0]]
    clip = clip_of_rotvecs(joints, parents, offsets, np.zeros((3, 4, 3)))
    d, how = directions.bone_directions(clip)
    assert how[0] == "largest-subtree"
    np.testing.assert_allclose(d[0], [1, 0, 0])


def test_world_oriented_joints_are_roots_and_children_of_static_roots():
    joints = ["top", "hips", "spine"]
    rv = np.zeros((4, 3, 3))
    rv[:, 1, 1] = np.linspace(0, 1, 4)  # hips turns, top never moves
    clip = clip_of_rotvecs(joints, [-1, 0, 1], [[0, 0, 0], [0, 90, 0], [0, 10, 0]], rv)
    mask, up = directions.world_oriented(clip)
    assert mask.tolist() == [True, True, False]
    np.testing.assert_allclose(up[1], [0, 1, 0])
