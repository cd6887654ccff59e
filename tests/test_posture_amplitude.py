"""The built-in ``posture-amplitude`` estimator: known answers on synthetic clips, then real captures."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usdemo import api, clip_ops
from usdemo import rotations as rot
from usdemo.estimators.posture_amplitude import plugin as pa
from usdemo.clip import Clip
from usdemo.errors import UsdemoError
from usdemo.metrics import plausibility, style
from usdemo.plugins import get_host
from usdemo.estimators.posture_amplitude import deviation, footik, footlock, frames, timing
from usdemo.testing import humanoid_clips

PLAIN = {"timing": "none", "foot_lock": "off", "foot_ik": False, "posture_weight": 1.0, "amplitude_weight": 1.0}


@pytest.fixture(scope="module")
def clips() -> tuple[Clip, Clip, Clip]:
    return humanoid_clips()


def _with_rotations(clip: Clip, q: np.ndarray) -> Clip:
    return clip.replace(rotations=rot.make_continuous(q, axis=0))


def _max_angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(rot.angle_between(a, b)))


def test_registered_with_its_defaults():
    spec = get_host().by_name("estimator", pa.NAME)
    assert spec is pa.SPEC and spec.params == pa.PARAMS and spec.min_frames == 3
    assert spec.default_params["timing"] == "none" and spec.params["foot_ik"].kind == "bool"


def test_same_neutral_and_emotional_gives_the_target_exactly(clips):
    b, _, t = clips
    c = api.extract(b, b, estimator=pa.NAME)
    assert c.frame_ratio == 1.0
    assert np.allclose(c.value("offset"), [0, 0, 0, 1], atol=1e-12)
    o = api.apply(c, t)
    assert o.n_frames == t.n_frames
    np.testing.assert_array_equal(o.rotations, t.rotations)
    np.testing.assert_array_equal(o.translations, t.translations)


def test_intensity_zero_is_the_target(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    assert api.apply(c, t, intensity=0.0) is t                    # the host's rule
    zero = pa.apply(c, t, 0.0, pa.SPEC.resolve())                  # the method's own s = 0
    np.testing.assert_allclose(zero.rotations, t.rotations, atol=1e-12)


def test_posture_offset_is_the_change_of_mean_posture(clips):
    """E = B with one joint turned by R (parent frame): P = R, and O's mean posture there is R M_T."""
    b, _, t = clips
    j = b.skeleton.index("LeftArm")
    r = rot.from_euler("XYZ", [20.0, -10.0, 5.0])
    q = np.array(b.rotations)
    q[:, j] = rot.compose_unit(r, q[:, j])
    e = _with_rotations(b, q)
    c = api.extract(b, e, estimator=pa.NAME)
    assert rot.angle_between(c.value("offset")[j], r) < 1e-6
    others = np.delete(np.arange(b.n_joints), j)
    assert _max_angle(c.value("offset")[others], np.array([0, 0, 0, 1.0])) < 1e-9
    o = api.apply(c, t, params={**PLAIN, "amplitude": "none"})
    m_t = rot.mean_rotation(t.rotations[:, j])
    assert rot.angle_between(rot.mean_rotation(o.rotations[:, j]), rot.compose_unit(r, m_t)) < 1e-6
    # the deviations about the mean are the target's own: no drift, frame by frame
    d_t = deviation.deviations(t.rotations[:, [j]], m_t[None])
    d_o = deviation.deviations(o.rotations[:, [j]], rot.compose_unit(r, m_t)[None])
    np.testing.assert_allclose(d_o, d_t, atol=1e-9)
    np.testing.assert_array_equal(o.rotations[:, others], t.rotations[:, others])


def test_posture_weight_and_intensity_scale_the_offset_angle(clips):
    b, _, t = clips
    j = b.skeleton.index("Spine1")
    r = rot.from_euler("XYZ", [24.0, 0.0, 0.0])
    q = np.array(b.rotations)
    q[:, j] = rot.compose_unit(r, q[:, j])
    c = api.extract(b, _with_rotations(b, q), estimator=pa.NAME)
    m_t = rot.mean_rotation(t.rotations[:, j])
    for weight, s in ((1.0, 0.5), (0.5, 1.0), (0.5, 2.0)):
        o = api.apply(c, t, intensity=s, params={**PLAIN, "amplitude": "none", "posture_weight": weight})
        got = rot.angle_between(rot.mean_rotation(o.rotations[:, j]), m_t)
        assert math.degrees(got) == pytest.approx(24.0 * weight * s, abs=1e-3)


