"""Metrics on synthetic clips with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usdemo import rotations as rot
from usdemo.metrics import alignment, distance, plausibility, style, timing  # noqa: F401
from usdemo.motion import heading, landmarks

from biped_support import BIPED, biped, z_up


def test_clip_against_itself_is_zero_everywhere():
    c = biped(lean_deg=7.0, speed=1.2)
    d = distance.style_distance(c, c)
    assert d.d == 0.0 and all(v == 0.0 for v in d.as_dict().values())
    assert np.nanmax(style.posture_distance(c, c)) < 1e-6
    al = alignment.align(c, c)
    assert al.position_error < 1e-9 and al.rotation_error < 1e-6
    assert np.array_equal(al.path[:, 0], al.path[:, 1])
    assert distance.gap_closed(distance.style_distance(c, c).d, 1.0) == 1.0


def test_known_lean_gives_that_angle():
    for lean in (0.0, 12.0, -8.0):
        got = math.degrees(style.mean_trunk_lean(biped(lean_deg=lean)))
        assert got == pytest.approx(lean, abs=1e-6)
    # independent of the facing direction, the unit and the up axis's horizontal frame
    got = math.degrees(style.mean_trunk_lean(biped(lean_deg=10.0, yaw_deg=130.0, mpu=0.01)))
    assert got == pytest.approx(10.0, abs=1e-6)


def test_known_foot_slide_gives_that_speed():
    still = biped(swing_deg=0.0, speed=0.0)
    assert plausibility.foot_skating(still) == pytest.approx(0.0, abs=1e-9)
    slide = biped(swing_deg=0.0, speed=0.75, mpu=0.01)  # centimetres: the answer is still m/s
    assert plausibility.foot_skating(slide) == pytest.approx(0.75, rel=1e-6)


def test_ground_penetration_depth():
    c = biped(swing_deg=0.0)
    tr = np.array(c.translations)
    tr[:, 0, 1] -= 0.04  # the hips (and so the whole body) 4 cm lower
    sunk = c.replace(translations=tr)
    mean, worst = plausibility.ground_penetration(sunk)
    assert mean == pytest.approx(0.04, abs=1e-9) and worst == pytest.approx(0.04, abs=1e-9)
    assert plausibility.ground_penetration(c) == pytest.approx((0.0, 0.0), abs=1e-12)
    # the toes sit on the ground: the lowest foot is at 0; 4 cm lower it is at -4 cm
    assert plausibility.lowest_foot_height(c) == pytest.approx(0.0, abs=1e-9)
    assert plausibility.lowest_foot_height(sunk) == pytest.approx(-0.04, abs=1e-9)


def test_bone_length_deviation_against_reference():
    c = biped()
    assert plausibility.bone_length_deviation(c) == pytest.approx((0.0, 0.0), abs=1e-12)
    big = biped(scale=1.1)
    dev_m, dev_rel = plausibility.bone_length_deviation(big, reference=c)
    assert dev_rel == pytest.approx(0.1, rel=1e-6)
    assert dev_m > 0.0


def test_sigma_matches_the_swing():
    # a joint vector swinging a*sin(w t) turns by about a*w/fps*|cos| per frame: RMS a*w/fps/sqrt(2)
    fps, a, period = 120.0, math.radians(20.0), 1.0
    c = biped(n=int(4 * fps), fps=fps, swing_deg=20.0, period=period)
    leg = c.skeleton.index("UpperLeg_L")
    expect = a * 2 * np.pi / period / math.sqrt(2)
    assert style.sigma_per_second(c)[leg] == pytest.approx(expect, rel=2e-3)
    assert style.sigma_per_frame(c)[leg] == pytest.approx(expect / fps, rel=2e-3)
    # leaves without a bone child have no sigma
    assert np.isnan(style.sigma_per_frame(c)[c.skeleton.index("Head")])


def test_style_stats_take_the_methods_eq_1_2_and_agree_with_the_single_metrics():
    from usdemo.motion import swing
    c = biped(n=60, lean_deg=5.0)
    theta, r = style.joint_rotation_features(c)
    leg, child = c.skeleton.index("UpperLeg_L"), c.skeleton.index("LowerLeg_L")
    d = np.array(BIPED[child][2]) / np.linalg.norm(BIPED[child][2])
    ref_theta, ref_axis, ok = swing.features_of_vectors(swing.joint_vectors(c.rotations[:, [leg]], d[None]))
    np.testing.assert_allclose(theta[:, leg], ref_theta[:, 0], atol=1e-12)
    np.testing.assert_allclose(r[ok[:, 0], leg], ref_axis[ok[:, 0], 0], atol=1e-12)
    assert np.isnan(theta[:, c.skeleton.index("Head")]).all()  # no bone child: no vector
    s = style.style_stats(c)  # eq. 1-2 once for both
    np.testing.assert_array_equal(s.sigma_frame, style.sigma_per_frame(c))
    np.testing.assert_array_equal(s.box, style.axis_box_widths(c))
    one = style.style_stats(biped(n=1))
    assert np.isnan(one.sigma_frame).all() and np.isnan(one.box).all()


def test_axis_box_of_a_hinge_is_narrow_and_a_cone_is_wide():
    c = biped(n=120)
    box = style.axis_box_widths(c)
    leg = c.skeleton.index("UpperLeg_L")
    assert box[leg, 0] < 1e-6 and box[leg, 1] < 1e-6  # one fixed axis
    # a circular (conical) swing of the thigh sweeps its axis all around: wide box
    n = 120
    ph = 2 * np.pi * np.arange(n) / 30.0
    q = np.array(c.rotations)
    cone = np.stack([0.3 * np.sin(ph), np.zeros(n), 0.3 * np.cos(ph)], axis=-1)
    q[:, leg] = rot.as_rotation(np.tile(rot.IDENTITY, (n, 1))).from_rotvec(cone).as_quat()
    wide = style.axis_box_widths(c.replace(rotations=rot.make_continuous(q, axis=0)))
    assert wide[leg, 0] > 0.3 or wide[leg, 1] > 0.3


def test_distance_grows_with_the_difference_and_ignores_bone_lengths():
    base = biped()
    assert distance.style_distance(base, biped(scale=1.2, mpu=0.01)).d < 1e-6
    small = distance.style_distance(base, biped(swing_deg=30.0)).d
    large = distance.style_distance(base, biped(swing_deg=45.0)).d
    assert 0 < small < large
    lean = distance.style_distance(base, biped(lean_deg=5.0))
    assert lean.lean == pytest.approx(1.0, rel=1e-6)
    # travel direction is not style
    assert distance.style_distance(base, biped(yaw_deg=90.0)).d < 1e-6


def test_gap_closed_and_noise_floor():
    t, g1, g2 = biped(swing_deg=40.0), biped(swing_deg=20.0), biped(swing_deg=21.0)
    half = biped(swing_deg=28.0)
    d_tg = distance.mean_distance(t, [g1, g2]).d
    assert distance.gap_closed(distance.mean_distance(t, [g1, g2]).d, d_tg) == 0.0
    gc = distance.gap_closed(distance.mean_distance(half, [g1, g2]).d, d_tg)
    assert 0.2 < gc < 0.9
    floor = distance.noise_floor([g1, g2])
    assert floor == pytest.approx(distance.style_distance(g1, g2).d)
    assert 0 < floor < d_tg
    assert math.isnan(distance.noise_floor([g1]))
    assert math.isnan(distance.gap_closed(0.3, 0.0))


def test_root_speed_in_metres_per_second():
    assert timing.root_speed(biped(speed=1.5, mpu=0.01)) == pytest.approx(1.5, rel=1e-6)


def test_dtw_aligns_a_time_stretched_copy():
    c = biped(n=90, speed=1.0)
    slow = c.resample(135)  # the same motion 1.5x slower
    al = alignment.align(slow, c)
    assert al.position_error < 0.01  # metres; within interpolation of a sampled motion
    # without warping (frames paired by index after resampling to the same length) it is far worse
    naive = np.linalg.norm(heading.heading_frame_positions(slow)[:90]
                           - heading.heading_frame_positions(c), axis=-1).mean()
    assert naive > 10 * al.position_error
    # the path is monotone and spans both clips
    assert tuple(al.path[0]) == (0, 0) and tuple(al.path[-1]) == (134, 89)
    assert np.all(np.diff(al.path, axis=0) >= 0)


def test_dtw_matches_a_brute_force_recursion():
    rng = np.random.default_rng(0)
    cost = rng.random((7, 9))
    _, total = alignment.dtw(cost)
    acc = np.full((8, 10), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, 8):
        for j in range(1, 10):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])
    assert total == pytest.approx(acc[-1, -1])


def test_jerk_is_zero_for_constant_velocity_and_positive_for_motion():
    assert plausibility.jerk(biped(swing_deg=0.0, speed=1.0)) == pytest.approx(0.0, abs=1e-6)
    assert plausibility.jerk(biped()) > 0.0


def test_metrics_use_only_shared_joints():
    c = biped()
    fewer = c.with_joints([n for n in c.joints if n not in ("LowerArm_L", "LowerArm_R")])
    assert distance.style_distance(c, fewer).d < 1e-9
    assert alignment.align(c, fewer).position_error < 1e-9
    # no shared name: a UsdemoError (usdemo evaluate reports it), not a ValueError (a crash)
    import dataclasses
    from usdemo.errors import UsdemoError
    other = c.replace(skeleton=dataclasses.replace(c.skeleton, joints=tuple(f"x_{n}" for n in c.joints)))
    with pytest.raises(UsdemoError, match="share no joint names"):
        distance.style_distance(c, other)


def test_metrics_do_not_depend_on_the_up_axis():
    y = biped(lean_deg=9.0, speed=1.1, yaw_deg=30.0)
    z = z_up(y)
    assert landmarks.body(z).sided and landmarks.body(z).hip_l == landmarks.body(y).hip_l
    assert np.allclose(heading.heading_frame_positions(z), heading.heading_frame_positions(y), atol=1e-9)
    assert style.mean_trunk_lean(z) == pytest.approx(style.mean_trunk_lean(y), abs=1e-9)
    assert distance.style_distance(y, z).d < 1e-6
    assert timing.gait_period(z) == pytest.approx(timing.gait_period(y))
    assert plausibility.foot_skating(z) == pytest.approx(plausibility.foot_skating(y))
    assert alignment.align(y, z).position_error < 1e-9
