"""The clip model: validation on construction, forward kinematics, resampling."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usdemo import Clip, Skeleton, UsdemoError
from usdemo import rotations as rot


def chain(n_frames=10, angle_speed=0.1):
    """A 3-joint chain along +Y; the root spins about Z by angle_speed rad per frame."""
    skel = Skeleton(("root", "mid", "tip"), np.array([-1, 0, 1]),
                    np.array([[0, 0, 0], [0, 2, 0], [0, 3, 0]], float), np.tile(rot.IDENTITY, (3, 1)))
    angles = np.arange(n_frames) * angle_speed
    q = np.tile(rot.IDENTITY, (n_frames, 3, 1))
    q[:, 0] = Rotation.from_euler("Z", angles[:, None]).as_quat()
    t = np.broadcast_to(skel.rest_translations, (n_frames, 3, 3)).copy()
    t[:, 0, 0] = np.arange(n_frames)  # root walks along x
    return Clip(skel, t, q, fps=30.0)


def test_forward_kinematics_matches_closed_form():
    clip = chain()
    pos, wq = clip.world()
    a = np.arange(10) * 0.1
    expected_tip = np.stack([np.arange(10) - 5 * np.sin(a), 5 * np.cos(a), np.zeros(10)], axis=1)
    np.testing.assert_allclose(pos[:, 2], expected_tip, atol=1e-12)
    np.testing.assert_allclose(rot.angle_between(wq[:, 2], wq[:, 0]), 0, atol=1e-7)


def test_resample_slerps_rotations_and_lerps_translations():
    clip = chain(n_frames=11)
    up = clip.resample(21)
    assert up.n_frames == 21
    # every second frame is an original frame
    np.testing.assert_allclose(up.rotations[::2], clip.rotations, atol=1e-12)
    angle = Rotation.from_quat(up.rotations[1, 0]).magnitude()
    assert angle == pytest.approx(0.05, abs=1e-9)  # halfway between 0 and 0.1 rad
    np.testing.assert_allclose(up.translations[1, 0, 0], 0.5)
    down = clip.resample(6)
    np.testing.assert_allclose(down.translations[:, 0, 0], np.arange(0, 11, 2))


@pytest.mark.parametrize("parents, msg", [([0, 0, 1], "ancestral"), ([-1, 2, 1], "ancestral"),
                                          ([-1, -5, 1], "ancestral")])
def test_skeleton_refuses_bad_parents(parents, msg):
    with pytest.raises(UsdemoError, match=msg):
        Skeleton(("a", "b", "c"), np.array(parents), np.zeros((3, 3)), np.tile(rot.IDENTITY, (3, 1)))


def test_skeleton_refuses_duplicates_and_bad_shapes():
    with pytest.raises(UsdemoError, match="duplicate"):
        Skeleton(("a", "a"), [-1, 0], np.zeros((2, 3)), np.tile(rot.IDENTITY, (2, 1)))
    with pytest.raises(UsdemoError, match="shape"):
        Skeleton(("a", "b"), [-1, 0], np.zeros((3, 3)), np.tile(rot.IDENTITY, (2, 1)))


def test_clip_refuses_non_unit_nonfinite_and_mismatched():
    clip = chain()
    q = np.array(clip.rotations)
    q[3, 1] = [0, 0, 0, 2]
    with pytest.raises(UsdemoError, match="unit quaternion"):
        clip.replace(rotations=q)
    t = np.array(clip.translations)
    t[2, 0, 1] = np.nan
    with pytest.raises(UsdemoError, match="non-finite"):
        clip.replace(translations=t)
    with pytest.raises(UsdemoError, match="shape"):
        clip.replace(rotations=q[:5])
    with pytest.raises(UsdemoError, match="fps"):
        clip.replace(fps=0)
    with pytest.raises(UsdemoError, match="up_axis"):
        clip.replace(up_axis="X")


@pytest.mark.parametrize("block", [1, 3, 2048])
def test_unit_check_names_the_first_bad_quaternion_in_any_block(block):
    from usdemo.clip import _check_unit
    q = np.tile(rot.IDENTITY, (40, 7, 1))
    q[2, 6] *= 1.0 + 2e-4 * (1 + 1e-9)  # just outside the tolerance
    q[31, 2] = [0.6, 0, 0, 0.9]  # norm 1.08: a later one
    with pytest.raises(UsdemoError, match=r"index \(2, 6\) .*norm 1.0002"):
        _check_unit(q, "rotations", block=block)
    q[2, 6] = [0, 0, 1e-5, 1.0 - 9e-5]  # inside it (norm 1 - 9e-5): passes
    with pytest.raises(UsdemoError, match=r"index \(31, 2\)"):
        _check_unit(q, "rotations", block=block)
    q[31, 2] = rot.IDENTITY
    _check_unit(q, "rotations", block=block)


def test_clip_arrays_are_read_only():
    clip = chain()
    with pytest.raises(ValueError):
        clip.rotations[0, 0, 0] = 1.0


def test_with_joints_keeps_ancestry():
    clip = chain()
    sub = clip.with_joints(["root", "mid"])
    assert sub.joints == ("root", "mid")
    with pytest.raises(UsdemoError, match="without its parent"):
        clip.with_joints(["root", "tip"])


def test_paths_follow_hierarchy():
    assert chain().skeleton.paths() == ("root", "root/mid", "root/mid/tip")


BRANCHING = np.array([-1, 0, 1, 1, 0, 4, 2])


def _branching_clip(frames: int, seed: int) -> Clip:
    """A 7-joint tree with random translations, rotations and scales at every frame."""
    rng = np.random.default_rng(seed)
    n = len(BRANCHING)
    t = rng.normal(size=(frames, n, 3))
    q = Rotation.random(frames * n, random_state=seed + 1).as_quat().reshape(frames, n, 4)
    s = rng.uniform(0.5, 2.0, size=(frames, n, 3))
    return Clip(Skeleton(tuple("abcdefg"), BRANCHING, t[0], q[0]), t, q, fps=24, scales=s)


def test_forward_kinematics_of_a_branching_tree_matches_per_frame_composition():
    clip = _branching_clip(5, 3)
    parents, f = BRANCHING, clip.n_frames
    t, q, s = clip.translations, clip.rotations, clip.scales
    pos, wq = clip.world()
    for frame in range(f):
        world = []
        for j, p in enumerate(parents):
            local = Rotation.from_quat(q[frame, j])
            if p < 0:
                world.append((t[frame, j], local))
                continue
            ppos, prot = world[p]
            world.append((ppos + prot.apply(t[frame, j] * s[frame, p]), prot * local))
        np.testing.assert_allclose(pos[frame], [w[0] for w in world], atol=1e-12)
        np.testing.assert_allclose(rot.angle_between(wq[frame], np.array([w[1].as_quat() for w in world])),
                                   0, atol=1e-6)


@pytest.mark.parametrize("threads", ["2", "3"])
def test_forward_kinematics_in_frame_spans_equals_one_span(monkeypatch, threads):
    from usdemo import parallel
    f = 50
    clip = _branching_clip(f, 5)
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "1")
    pos_one, wq_one = clip.world()
    monkeypatch.setattr(parallel, "MIN_FRAMES", 1)
    monkeypatch.setenv(parallel.THREADS_VARIABLE, threads)
    assert len(parallel.spans(f)) == int(threads)
    pos_many, wq_many = clip.world()
    np.testing.assert_array_equal(pos_many, pos_one)
    np.testing.assert_array_equal(wq_many, wq_one)