def test_amplitude_gain_along_the_principal_axis(clips):
    """E = B with one joint's deviations doubled: gain 2 along the axis it moves about, E back from B."""
    b, _, _ = clips
    j = b.skeleton.index("LeftUpLeg")
    m = rot.mean_rotation(b.rotations[:, j])
    d = deviation.deviations(b.rotations[:, [j]], m[None])[:, 0]
    q = np.array(b.rotations)
    q[:, j] = rot.compose_unit(m, rot.exp(2.0 * d))
    e = _with_rotations(b, q)
    c = api.extract(b, e, estimator=pa.NAME)
    gains = c.value("gains")[j]
    lam = np.linalg.eigvalsh(deviation.second_moment(d[:, None])[0])
    moving = np.sqrt(lam) >= pa.PARAMS["min_amplitude"].default
    np.testing.assert_allclose(gains[moving], 2.0, rtol=1e-6)
    np.testing.assert_allclose(gains[~moving], 1.0)
    o = api.apply(c, b, params={**PLAIN, "posture": False})
    if np.all(moving):
        assert _max_angle(o.rotations[:, j], e.rotations[:, j]) < 1e-6
    # the joint's swing speed doubles (the metric's sigma), the others are untouched
    ratio = style.sigma_per_second(o)[j] / style.sigma_per_second(b)[j]
    assert ratio == pytest.approx(2.0, rel=0.05)


def test_gain_is_guarded_where_the_neutral_clip_does_not_move(clips):
    b, _, _ = clips
    c_b = np.zeros((2, 3, 3))
    c_b[:, 0, 0] = 0.04                    # 0.2 rad RMS about x, nothing about y and z
    c_e = c_b.copy()
    c_e[:, 1, 1] = 0.09                    # E moves about y, which B never does
    k, g = deviation.amplitude_map(c_b, c_e, min_amplitude=0.02, max_ratio=3.0, isotropic=False)
    assert np.all(np.isfinite(k))
    np.testing.assert_allclose(np.sort(g, axis=1), [[1.0, 1.0, 1.0]] * 2)
    c_e[:, 0, 0] = 0.04 * 100.0            # a 10x amplitude is clamped to max_ratio
    _, g = deviation.amplitude_map(c_b, c_e, min_amplitude=0.02, max_ratio=3.0, isotropic=False)
    assert g.max() == pytest.approx(3.0)


def test_timing_uses_cycle_periods_not_clip_lengths(clips):
    """E = the same gait holding more cycles: eq. 9 would say 'slower', the period ratio says 1."""
    b, _, t = clips
    two = humanoid_clips(n_cycles=2)[0]
    three = humanoid_clips(n_cycles=3)[0]
    ratio, how = timing.speed_ratio(two, three, 3.0)
    assert how == "period"
    assert ratio == pytest.approx(1.0, abs=0.03)
    c = api.extract(two, three, estimator=pa.NAME)
    assert c.extra["eq9_ratio"] == pytest.approx(1.5, rel=0.05)
    slow = clip_ops.retime(b, int(round(b.n_frames * 1.25)))
    ratio, _ = timing.speed_ratio(b, slow, 3.0)
    assert ratio == pytest.approx(1.25, rel=0.03)
    c = api.extract(b, slow, estimator=pa.NAME)
    assert api.apply(c, t, params={"timing": "period"}).n_frames == round(t.n_frames * ratio)
    assert api.apply(c, t, params={"timing": "eq9"}).n_frames == round(t.n_frames * c.extra["eq9_ratio"])
    assert api.apply(c, t).n_frames == t.n_frames  # the default keeps T's timing (docs/method.md)


def test_energy_duration_for_clips_without_a_cycle(clips):
    b = clips[0]
    still = np.repeat(b.rotations[:1], 20, axis=0)
    padded = b.replace(rotations=np.concatenate([still, b.rotations, np.repeat(b.rotations[-1:], 20, axis=0)]),
                       translations=np.concatenate([np.repeat(b.translations[:1], 20, axis=0), b.translations,
                                                    np.repeat(b.translations[-1:], 20, axis=0)]))
    # the still lead-in and tail do not count
    assert timing.energy_duration(padded) == pytest.approx(timing.energy_duration(b), abs=2 / b.fps)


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
    assert _max_angle(back, t.rotations) < 1e-6  # arccos resolution near 0


