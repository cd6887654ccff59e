"""The built-in ``variance-bbox`` estimator: known answers on synthetic clips, then real captures."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import usdemo
from usdemo import rotations as rot
from usdemo.estimators.variance_bbox import plugin as vb
from usdemo.clip import Clip, Skeleton
from usdemo.errors import UsdemoError
from usdemo.plugins import get_host

# name, parent, offset (cm, Y up; legs and forearms hang along -Y)
_SKEL = [("hips", None, (0, 95, 0)), ("spine", "hips", (0, 12, 0)), ("chest", "spine", (0, 14, 0)),
         ("head", "chest", (0, 20, 0)), ("head_end", "head", (0, 0, 0)),
         ("l_arm", "chest", (16, 10, 0)), ("l_forearm", "l_arm", (0, -28, 0)), ("l_hand", "l_forearm", (0, -25, 0)),
         ("l_upleg", "hips", (9, -5, 0)), ("l_knee", "l_upleg", (0, -42, 0)), ("l_foot", "l_knee", (0, -40, 0)),
         ("r_upleg", "hips", (-9, -5, 0)), ("r_knee", "r_upleg", (0, -42, 0)), ("r_foot", "r_knee", (0, -40, 0))]
NAMES = tuple(n for n, _, _ in _SKEL)


def _rotvecs(phi: np.ndarray, style: float) -> dict[str, np.ndarray]:
    s, c = np.sin, np.cos
    z = np.zeros_like(phi)
    out = {
        "hips": np.stack([0.05 * s(phi), 0.12 * s(phi), 0.03 * c(phi)], -1),
        "spine": np.stack([0.04 * s(2 * phi) + 0.05 * style, z, 0.03 * c(phi)], -1),
        "chest": np.stack([0.02 * s(2 * phi), 0.15 * s(phi), 0.025 * c(phi)], -1),
        "head": np.stack([0.05 * s(2 * phi) + 0.1, z, 0.02 * s(phi)], -1),
        "head_end": np.stack([z, z, z], -1),
        "l_arm": np.stack([0.3 * s(phi + np.pi), z, 0.1 + 0.05 * c(phi)], -1),
        "l_forearm": np.stack([0.3 + 0.2 * s(phi + 2.0), z, z], -1),   # a hinge about X
        "l_hand": np.stack([0.1 * s(phi), z, 0.05 * c(2 * phi)], -1),
    }
    for side, ph in (("l", phi), ("r", phi + np.pi)):
        out[f"{side}_upleg"] = np.stack([0.5 * s(ph), z, 0.08 * c(ph)], -1)
        out[f"{side}_knee"] = np.stack([0.35 * (1 + s(ph + 1.0)), z, z], -1)   # a hinge about X
        out[f"{side}_foot"] = np.stack([0.2 * s(ph), 0.03 * c(ph), 0.05 * c(ph)], -1)
    return out


def walker(n: int = 120, cycles: float = 2.0, scale: dict[str, float] | None = None, style: float = 0.0,
           speed: float = 100.0, fps: float = 30.0) -> Clip:
    """A deterministic synthetic gait; ``scale`` multiplies named joints' rotation vectors."""
    phi = 2 * np.pi * cycles * np.arange(n) / (n - 1)
    rv = _rotvecs(phi, style)
    scale = scale or {}
    q = np.stack([Rotation.from_rotvec(rv[name] * scale.get(name, 1.0)).as_quat() for name in NAMES], axis=1)
    offsets = np.array([o for _, _, o in _SKEL], float)
    t = np.broadcast_to(offsets, (n, len(NAMES), 3)).copy()
    t[:, 0, 2] = speed * np.arange(n) / fps
    t[:, 0, 1] += 2.0 * np.sin(2 * phi)
    parents = np.array([-1 if p is None else NAMES.index(p) for _, p, _ in _SKEL])
    sk = Skeleton(NAMES, parents, offsets, np.tile([0, 0, 0, 1.0], (len(NAMES), 1)))
    return Clip(sk, t, rot.make_continuous(q), fps)


P = vb.SPEC.resolve  # the params the host hands the estimator: every one, typed


def _values(component, name):
    return dict(zip(component.joints, component.value(name)))


def test_is_registered_as_the_default_builtin():
    spec = get_host().by_name("estimator", "variance-bbox")
    assert spec is vb.SPEC and spec.version == "2" and spec.default_params == {k: p.default for k, p in vb.PARAMS.items()}
    assert spec.min_frames == 3 and "consecutive frames" in spec.min_frames_reason


