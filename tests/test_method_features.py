"""The method's building blocks: joint-vector choice, eq. (1)-(2), axis coordinates, the
guards of eq. (3)-(5), the quaternion scan and the retiming of eq. (9)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usdemo.rotations import _kernels as qk
from usdemo import rotations as rot
from usdemo.clip import Clip, Skeleton
from usdemo import clip_ops
from usdemo.estimators.variance_bbox import axes as axes_of
from usdemo.estimators.variance_bbox import component
from usdemo.motion import directions, swing


def _clip(joints, parents, offsets, rotvecs, fps=30.0, root_t=None):
    f, j = rotvecs.shape[:2]
    q = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_quat().reshape(f, j, 4)
    t = np.broadcast_to(np.asarray(offsets, float), (f, j, 3)).copy()
    if root_t is not None:
        t[:, 0] = root_t
    sk = Skeleton(tuple(joints), np.array(parents), np.asarray(offsets, float), np.tile([0, 0, 0, 1.0], (j, 1)))
    return Clip(sk, t, rot.make_continuous(q), fps)


def _branchy():
    # hips -> spine -> chest -> (neck -> head -> head_end(0 0 0), shoulder); hips -> leg -> knee
    joints = ["hips", "spine", "chest", "neck", "head", "head_end", "shoulder", "leg", "knee"]
    parents = [-1, 0, 1, 2, 3, 4, 2, 0, 7]
    offsets = [[0, 90, 0], [0, 10, 0], [0, 10, 0], [0, 10, 0], [0, 8, 0], [0, 0, 0], [12, 6, 0],
               [8, -5, 0], [0, -40, 0]]
    return joints, parents, offsets


def test_bone_directions_follow_the_documented_rules():
    joints, parents, offsets = _branchy()
    clip = _clip(joints, parents, offsets, np.zeros((3, len(joints), 3)))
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
    clip = _clip(joints, parents, offsets, np.zeros((3, 4, 3)))
    d, how = directions.bone_directions(clip)
    assert how[0] == "largest-subtree"
    np.testing.assert_allclose(d[0], [1, 0, 0])


def test_world_oriented_joints_are_roots_and_children_of_static_roots():
    joints = ["top", "hips", "spine"]
    rv = np.zeros((4, 3, 3))
    rv[:, 1, 1] = np.linspace(0, 1, 4)  # hips turns, top never moves
    clip = _clip(joints, [-1, 0, 1], [[0, 0, 0], [0, 90, 0], [0, 10, 0]], rv)
    mask, up = directions.world_oriented(clip)
    assert mask.tolist() == [True, True, False]
    np.testing.assert_allclose(up[1], [0, 1, 0])


def test_features_of_a_hinge_are_the_angle_steps_about_the_hinge_axis():
    # one joint swinging about Z with angle a(f): v = R d with d = -Y, so theta = |a(f+1)-a(f)|
    a = 0.6 * np.sin(np.linspace(0, 4 * np.pi, 50))
    rv = np.zeros((50, 2, 3))
    rv[:, 1, 2] = a
    clip = _clip(["root", "leg"], [-1, 0], [[0, 0, 0], [0, -40, 0]], rv)
    f = swing.features(clip)
    np.testing.assert_allclose(f.theta[:, 1], np.abs(np.diff(a)), atol=1e-12)
    ok = f.defined[:, 1]
    # axis = v_f x v_f+1 = sign(da) * Z
    assert f.axis.shape == (3, 49, 2) and f.v.shape == (3, 50, 2)  # component-major
    np.testing.assert_allclose(f.axis[:, ok, 1].T, np.sign(np.diff(a))[ok, None] * np.array([0, 0, 1.0]), atol=1e-9)
    assert not f.defined[:, 0].any() and np.all(f.axis[:, :, 0] == 0)  # the static root: masked, no NaN


def test_small_angles_keep_their_precision():
    v = np.array([[[0.0, 1.0, 0.0]], [[0.0, math.cos(1e-9), math.sin(1e-9)]]])
    theta, axis, defined = swing.features_of_vectors(v)
    assert theta[0, 0] == pytest.approx(1e-9, rel=1e-6)
    assert defined[0, 0]
    np.testing.assert_allclose(axis[0, 0], [1, 0, 0])


def test_folding_puts_a_back_and_forth_swing_in_one_hemisphere():
    axes = np.array([[[0, 0, 1.0]], [[0, 0, -1.0]], [[0.1, 0, 0.995]], [[-0.1, 0, -0.995]]])
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    v = np.tile(np.array([[0.0, 1.0, 0.0]]), (5, 1, 1))
    axes, v = qk.gather(axes), qk.gather(v)  # (3, frames, joints)
    frames = axes_of.axis_frames(v, axes, np.ones((4, 1), bool))
    np.testing.assert_allclose(frames[0, 2], [0, 1, 0])  # pole = the bone
    sign, lat, lon = axes_of.lat_lon(axes, frames)
    assert set(sign[:, 0].tolist()) == {1.0, -1.0}
    assert np.all(np.abs(lon) <= np.pi / 2 + 1e-12)
    # an axis and its negative get the same coordinates once folded
    assert lon[0, 0] == pytest.approx(lon[1, 0]) and lon[2, 0] == pytest.approx(lon[3, 0])
    back = axes_of.from_lat_lon(lat, lon, frames)
    np.testing.assert_allclose(back, sign * axes, atol=1e-12)


def test_guarded_ratio_floors_clamps_and_reports():
    fb: list = []
    r = component.guarded_ratio(np.array([2.0, 0.0, 1.0, 100.0]), np.array([1.0, 0.0, 0.001, 1.0]),
                                0.01, 4.0, ("a", "b", "c", "d"), "alpha", "speed", fb)
    assert r[0] == 2.0 and r[1] == 1.0 and r[3] == 4.0
    assert r[2] == 4.0  # 1 / floor 0.01 = 100, clamped
    assert [f["joint"] for f in fb] == ["b", "c", "c", "d"]
    assert all(set(f) == {"joint", "quantity", "reason"} for f in fb)


def test_remove_heading_keeps_only_the_tilt():
    yaw = Rotation.from_euler("y", 70, degrees=True)
    tilt = Rotation.from_euler("x", 15, degrees=True)
    q = (tilt * yaw).as_quat()
    out = component.remove_heading(q[None], np.array([[0, 1.0, 0]]))
    assert rot.angle_between(out[0], tilt.as_quat()) < 1e-9


def test_left_cumprod_equals_the_sequential_product():
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 64, 300):
        q = Rotation.random(n * 2, random_state=rng.integers(1 << 30)).as_quat().reshape(n, 2, 4)
        ref = np.empty_like(q)
        ref[0] = q[0]
        for i in range(1, n):
            ref[i] = (Rotation.from_quat(q[i]) * Rotation.from_quat(ref[i - 1])).as_quat()
        scan = np.moveaxis(qk.left_cumprod(qk.gather(q)), 0, -1)  # component-major in and out
        assert np.all(rot.angle_between(scan, ref) < 1e-7)
        right = Rotation.random(n * 2, random_state=5).as_quat().reshape(n, 2, 4)
        want = rot.compose_unit(ref, right)
        for block in (1, 5, 1024):  # the join runs in blocks of output frames: any size is exact
            got = np.moveaxis(qk.left_cumprod(qk.gather(q), qk.gather(right), block=block), 0, -1)
            assert np.all(rot.angle_between(got, want) < 1e-7)
            np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-12)


def test_twist_half_angles_are_those_of_the_composed_twist():
    """atan2(vec(R) . d, w(R)) of R = T_f^-1 T_f+1 is the half angle of W_f = T_f^-1 S_f^-1 T_f+1
    (S_f the shortest swing from v_f to v_f+1), including zero-angle and half-turn swings."""
    from usdemo.estimators.variance_bbox import synthesis
    rng = np.random.default_rng(8)
    n, k = 400, 3
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    t = rot.make_continuous(Rotation.random(n * k, random_state=9).as_quat().reshape(n, k, 4))
    t[10:20] = t[9]  # no motion: no swing, no twist
    half_turn = Rotation.from_rotvec(np.pi * axes_of._perpendicular(d)).as_quat()
    t[31] = rot.compose_unit(t[30], half_turn)  # a half-turn swing between frames 30 and 31
    v = swing.joint_vectors(t, d)
    theta, axis, defined = swing.features_of_vectors(v)
    s_inv = rot.from_axis_angle(axis, -np.where(defined, theta, 0.0))
    w = rot.compose_unit(rot.inverse(t[:-1]), rot.compose_unit(s_inv, t[1:]))
    want = np.arctan2(np.einsum("...i,...i->...", w[..., :3], d), w[..., 3])
    tc = qk.gather(t)
    got = synthesis.twist_half_angles(tc[:, :-1], tc[:, 1:], d.T[:, None])
    np.testing.assert_allclose(got[defined], want[defined], atol=1e-9)
    np.testing.assert_allclose(got[10:19], 0.0, atol=1e-12)
    assert not defined[30].all()  # the half turn: no axis, the step is left as it is
    # where the swing is defined, W_f keeps d fixed: it is a twist
    kept = rot.rotate(w, d[None])
    np.testing.assert_allclose(kept[defined], np.broadcast_to(d, kept.shape)[defined], atol=1e-9)


@pytest.mark.parametrize("block", [3, 7, 2048])
def test_box_only_measure_equals_the_full_one(monkeypatch, block):
    """The box over sin(lat)/tan(lon) (estimate) is the box over lat/lon (apply), and blocks of
    frames of any size give the same features."""
    rng = np.random.default_rng(2)
    f, j = 120, 4
    rv = np.cumsum(rng.normal(scale=0.05, size=(f, j, 3)), axis=0)
    rv[:, 3] = 0.0  # a joint that never moves: no box
    clip = _clip(["a", "b", "c", "d"], [-1, 0, 1, 2], [[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]], rv)
    full = component.measure(clip, axis_min_ratio=0.1, box_trim=0.0)
    monkeypatch.setattr(qk, "BLOCK", block)
    monkeypatch.setattr(qk.blocks, "__defaults__", (block,))
    box_only = component.measure(clip, axis_min_ratio=0.1, box_trim=0.0, coordinates=False)
    assert box_only.lat is None and box_only.sign is None
    np.testing.assert_allclose(box_only.box, full.box, atol=1e-12)
    np.testing.assert_array_equal(box_only.count, full.count)
    assert full.count[3] == 0 and np.all(full.box[3] == 0)
    again = component.measure(clip, axis_min_ratio=0.1, box_trim=0.0)
    np.testing.assert_allclose(again.lat, full.lat, atol=1e-14)
    np.testing.assert_allclose(again.feats.axis, full.feats.axis, atol=1e-14)


def test_numpy_slerp_matches_scipy_and_extrapolates():
    # rot.slerp is the method's numpy kernel (retiming, q^s of the posture offset for s > 1)
    a = Rotation.random(200, random_state=1)
    b = Rotation.random(200, random_state=2)
    t = np.linspace(-0.5, 2.5, 200)
    ref = (a * Rotation.from_rotvec((a.inv() * b).as_rotvec() * t[:, None])).as_quat()
    out = rot.slerp(a.as_quat(), -b.as_quat(), t)  # either sign of q1: the short way
    assert np.all(rot.angle_between(out, ref) < 1e-7)
    assert np.all(np.sum(out * a.as_quat(), axis=-1) >= 0)  # q0's hemisphere
    same = rot.slerp(a.as_quat(), a.as_quat(), t)
    assert np.all(np.isfinite(same)) and np.all(rot.angle_between(same, a.as_quat()) < 1e-7)


def test_output_frames_is_eq9_with_intensity():
    assert clip_ops.output_frames(80, 1.5, 1.0) == 120
    assert clip_ops.output_frames(80, 1.5, 0.0) == 80
    assert clip_ops.output_frames(80, 1.5, 0.5) == round(80 * math.sqrt(1.5))


def test_retime_keeps_constant_translations_bit_for_bit():
    joints, parents, offsets = _branchy()
    offsets = np.array(offsets, float) * 1.1234567
    rng = np.random.default_rng(0)
    clip = _clip(joints, parents, offsets, rng.normal(scale=0.2, size=(40, len(joints), 3)),
                 root_t=np.stack([np.linspace(0, 100, 40), np.full(40, 90.0), np.zeros(40)], 1))
    out = clip_ops.retime(clip, 57)
    assert out.n_frames == 57 and out.fps == clip.fps
    assert np.array_equal(out.translations[:, 1:], np.broadcast_to(clip.translations[0, 1:], (57, 8, 3)))
    np.testing.assert_allclose(out.translations[[0, -1], 0], clip.translations[[0, -1], 0])
    assert np.all(rot.angle_between(out.rotations[[0, -1]], clip.rotations[[0, -1]]) < 1e-7)


def test_each_joint_is_rebuilt_alone_whatever_its_group_holds():
    """A group mixing joints whose axes are scaled (beta, gamma != 1) with joints whose are not
    gives each joint what it gets when rebuilt alone (per joint, eq. 6-8 and the rebuild)."""
    from usdemo import samples
    from usdemo.estimators.variance_bbox import synthesis
    run = samples.neutral_run()
    idx = np.arange(1, 9)
    a = np.linspace(0.8, 1.3, len(idx))
    b = np.where(idx % 2 == 0, 1.0, 1.25)  # odd joints: axes scaled; even: not
    c = np.where(idx % 2 == 0, 1.0, 0.8)
    offset = np.tile(rot.IDENTITY, (len(idx), 1))
    kw = dict(axis_min_ratio=0.1, box_trim=0.0, drift_window=0.0, n_out=run.n_frames + 7)
    together = synthesis.modified_rotations(run, idx, a, b, c, offset, **kw)
    for k, j in enumerate(idx):
        alone = synthesis.modified_rotations(run, idx[k:k + 1], a[k:k + 1], b[k:k + 1], c[k:k + 1],
                                             offset[k:k + 1], **kw)
        np.testing.assert_allclose(together[:, j], alone[:, j], atol=1e-14)
    assert not np.allclose(together[:, 1:9], clip_ops.resample_rotations(
        run.rotations, clip_ops.sample_points(run.n_frames, run.n_frames + 7))[:, 1:9], atol=1e-3)