def test_planted_feet_stay_planted(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    o_off = api.apply(c, t, params={"foot_lock": "off"})
    o = api.apply(c, t)
    exact = api.apply(c, t, params={"foot_smoothing": 0.0})
    # the synthetic run skates (0.41 m/s); planted feet stay nearly put (double support averages two feet)
    assert plausibility.foot_skating(exact) < 0.25 * plausibility.foot_skating(t)
    # (<= up to rounding: on this clip smoothing moves no planted frame, so the two can tie)
    assert plausibility.foot_skating(exact) <= plausibility.foot_skating(o) + 1e-12
    assert plausibility.foot_skating(o) < plausibility.foot_skating(o_off)
    assert plausibility.foot_skating(o) <= plausibility.foot_skating(t)
    # smoothing trades a little sliding for a smoother root: less jerk than the exact lock
    assert plausibility.jerk(o) < plausibility.jerk(exact)
    # only the root's horizontal travel changes
    r = footlock.root_joint(t)
    others = np.delete(np.arange(t.n_joints), r)
    np.testing.assert_array_equal(o.translations[:, others], o_off.translations[:, others])
    np.testing.assert_allclose(o.translations[:, r, 1], o_off.translations[:, r, 1])


def test_hold_targets_pivot_and_release():
    """A foot sliding +x at 1 cm/frame: held from landing (ankle pivot, then toe), released over 4 frames."""
    f = 12
    ankle = np.zeros((f, 3))
    ankle[:, 0] = 0.01 * np.arange(f)
    toe = ankle + [0.1, 0.0, 0.0]
    c_ankle = np.zeros(f, bool)
    c_ankle[2:6] = True
    c_toe = np.zeros(f, bool)
    c_toe[4:8] = True
    delta = footik.hold_targets(ankle, toe, c_ankle, c_toe, np.array([0.0, 1.0, 0.0]), release=4)
    held = ankle + delta
    np.testing.assert_allclose(held[2:8, 0], held[2, 0])      # frames 2-7: no horizontal motion
    np.testing.assert_allclose(delta[:2], 0.0)
    np.testing.assert_allclose(delta[8:12, 0], delta[7, 0] * np.array([4, 3, 2, 1]) / 5)
    np.testing.assert_allclose(delta[:, 1:], 0.0)


def test_leg_ik_reaches_and_keeps_bones(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    with_ik = api.apply(c, t)
    without = api.apply(c, t, params={"foot_ik": False})
    assert plausibility.foot_skating(with_ik) <= plausibility.foot_skating(without)
    assert plausibility.bone_length_deviation(with_ik, t)[0] < 1e-9
    legs = footik.legs(t)
    assert [t.joints[j] for j in legs[0]] == ["LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]
    leg_joints = {j for leg in legs for j in leg[:3]}
    others = [j for j in range(t.n_joints) if j not in leg_joints]
    np.testing.assert_array_equal(with_ik.rotations[:, others], without.rotations[:, others])
    # the feet keep their world orientation
    _, wq_a = with_ik.world()
    _, wq_b = without.world()
    ankles = [leg[2] for leg in legs]
    assert _max_angle(wq_a[:, ankles], wq_b[:, ankles]) < 1e-6


def test_tired_walk_leans_the_run_forward(clips):
    b, e, t = clips
    o = api.transfer(b, e, t, estimator=pa.NAME)[0]
    lean_b, lean_e, lean_t, lean_o = (style.mean_trunk_lean(x) for x in (b, e, t, o))
    assert lean_e > lean_b
    assert lean_o - lean_t == pytest.approx(pa.PARAMS["posture_weight"].default * (lean_e - lean_b), rel=0.35)


def test_component_file_round_trip(clips, tmp_path):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    path = api.save_component(c, tmp_path / "tired.emotion.usda")
    c2 = api.load_component(path)
    np.testing.assert_allclose(c2.value("amp"), c.value("amp"))
    assert c2.frame_ratio == pytest.approx(c.frame_ratio)
    o1, o2 = api.apply(c, t), api.apply(c2, t)
    assert o1.n_frames == o2.n_frames
    assert _max_angle(o1.rotations, o2.rotations) < 1e-5


def test_bad_params_and_foreign_components(clips):
    b, e, t = clips
    with pytest.raises(UsdemoError, match="no parameter 'alpha'"):
        api.extract(b, e, estimator=pa.NAME, params={"alpha": 1})
    with pytest.raises(UsdemoError, match="expected one of"):
        pa.SPEC.resolve({"timing": "fast"})
    with pytest.raises(UsdemoError, match="expected a number >= 1"):
        pa.SPEC.resolve({"max_ratio": 0.5})
    with pytest.raises(UsdemoError, match="expected true or false"):
        pa.SPEC.resolve({"posture": "maybe"})
    got = pa.SPEC.resolve({"posture": "false", "posture_weight": "0.25", "foot_ik": "1"})
    assert got["posture_weight"] == 0.25 and got["posture"] is False and got["foot_ik"] is True
    other = api.extract(b, e, estimator="variance-bbox")
    with pytest.raises(UsdemoError, match="variance-bbox"):
        api.apply(other, t, estimator=pa.NAME)
    with pytest.raises(UsdemoError, match="posture-amplitude needs at least 3"):
        api.extract(b.replace(translations=b.translations[:2], rotations=b.rotations[:2]), e, estimator=pa.NAME)


# -- real captures ------------------------------------------------------------------------------
D2 = "bandai/dataset-2/dataset-2_{}_{}_001.bvh"


_READ: dict[str, Clip] = {}


@pytest.fixture
def bandai(data_file):
    """B, E, T, G of the dataset-2 walk -> run exhausted case, read once per module."""
    names = {"B": ("walk", "normal"), "E": ("walk", "exhausted"), "T": ("run", "normal"), "G": ("run", "exhausted")}
    for k, v in names.items():
        if k not in _READ:
            _READ[k] = api.read_clip(data_file(D2.format(*v)))
    return _READ


def test_real_exhausted_run_is_plausible(bandai):
    b, e, t = bandai["B"], bandai["E"], bandai["T"]
    o, c = api.transfer(b, e, t, estimator=pa.NAME)
    assert c.extra["timing_from"] == "period"
    assert all(np.all(np.isfinite(v)) for v in c.values.values())
    p_o, p_t = plausibility.measure(o, reference=t), plausibility.measure(t)
    assert p_o.skating <= p_t.skating
    assert p_o.bone_dev < 1e-6
    # the exhausted walk leans forward of the neutral one, and so does O of T
    assert (style.mean_trunk_lean(e) - style.mean_trunk_lean(b)) * (style.mean_trunk_lean(o) - style.mean_trunk_lean(t)) > 0


def test_real_same_pair_is_identity(bandai):
    b, t = bandai["B"], bandai["T"]
    o = api.transfer(b, b, t, estimator=pa.NAME)[0]
    np.testing.assert_array_equal(o.rotations, t.rotations)
    np.testing.assert_array_equal(o.translations, t.translations)


def test_cli_extract_apply_and_bad_param(tmp_path, capsys):
    """The estimator works through the commands like any other (--estimator, --param)."""
    from usdemo.cli import main
    b, e, t = humanoid_clips()
    paths = {}
    for name, clip in (("B", b), ("E", e), ("T", t)):
        paths[name] = api.write_clip(clip, tmp_path / f"{name}.usda")
    comp = tmp_path / "tired.emotion.usda"
    assert main(["extract", "--estimator", pa.NAME, "--neutral", str(paths["B"]), "--emotional", str(paths["E"]),
                 "-o", str(comp)]) == 0
    out = tmp_path / "O.usda"
    assert main(["apply", str(comp), str(paths["T"]), "-o", str(out), "--param", "posture_weight=1"]) == 0
    o = api.read_clip(out)
    assert o.n_frames == t.n_frames
    assert _max_angle(o.rotations, t.rotations) > 0.01
    capsys.readouterr()
    assert main(["apply", str(comp), str(paths["T"]), "-o", str(tmp_path / "O2.usda"), "--param", "timing=fast"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["usdemo: error: estimator 'posture-amplitude' parameter timing='fast': expected one of period, "
                   "eq9, none"]
    assert main(["apply", str(comp), str(paths["T"]), "-o", str(tmp_path / "O3.usda"), "--param", "foot_ik=1"]) == 0
    assert not (tmp_path / "O2.usda").exists()


def test_any_skeleton_not_only_bipeds():
    """A plain chain (no pelvis, no legs): local rotations throughout, no foot lock, energy timing."""
    from usdemo.testing import swinging_chain
    b = swinging_chain(n_joints=4, amplitude=20.0, posture=0.0)
    e = swinging_chain(n_joints=4, amplitude=30.0, posture=10.0)
    t = swinging_chain(n_joints=4, amplitude=15.0, period=0.7, posture=-5.0)
    assert api.apply(api.extract(b, b, estimator=pa.NAME), t).rotations.tolist() == t.rotations.tolist()
    c = api.extract(b, e, estimator=pa.NAME)
    assert c.extra["timing_from"] == "energy" and c.extra["pelvis"] is None
    o = api.apply(c, t, params={"posture_weight": 1.0, "amplitude_weight": 1.0})
    assert np.all(np.isfinite(o.rotations))
    np.testing.assert_array_equal(o.translations, t.translations)
    # mean posture moves by the 10 degree offset, the swing grows 1.5x about its own axis
    x = np.degrees(2 * np.arctan2(o.rotations[..., 0], o.rotations[..., 3]))
    x_t = np.degrees(2 * np.arctan2(t.rotations[..., 0], t.rotations[..., 3]))
    np.testing.assert_allclose(x.mean(axis=0) - x_t.mean(axis=0), 10.0, atol=0.3)
    np.testing.assert_allclose(x.std(axis=0) / x_t.std(axis=0), 1.5, rtol=0.02)