def test_emotional_equal_to_neutral_gives_ones_and_the_target_back():
    b = walker()
    comp = vb.estimate(b, b, P({}))
    for name in ("alpha", "beta", "gamma"):
        assert np.all(comp.value(name) == 1.0), name
    assert comp.frame_ratio == 1.0 and comp.estimator == "variance-bbox" and comp.estimator_version == "2"
    assert comp.extra["eq9_ratio"] == 1.0 and comp.extra["timing_from"] == "periods"
    assert not comp.sources
    target = walker(n=90, cycles=3, speed=250.0, style=1.0)
    out = vb.apply(comp, target, 1.0, P({}))
    assert out.n_frames == target.n_frames
    assert rot.angle_between(out.rotations, target.rotations).max() < 1e-5
    assert np.array_equal(out.translations, target.translations)


def test_one_joint_swing_scaled_by_k_gives_alpha_k_there_and_one_elsewhere():
    k = 1.6
    b = walker()
    e = walker(scale={"l_knee": k, "l_upleg": k})
    comp = vb.estimate(b, e, P({}))
    alpha = _values(comp, "alpha")
    assert alpha["l_knee"] == pytest.approx(k, rel=1e-9)     # a hinge: theta scales exactly
    assert alpha["l_upleg"] == pytest.approx(k, rel=0.03)    # two-axis swing: nearly
    for name, a in alpha.items():
        if name not in ("l_knee", "l_upleg"):
            assert a == 1.0, name
    # the static end site and the hinges' zero-width boxes are reported, not divided by
    reasons = {(f["joint"], f["quantity"]) for f in comp.fallbacks}
    assert {("head_end", "alpha"), ("l_knee", "beta"), ("l_knee", "gamma")} <= reasons


def test_output_differs_from_the_target_exactly_where_the_component_says():
    b = walker()
    e = walker(scale={"l_knee": 1.5})
    target = walker(n=100, cycles=3, speed=250.0, style=1.0)
    comp = vb.estimate(b, e, P({}))
    # eq. 6 alone: no posture offset, no retiming (so alpha is not multiplied by a speed ratio)
    out = vb.apply(comp, target, 1.0, P({"pose_offset": "none", "timing": "none", "drift_window": 0.0}))
    diff = rot.angle_between(out.rotations, target.rotations).max(axis=0)
    changed = {n for n, d in zip(NAMES, diff) if d > 1e-3}
    assert changed == {"l_knee"}
    assert diff[NAMES.index("l_knee")] > 0.1
    # the knee's swing per frame grew by alpha
    step_t = rot.angle_between(target.rotations[1:, 9], target.rotations[:-1, 9])
    step_o = rot.angle_between(out.rotations[1:, 9], out.rotations[:-1, 9])
    assert np.sqrt(np.mean(step_o ** 2)) / np.sqrt(np.mean(step_t ** 2)) == pytest.approx(1.5, rel=1e-6)


def test_eq9_one_and_a_half_times_the_frames():
    b = walker(n=100)
    e = walker(n=150)   # the same two cycles, slower
    comp = vb.estimate(b, e, P({}))
    assert comp.extra["eq9_ratio"] == pytest.approx(1.5)
    assert comp.frame_ratio == pytest.approx(1.5, rel=0.01) and comp.extra["timing_from"] == "periods"
    target = walker(n=80, cycles=3)
    out = vb.apply(comp, target, 1.0, P({"timing": "eq9"}))
    assert out.n_frames == 120 and out.fps == target.fps
    assert out.metadata["variance_bbox"]["timing_from"] == "durations"
    assert vb.apply(comp, target, 1.0, P({})).n_frames == round(80 * comp.frame_ratio)
    assert vb.apply(comp, target, 1.0, P({"timing": "none"})).n_frames == 80
    # bone lengths: every non-root translation is the target's, bit for bit
    assert np.array_equal(out.translations[:, 1:], np.broadcast_to(target.translations[0, 1:], (120, 13, 3)))
    np.testing.assert_allclose(out.translations[[0, -1], 0], target.translations[[0, -1], 0])


