"""Quaternion helpers: conventions, continuity, slerp, means."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from usdemo import rotations as rot


def test_bvh_euler_order_is_intrinsic():
    # BVH "Zrotation Xrotation Yrotation" = Rz * Rx * Ry applied to column vectors
    z, x, y = 30.0, 20.0, 10.0
    q = rot.from_euler("ZXY", np.array([z, x, y]))
    m = (Rotation.from_euler("z", z, degrees=True) * Rotation.from_euler("x", x, degrees=True)
         * Rotation.from_euler("y", y, degrees=True)).as_matrix()
    np.testing.assert_allclose(rot.to_matrix(q), m, atol=1e-12)
    np.testing.assert_allclose(rot.to_euler("ZXY", q), [z, x, y], atol=1e-9)


def test_make_continuous_removes_sign_flips_without_forcing_w():
    rng = np.random.default_rng(0)
    base = Rotation.from_rotvec(np.linspace(0, 3, 50)[:, None] * [0, 0, 1]).as_quat()
    flips = rng.choice([-1.0, 1.0], size=50)
    flips[0] = -1.0
    q = rot.make_continuous(base * flips[:, None])
    assert np.all(np.sum(q[1:] * q[:-1], axis=-1) > 0)
    np.testing.assert_allclose(q[0], -base[0])  # first frame keeps its (negative-w) sign
    np.testing.assert_allclose(rot.angle_between(q, base), 0, atol=1e-7)


def test_slerp_midpoint_and_endpoints():
    q0 = Rotation.from_rotvec([0, 0, 0.2]).as_quat()
    q1 = -Rotation.from_rotvec([0, 0, 1.0]).as_quat()  # opposite sign: short way still taken
    t = np.array([0.0, 0.5, 1.0])
    out = rot.slerp(q0, q1, t)
    np.testing.assert_allclose(Rotation.from_quat(out).magnitude(), [0.2, 0.6, 1.0], atol=1e-12)


def test_compose_inverse_rotate():
    a = Rotation.random(5, random_state=1).as_quat()
    b = Rotation.random(5, random_state=2).as_quat()
    ab = rot.compose(a, b)
    np.testing.assert_allclose(rot.angle_between(rot.compose(rot.inverse(a), ab), b), 0, atol=1e-6)
    v = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(rot.rotate(ab, v), Rotation.from_quat(a).apply(Rotation.from_quat(b).apply(v)))


def test_mean_rotation_is_sign_robust():
    q = Rotation.from_rotvec(np.array([[0, 0, 0.1], [0, 0, 0.3]])).as_quat()
    q[1] *= -1
    m = rot.mean_rotation(q)
    assert abs(Rotation.from_quat(m).magnitude() - 0.2) < 1e-6


def test_sin_cos_from_one_tangent_matches_numpy():
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.uniform(-4 * np.pi, 4 * np.pi, 200_000), rng.uniform(-1e4, 1e4, 20_000),
                        np.pi * np.arange(-9, 10, 2.0), np.pi * np.arange(-8, 9, 2.0),
                        [0.0, -0.0, 1e-300, -1e-300, np.pi / 2, -np.pi / 2]])
    s, c = rot.sin_cos(x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=1e-15)
    assert np.all(np.abs(s * s + c * c - 1.0) < 1e-15)
    with np.errstate(invalid="ignore"):
        s, c = rot.sin_cos(np.array([np.nan, np.inf]))
    assert np.all(np.isnan(s)) and np.all(np.isnan(c))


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
