"""usdemo.rotations._kernels: the component-major kernels agree with scipy and with the
interleaved (..., 4) functions; the blocked prefix product equals the sequential one."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usdemo import rotations as rot
from usdemo.rotations import _kernels as qk

from quat_support import random_quats


def test_gather_and_scatter_are_transposes_of_chosen_joints():
    x = np.arange(7 * 5 * 4, dtype=float).reshape(7, 5, 4)
    joints = np.array([4, 1, 2])
    g = qk.gather(x, joints, block=3)
    assert g.shape == (4, 7, 3) and g.flags.c_contiguous
    np.testing.assert_array_equal(g, np.moveaxis(x[:, joints], -1, 0))
    back = np.zeros_like(x)
    qk.scatter(back, joints, g, block=2)
    np.testing.assert_array_equal(back[:, joints], x[:, joints])
    assert not back[:, [0, 3]].any()
    strided = np.zeros((5, 7, 4)).transpose(1, 0, 2)  # not C-contiguous: joints written directly
    qk.scatter(strided, joints, g)
    np.testing.assert_array_equal(strided[:, joints], x[:, joints])
    assert not strided[:, [0, 3]].any()


def test_compose_and_rotate_match_scipy():
    a, b = random_quats(30, 2, 1), random_quats(30, 2, 2)
    v = np.random.default_rng(0).normal(size=(30, 2, 3))
    want = (Rotation.from_quat(a.reshape(-1, 4)) * Rotation.from_quat(b.reshape(-1, 4))).as_quat()
    got = np.moveaxis(qk.compose(qk.gather(a), qk.gather(b)), 0, -1).reshape(-1, 4)
    assert np.all(rot.angle_between(got, want) < 1e-7)
    np.testing.assert_allclose(rot.compose_unit(a, b).reshape(-1, 4), got, atol=1e-15)
    turned = Rotation.from_quat(a.reshape(-1, 4)).apply(v.reshape(-1, 3)).reshape(30, 2, 3)
    np.testing.assert_allclose(np.moveaxis(qk.rotate(qk.gather(a), qk.gather(v)), 0, -1), turned, atol=1e-12)
    np.testing.assert_allclose(rot.rotate(a, v), turned, atol=1e-12)


def test_normalize_in_place_and_zero_is_identity():
    q = np.array([[0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]]).T.copy()  # (4, 3)
    out = qk.normalize(q, out=q)
    assert out is q
    np.testing.assert_allclose(q.T, [[0, 0, 0, 1], [0, 0, 0, 1], [0.5, 0.5, 0.5, 0.5]])
    np.testing.assert_array_equal(rot.normalize(np.zeros(4)), rot.IDENTITY)  # the interleaved wrapper


def test_slerp_and_continuity_match_the_interleaved_functions():
    a, b = random_quats(50, 3, 3), random_quats(50, 3, 4)
    t = np.random.default_rng(1).uniform(size=(50, 3))
    got = np.moveaxis(qk.slerp(qk.gather(a), qk.gather(-b), t), 0, -1)
    np.testing.assert_allclose(got, rot.slerp_unit(a, -b, t), atol=1e-15)
    seq = random_quats(40, 2, 5)
    seq[::3] *= -1.0  # sign flips to undo
    c = qk.gather(seq)
    assert qk.make_continuous(c) is c
    np.testing.assert_allclose(np.moveaxis(c, 0, -1), rot.make_continuous(seq), atol=0)
    assert np.all(np.sum(c[:, 1:] * c[:, :-1], axis=0) >= 0)


def test_from_axis_angle_is_the_rotation_vector():
    axis = np.random.default_rng(2).normal(size=(20, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.linspace(-3, 3, 20)
    got = qk.from_axis_angle(axis.T, angle).T
    assert np.all(rot.angle_between(got, Rotation.from_rotvec(axis * angle[:, None]).as_quat()) < 1e-7)


@pytest.mark.parametrize("n", [1, 2, 37])
def test_left_cumprod_may_write_over_its_right_factor(n):
    q, right = qk.gather(random_quats(n, 2, 6)), qk.gather(random_quats(n, 2, 7))
    want = qk.left_cumprod(q, right.copy())
    got = qk.left_cumprod(q, right, block=4, out=right)
    assert got is right
    np.testing.assert_allclose(got, want, atol=1e-15)


def test_slerp_weights_are_the_sine_ratios():
    omega = np.concatenate([np.geomspace(2e-6, 1.5707, 300), [0.0, 1e-9]])
    t = np.random.default_rng(3).uniform(size=omega.shape)
    dot = np.cos(omega)
    w0, w1 = qk.slerp_weights(dot, t)
    big = omega > 1e-6
    np.testing.assert_allclose(w1[big], np.sin(t * omega)[big] / np.sin(omega[big]), rtol=0, atol=2e-15)
    np.testing.assert_allclose(w0[big], np.sin((1 - t) * omega)[big] / np.sin(omega[big]), rtol=0, atol=2e-15)
    np.testing.assert_allclose(w0[~big], 1 - t[~big])
    np.testing.assert_allclose(w1[~big], t[~big])
    n0, n1 = qk.slerp_weights(-dot, t)  # the short way: the same weights, w1 negated
    np.testing.assert_array_equal(n0, w0)
    np.testing.assert_array_equal(n1, -w1)


def test_scalar_slerp_and_broadcast_axis_angle():
    q1 = np.array([0.0, 0.0, np.sin(0.3), np.cos(0.3)])
    half = rot.slerp(rot.IDENTITY, q1, 0.5)  # 0-d weights
    np.testing.assert_allclose(half, [0, 0, np.sin(0.15), np.cos(0.15)], atol=1e-15)
    np.testing.assert_allclose(rot.slerp_unit(rot.IDENTITY, q1, 0.5), half, atol=1e-15)
    angles = np.array([0.1, 0.2, 0.3])  # one axis, several angles: the angles lead
    want = Rotation.from_rotvec(np.outer(angles, [0, 0, 1.0])).as_quat()
    np.testing.assert_allclose(rot.from_axis_angle(np.array([0, 0, 1.0]), angles), want, atol=1e-15)
    np.testing.assert_allclose(qk.from_axis_angle(np.array([0, 0, 1.0]), angles).T, want, atol=1e-15)


def test_gather_of_a_non_contiguous_array_is_the_same():
    x = np.asfortranarray(np.arange(9 * 6 * 4, dtype=float).reshape(9, 6, 4))
    joints = np.array([5, 0, 3])
    np.testing.assert_array_equal(qk.gather(x, joints, block=4), qk.gather(np.ascontiguousarray(x), joints))
    np.testing.assert_array_equal(qk.gather(x), np.moveaxis(x, -1, 0))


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