def test_intensity_zero_is_the_target_and_intensity_is_continuous():
    b = walker()
    e = walker(n=140, scale={"l_knee": 1.5, "chest": 0.5, "l_arm": 0.7}, style=1.0)
    target = walker(n=90, cycles=3, speed=250.0)
    comp = vb.estimate(b, e, P({}))
    assert usdemo.apply(comp, target, intensity=0.0) is target     # the host's rule
    zero = vb.apply(comp, target, 0.0, P({}))                        # the method's own s = 0
    assert zero.n_frames == target.n_frames and rot.angle_between(zero.rotations, target.rotations).max() < 1e-7
    tiny = vb.apply(comp, target, 1e-7, P({}))
    assert tiny.n_frames == target.n_frames
    assert rot.angle_between(tiny.rotations, target.rotations).max() < 1e-5
    # s and s + 1e-6 agree (same frame count away from a rounding boundary)
    for s in (0.5, 1.0, 1.7):
        a = vb.apply(comp, target, s, P({"timing": "none"}))
        c = vb.apply(comp, target, s + 1e-6, P({"timing": "none"}))
        assert rot.angle_between(a.rotations, c.rotations).max() < 1e-4
    full = vb.apply(comp, target, 1.0, P({"timing": "none"}))
    more = vb.apply(comp, target, 2.0, P({"timing": "none"}))
    knee = NAMES.index("l_knee")
    d1 = rot.angle_between(full.rotations[:, knee], target.rotations[:, knee]).max()
    d2 = rot.angle_between(more.rotations[:, knee], target.rotations[:, knee]).max()
    assert d2 > d1 > 0.01


def test_posture_offsets_from_initial_or_mean_pose():
    b = walker()
    e = walker(style=2.0)      # the spine leans 0.1 rad further forward, nothing else
    comp = vb.estimate(b, e, P({}))
    spine = NAMES.index("spine")
    for name in ("offset_initial", "offset_mean"):
        off = comp.value(name)
        assert rot.angle_between(off[spine], rot.IDENTITY) == pytest.approx(0.1, abs=2e-3), name
        others = np.delete(np.arange(len(NAMES)), spine)
        assert np.all(rot.angle_between(off[others], rot.IDENTITY) < 1e-9), name
    target = walker(n=90, cycles=3, speed=250.0)
    out = vb.apply(comp, target, 1.0, P({"pose_offset": "mean"}))
    lean = rot.angle_between(out.rotations[:, spine], target.rotations[:, spine])
    assert np.all(lean > 0.08)
    same = vb.apply(comp, target, 1.0, P({"pose_offset": "none", "timing": "none"}))
    # only the posture differed (a leaning spine's swing axes sit a little differently: ~2e-5 rad)
    assert rot.angle_between(same.rotations, target.rotations).max() < 1e-3


def test_world_orientation_heading_is_not_part_of_the_posture_offset():
    b = walker()
    turn = Rotation.from_euler("y", 120, degrees=True)
    q = np.array(b.rotations)
    q[:, 0] = (turn * Rotation.from_quat(q[:, 0])).as_quat()
    e = b.replace(rotations=rot.make_continuous(q))     # the same walk, facing elsewhere
    comp = vb.estimate(b, e, P({}))
    assert rot.angle_between(comp.value("offset_initial")[0], rot.IDENTITY) < 1e-9
    assert rot.angle_between(comp.value("offset_mean")[0], rot.IDENTITY) < 1e-6


def test_joint_subsets_pass_through_or_are_ignored():
    b, e = walker(), walker(scale={"l_arm": 1.5, "l_knee": 1.3})
    target = walker(n=90, cycles=3, speed=250.0)
    legs = [n for n in NAMES if not n.startswith("l_") or "arm" not in n and "hand" not in n]
    comp = vb.estimate(b.with_joints(legs), e.with_joints(legs), P({}))
    out = vb.apply(comp, target, 1.0, P({"timing": "none"}))
    for name in ("l_arm", "l_forearm", "l_hand"):
        j = NAMES.index(name)
        assert np.array_equal(out.rotations[:, j], target.rotations[:, j]), name
    assert set(out.metadata["variance_bbox"]["passthrough_joints"]) == {"l_arm", "l_forearm", "l_hand"}
    full = vb.estimate(b, e, P({}))
    small_target = target.with_joints(legs)
    out2 = vb.apply(full, small_target, 1.0, P({}))
    assert out2.joints == small_target.joints
    assert set(out2.metadata["variance_bbox"]["ignored_component_joints"]) == {"l_arm", "l_forearm", "l_hand"}


def test_static_clips_and_end_sites_give_no_nan():
    still = walker(scale={n: 0.0 for n in NAMES}, speed=0.0)
    comp = vb.estimate(still, still, P({}))
    assert np.all(comp.value("alpha") == 1.0)
    out = vb.apply(comp, walker(), 1.0, P({}))
    assert np.all(np.isfinite(out.rotations))
    comp2 = vb.estimate(still, walker(), P({}))         # moving only in the emotional clip
    assert np.all(np.isfinite(comp2.value("alpha"))) and comp2.value("alpha").max() <= vb.PARAMS["max_ratio"].default
    out2 = vb.apply(comp2, still, 1.0, P({}))
    assert np.all(np.isfinite(out2.rotations))


@pytest.mark.parametrize("role", ["neutral", "emotional", "target"])
def test_fewer_than_three_frames_is_a_clear_error(role):
    short = walker(n=2, cycles=0.1)
    b, e = walker(), walker()
    with pytest.raises(UsdemoError, match=f"{role} clip has 2 frames; variance-bbox needs at least 3 "
                                          r"\(eq. 1 measures motion between consecutive frames\)"):
        if role == "target":
            usdemo.apply(usdemo.extract(b, e), short)
        else:
            usdemo.extract(short if role == "neutral" else b, short if role == "emotional" else e)


def test_params_are_checked():
    b = walker()
    with pytest.raises(UsdemoError, match="no parameter 'alfa'"):
        usdemo.extract(b, b, params={"alfa": 1})
    with pytest.raises(UsdemoError, match="pose_offset.*mean, initial, none"):
        usdemo.extract(b, b, params={"pose_offset": "first"})
    with pytest.raises(UsdemoError, match="max_ratio.*>= 1"):
        usdemo.extract(b, b, params={"max_ratio": 0.5})
    comp = usdemo.extract(b, b, params={"box_trim": "0.05"})          # CLI strings are typed
    assert comp.params["box_trim"] == 0.05
    other = comp.__class__(estimator="fourier", estimator_version="1", joints=comp.joints, values={})
    with pytest.raises(UsdemoError, match="fourier"):
        usdemo.apply(other, b, estimator="variance-bbox")


def test_drift_containment_keeps_identity_and_pulls_the_mean_back():
    b = walker()
    target = walker(n=300, cycles=10, speed=250.0)
    same = vb.apply(vb.estimate(b, b, P({})), target, 1.0, P({"drift_window": 1.0}))
    assert rot.angle_between(same.rotations, target.rotations).max() < 1e-5
    e = walker(scale={"l_upleg": 1.5, "l_foot": 0.6, "chest": 1.8})
    comp = vb.estimate(b, e, P({}))
    plain = vb.apply(comp, target, 1.0, P({"timing": "none"}))
    held = vb.apply(comp, target, 1.0, P({"timing": "none", "drift_window": 1.0}))
    assert np.all(np.isfinite(held.rotations))
    for name in ("l_upleg", "l_foot", "chest"):
        j = NAMES.index(name)
        dev_plain = rot.angle_between(plain.rotations[-30:, j], target.rotations[-30:, j]).mean()
        dev_held = rot.angle_between(held.rotations[-30:, j], target.rotations[-30:, j]).mean()
        assert dev_held <= dev_plain + 1e-6, name


def test_through_the_public_api():
    b, e = walker(), walker(n=132, scale={"l_knee": 1.4})
    target = walker(n=90, cycles=3, speed=250.0)
    comp = usdemo.extract(b, e)
    assert comp.estimator == "variance-bbox"
    out = usdemo.apply(comp, target, intensity=1.0, feet="off")  # the method alone: no feet stage
    direct = vb.apply(vb.estimate(b, e, P({})), target, 1.0, P({}))
    assert out.n_frames == direct.n_frames == round(comp.frame_ratio * 90) == 99   # periods 1.98 -> 2.18 s
    assert rot.angle_between(out.rotations, direct.rotations).max() < 1e-6  # arccos resolution


def _turned(clip: Clip, joint: str, offset: np.ndarray) -> Clip:
    """``clip`` with ``joint``'s local rotation turned by ``offset`` on the parent side, every frame."""
    q = np.array(clip.rotations)
    j = NAMES.index(joint)
    q[:, j] = rot.compose_unit(offset, q[:, j])
    return clip.replace(rotations=rot.make_continuous(q))


def test_offset_on_every_pose_turns_every_pose_by_the_offset():
    """E = B turned by a constant P at the spine: every pose of O is P T (every-pose, the default);
    turning only O's first pose and integrating T's parent-frame swings from it does not give that."""
    b = walker()
    p_spine = Rotation.from_rotvec([0.3, 0.0, 0.1]).as_quat()
    e = _turned(b, "spine", p_spine)
    comp = vb.estimate(b, e, P({}))
    spine = NAMES.index("spine")
    assert rot.angle_between(comp.value("offset_mean")[spine], p_spine) < 1e-9
    target = walker(n=90, cycles=3, speed=250.0, style=1.0)
    expected = rot.compose_unit(p_spine, target.rotations[:, spine])
    out = vb.apply(comp, target, 1.0, P({"timing": "none"}))
    assert rot.angle_between(out.rotations[:, spine], expected).max() < 1e-6
    first = vb.apply(comp, target, 1.0, P({"timing": "none", "offset_on": "first-pose", "drift_window": 0.0}))
    assert rot.angle_between(first.rotations[0, spine], expected[0]) < 1e-6
    assert rot.angle_between(first.rotations[:, spine], expected).max() > 0.02
    # the other joints are the target's (alpha, beta, gamma are 1 within round-off there)
    others = np.delete(np.arange(len(NAMES)), spine)
    assert rot.angle_between(out.rotations[:, others], target.rotations[:, others]).max() < 1e-5


def test_pose_offset_mean_ignores_the_phase_of_the_first_frames():
    """E = B started a quarter cycle later: the mean postures agree, the first frames do not."""
    b = walker(n=160, cycles=2.0)
    e = walker(n=200, cycles=2.5).replace(rotations=walker(n=200, cycles=2.5).rotations[40:],
                                          translations=walker(n=200, cycles=2.5).translations[40:])
    comp = vb.estimate(b, e, P({}))
    mean_angle = rot.angle_between(comp.value("offset_mean"), rot.IDENTITY)
    initial_angle = rot.angle_between(comp.value("offset_initial"), rot.IDENTITY)
    knee = NAMES.index("l_knee")
    assert initial_angle[knee] > 0.3 and mean_angle[knee] < 0.02
    target = walker(n=90, cycles=3, speed=250.0)
    out = vb.apply(comp, target, 1.0, P({"timing": "none"}))
    literal = vb.apply(comp, target, 1.0, P({"timing": "none", "pose_offset": "initial"}))
    dev = rot.angle_between(out.rotations[:, knee], target.rotations[:, knee]).mean()
    dev_literal = rot.angle_between(literal.rotations[:, knee], target.rotations[:, knee]).mean()
    assert dev < 0.05 < 0.3 < dev_literal


def _rms_step_per_second(clip: Clip, joint: str) -> float:
    j = NAMES.index(joint)
    step = rot.angle_between(clip.rotations[1:, j], clip.rotations[:-1, j])
    return float(np.sqrt(np.mean(step ** 2)) * clip.fps)


def test_speed_in_alpha_removed_counts_a_slowing_once():
    """E = B at half the speed: alpha (theta per frame, eq. 3-4) is 1/2 and eq. 9 doubles the frames.
    Speed removed from alpha (the default), O is T at half the speed; kept, it is slowed twice."""
    b = walker(n=120)
    e = walker(n=240)                    # the same two cycles over twice the time
    comp = vb.estimate(b, e, P({}))
    knee = NAMES.index("l_knee")
    assert comp.value("alpha")[knee] == pytest.approx(0.5, rel=0.01)
    assert comp.frame_ratio == pytest.approx(2.0, rel=0.01)
    target = walker(n=90, cycles=3, speed=250.0)
    once = vb.apply(comp, target, 1.0, P({}))
    twice = vb.apply(comp, target, 1.0, P({"speed_in_alpha": "kept"}))
    assert once.n_frames == twice.n_frames == round(90 * comp.frame_ratio)
    speed_t = _rms_step_per_second(target, "l_knee")
    assert _rms_step_per_second(once, "l_knee") / speed_t == pytest.approx(0.5, rel=0.03)
    assert _rms_step_per_second(twice, "l_knee") / speed_t == pytest.approx(0.25, rel=0.03)
    # without retiming, removing the speed means multiplying by 1: alpha as measured
    still = vb.apply(comp, target, 1.0, P({"timing": "none"}))
    assert still.n_frames == 90
    assert _rms_step_per_second(still, "l_knee") / speed_t == pytest.approx(0.5, rel=0.03)


def test_timing_period_does_not_count_cycles():
    """E holds three cycles where B holds two, at the same speed: the clip durations' ratio (the
    paper's n_E / n_B) is 1.5, the gait periods' 1; timing=period keeps the target's length."""
    b = walker(n=100, cycles=2.0)
    e = walker(n=150, cycles=3.0)
    comp = vb.estimate(b, e, P({}))
    assert comp.extra["eq9_ratio"] == pytest.approx(1.5)
    assert comp.frame_ratio == pytest.approx(1.0, abs=0.01) and comp.extra["timing_from"] == "periods"
    target = walker(n=80, cycles=3)
    assert vb.apply(comp, target, 1.0, P({})).n_frames == 80
    assert vb.apply(comp, target, 1.0, P({"timing": "eq9"})).n_frames == 120
    # a clip without a gait cycle (too short for one and a half): the durations' ratio stands in
    short = walker(n=40, cycles=0.5)
    comp2 = vb.estimate(short, walker(n=60, cycles=0.5), P({}))
    assert comp2.extra["timing_from"] == "durations" and comp2.frame_ratio == pytest.approx(1.5)
    assert comp2.extra["periods"]["neutral"] is None
    # a one-cycle loop's "period" is its length: not a cadence, so the durations stand in
    loop = walker(n=41, cycles=1.0)
    assert vb.estimate(loop, walker(n=100, cycles=2.0), P({})).extra["periods"]["neutral"] is None
    # periods further apart than max_ratio are two different cycles, not a speed change
    fast = walker(n=100, cycles=6.0)                  # cycles 3x shorter, the same clip length
    near = vb.estimate(b, fast, P({}))
    assert near.extra["timing_from"] == "periods" and near.frame_ratio == pytest.approx(1 / 3, rel=0.02)
    far = vb.estimate(b, fast, P({"max_ratio": 2.0}))
    assert far.extra["timing_from"] == "durations" and far.frame_ratio == 1.0



# -- real captures (Bandai Namco dataset-2; skipped without USDEMO_DATA) -----------------------
_D2 = "bandai/dataset-2/dataset-2_{}_{}_001.bvh"


@pytest.mark.parametrize("style", ["exhausted", "elderly", "active", "youthful"])
def test_bandai_walk_styles_onto_the_normal_run(data_file, style):
    neutral = usdemo.read_clip(data_file(_D2.format("walk", "normal")))
    emotional = usdemo.read_clip(data_file(_D2.format("walk", style)))
    target = usdemo.read_clip(data_file(_D2.format("run", "normal")))
    comp = vb.estimate(neutral, emotional, P({}))
    out = vb.apply(comp, target, 1.0, P({}))
    for name in ("alpha", "beta", "gamma"):
        v = comp.value(name)
        assert np.all(np.isfinite(v)) and np.all(v > 0), name
    assert np.all(np.isfinite(out.rotations)) and np.all(np.isfinite(out.translations))
    assert comp.extra["timing_from"] == "periods"   # both walks have a gait period
    n_o = round(comp.frame_ratio * target.n_frames)
    assert out.n_frames == n_o
    # bone lengths: non-root translations exactly the target's (the Bandai ones are constant)
    root = [j for j, p in enumerate(target.skeleton.parents) if p < 0 or target.skeleton.parents[p] < 0]
    bones = np.setdiff1d(np.arange(target.n_joints), root)
    assert np.array_equal(out.translations[:, bones], np.broadcast_to(target.translations[0, bones],
                                                                       (n_o, len(bones), 3)))
    lengths_t = np.linalg.norm(target.world()[0][:, bones] - target.world()[0][:, target.skeleton.parents[bones]], axis=-1)
    lengths_o = np.linalg.norm(out.world()[0][:, bones] - out.world()[0][:, out.skeleton.parents[bones]], axis=-1)
    np.testing.assert_allclose(lengths_o, lengths_t[:1].repeat(n_o, 0), rtol=1e-9, atol=1e-9)
    # joints whose rotation amount changes visibly change; on the timeline of the target
    back = out.resample(target.n_frames)
    alpha = comp.value("alpha")
    moved = rot.angle_between(back.rotations, target.rotations).max(axis=0)
    for j in np.flatnonzero(np.abs(alpha - 1.0) > 0.05):
        assert moved[j] > 1e-3, target.joints[j]
    # the static top root and the End Sites stay as they are
    for j, name in enumerate(target.joints):
        if name == "joint_Root" or name.endswith("_End"):
            assert moved[j] < 1e-9, name
