"""The usdemo-fourier plugin (plugins/usdemo-fourier): cycle detection, the component's known
values on synthetic chains, apply at intensity 0/0.5/1, non-periodic input, joint renaming,
the component file, and the CLI (extract/apply/transfer --estimator fourier) on real data."""
from __future__ import annotations


import numpy as np
import pytest

import usdemo
from usdemo import rotations as rot
from usdemo import testing
from usdemo.cli import main
from usdemo.component.file import load_component, save_component
from usdemo.errors import InputError, UsdemoError
from usdemo.plugins import get_host



def _modules():
    from usdemo_fourier import estimator, period
    return estimator, period


def P(overrides):
    """The params the host would hand the estimator for ``overrides``: every one, typed."""
    from usdemo_fourier import SPEC
    return SPEC.resolve(overrides)


DETECT = {"min_period": 0.25, "max_period": 4.0, "min_periodicity": 0.6}


def _lean(clip):
    """(J,) posture about X in degrees: the mean rotation of the clip's fitted series."""
    from usdemo_fourier import series
    _, period = _modules()
    fit = series.fit(clip, period.detect_cycle(clip, **DETECT), 3)
    return testing.rotation_angles(clip.replace(rotations=np.broadcast_to(fit.mean, (1,) + fit.mean.shape),
                                                translations=clip.translations[:1]))[0]


def _pair(**emotional):
    neutral = dict(n_frames=151, period=1.1, amplitude=[5.0, 30.0, 20.0], harmonic2=[0.0, 5.0, 2.0],
                   speed=100.0, bob=2.0)
    b = testing.swinging_chain(**neutral)
    e = testing.swinging_chain(**{**neutral, **emotional})
    return b, e


# -- cycles --------------------------------------------------------------------------------
@pytest.mark.parametrize("period_s, fps", [(1.1, 30.0), (0.8, 120.0), (1.37, 24.0)])
def test_detects_the_period_to_a_fraction_of_a_frame(period_s, fps):
    _, period = _modules()
    clip = testing.swinging_chain(n_frames=int(4.2 * period_s * fps), fps=fps, period=period_s,
                                  phase=[0.0, 0.3, 1.0], harmonic2=[0.0, 8.0, 3.0])
    cycle = period.detect_cycle(clip, **DETECT)
    assert cycle.period == pytest.approx(period_s * fps, rel=2e-3)
    assert cycle.score > 0.99


def test_reports_the_cycle_not_half_or_twice_it():
    _, period = _modules()
    # a strong second harmonic makes the half period resemble a repeat; five cycles make
    # twice the period a repeat too: the fundamental must win
    clip = testing.swinging_chain(n_frames=166, period=1.1, amplitude=20.0, harmonic2=30.0)
    assert period.detect_cycle(clip, **DETECT).period == pytest.approx(33.0, rel=2e-3)


def test_a_single_loop_is_a_cycle():
    _, period = _modules()
    clip = testing.swinging_chain(n_frames=31, period=1.0)     # frame 30 repeats frame 0
    cycle = period.detect_cycle(clip, **DETECT)
    assert cycle.period == pytest.approx(30.0, abs=1e-6) and cycle.score == pytest.approx(1.0)


def _bow(n_frames=150):
    """Down and back up once, from rest to rest: not periodic."""
    clip = testing.swinging_chain(n_frames=n_frames, amplitude=0.0, path="bow.bvh")
    t = np.linspace(0.0, 1.0, n_frames)
    angle = np.radians(60.0) * np.sin(np.pi * t) ** 2               # (F,)
    q = np.zeros((n_frames, clip.n_joints, 4))
    q[..., 0] = np.sin(angle / 2)[:, None]
    q[..., 3] = np.cos(angle / 2)[:, None]
    return clip.replace(rotations=q)


def test_non_periodic_input_is_refused_saying_so():
    estimator, _ = _modules()
    walk = testing.swinging_chain(n_frames=151)
    with pytest.raises(InputError) as err:
        estimator.estimate(walk, _bow(), P({}))
    assert "not periodic" in err.value.message and "variance-bbox" in err.value.message
    assert err.value.path == "bow.bvh"
    with pytest.raises(InputError, match="static pose"):
        estimator.estimate(walk, testing.swinging_chain(amplitude=0.0), P({}))
    with pytest.raises(InputError, match="never repeats"):                          # 0.8 cycles
        estimator.estimate(walk, testing.swinging_chain(n_frames=25, period=1.0), P({}))
    with pytest.raises(InputError, match="cannot hold 1.5 cycles"):                # 0.3 cycles
        estimator.estimate(walk, testing.swinging_chain(n_frames=10, period=1.0), P({}))
    # shorter than 1.5 x min_period: the message said "1.5 cycles of 0.25-0.0333 s"
    with pytest.raises(InputError, match=r"1.5 cycles of even the shortest period searched \(min_period 0.25 s\)"):
        estimator.estimate(walk, testing.swinging_chain(n_frames=4, period=1.0), P({}))


# -- the component -------------------------------------------------------------------------
def test_component_holds_the_known_differences():
    estimator, _ = _modules()
    b, e = _pair(n_frames=171, period=1.3, amplitude=[5.0, 45.0, 10.0], posture=[0.0, 10.0, -5.0],
                 speed=60.0, bob=1.0)
    c = estimator.estimate(b, e, P({}))
    assert c.estimator == "fourier" and c.joints == b.joints
    k = 3
    assert c.values["delta_coeffs"].shape == (3, k + 1, 2, 3)
    assert c.values["delta_translation_coeffs"].shape == (3, k + 1, 2, 3)
    assert c.values["delta_posture"].shape == (3, 3)
    # posture: +10 and -5 degrees about X on J1, J2 (the root's posture is unchanged)
    np.testing.assert_allclose(np.degrees(c.values["delta_posture"][:, 0]), [0.0, 10.0, -5.0], atol=0.05)
    np.testing.assert_allclose(c.values["delta_posture"][:, 1:], 0.0, atol=1e-9)
    # fundamental amplitude about X, in the phase-aligned frame (the phase reference is J1):
    # J1 30 -> 45, J2 20 -> 10 (both swing in phase with J1, so the change is on the cosine)
    fund = np.degrees(c.values["delta_coeffs"][:, 1, :, 0])
    np.testing.assert_allclose(fund[1:], [[15.0, 0.0], [-10.0, 0.0]], atol=0.05)
    # the second harmonic is the same in both: no difference
    np.testing.assert_allclose(np.degrees(c.values["delta_coeffs"][:, 2]), 0.0, atol=0.05)
    assert c.extra["frequency_ratio"] == pytest.approx(1.1 / 1.3, rel=2e-3)
    assert c.frame_ratio == pytest.approx(1.3 / 1.1, rel=2e-3)
    np.testing.assert_array_equal(c.values["animated_translation"], [1.0, 0.0, 0.0])
    assert c.values["speed_ratio"][0] == pytest.approx(0.6, rel=1e-3)
    # the root bobs twice a cycle: 2 -> 1 units on the aligned second harmonic's Y
    bob = c.values["delta_translation_coeffs"][0, 2, :, 1]
    assert np.hypot(*bob) == pytest.approx(1.0, abs=0.02)
    # B's fundamentals at the phase origin: J1 (the largest swing) peaks there, a pure cosine
    ref = c.values["reference_fundamental"]
    assert ref.shape == (3, 2, 3) and c.extra["phase_joint"] == "J1"
    np.testing.assert_allclose(np.degrees(ref[:, :, 0]), [[5.0, 0.0], [30.0, 0.0], [20.0, 0.0]], atol=0.05)


def test_apply_at_intensity_zero_gives_the_target_back():
    estimator, _ = _modules()
    b, e = _pair(period=1.3, amplitude=[5.0, 45.0, 10.0], posture=[0.0, 10.0, -5.0])
    c = estimator.estimate(b, e, P({}))
    target = testing.swinging_chain(n_frames=100, period=0.7, amplitude=[3.0, 40.0, 25.0], speed=300.0)
    out = estimator.apply(c, target, 0.0, P({}))          # the estimator's own path, no shortcut
    testing.assert_clips_close(out, target, rotation_atol=1e-7, translation_atol=1e-9)


def test_apply_to_the_neutral_gives_the_emotional():
    estimator, _ = _modules()
    b, e = _pair(period=1.3, amplitude=[5.0, 45.0, 10.0], posture=[0.0, 10.0, -5.0], speed=60.0)
    out = estimator.apply(estimator.estimate(b, e, P({})), b, 1.0, P({}))
    assert out.n_frames == b.n_frames and out.fps == b.fps
    # both start in phase, so the whole output follows E frame by frame
    np.testing.assert_array_less(rot.angle_between(out.rotations, e.rotations), np.radians(0.05))
    np.testing.assert_allclose(out.translations[:, 0], e.translations[:, 0], atol=0.05)


def test_half_intensity_is_halfway():
    estimator, period = _modules()
    b, e = _pair(period=1.3, amplitude=[5.0, 45.0, 10.0], posture=[0.0, 10.0, -5.0])
    half = estimator.apply(estimator.estimate(b, e, P({})), b, 0.5, P({}))
    p = period.detect_cycle(half, **DETECT).period
    assert p == pytest.approx(33.0 * np.sqrt(1.3 / 1.1), rel=5e-3)   # frequency ratio ** 0.5
    assert _lean(half)[1] == pytest.approx(5.0, abs=0.1)               # half the 10 degree lean
    from usdemo_fourier import series
    c = series.fit(half, period.detect_cycle(half, **DETECT), 3).rot_coeffs
    amplitude = np.degrees(np.hypot(c[:, 1, 0, 0], c[:, 1, 1, 0]))
    np.testing.assert_allclose(amplitude, [5.0, 37.5, 15.0], atol=0.1)   # halfway from B to E


def test_params_are_checked():
    estimator, _ = _modules()
    b, e = _pair()
    with pytest.raises(UsdemoError, match="harmonics=17 is too many"):
        estimator.estimate(b, e, P({"harmonics": 17}))
    with pytest.raises(UsdemoError, match=r"estimator 'fourier' parameter harmonics=2.5: expected an integer >= 1"):
        P({"harmonics": 2.5})
    with pytest.raises(UsdemoError, match="estimator 'fourier' has no parameter 'harmonic'"):  # once silently dropped
        P({"harmonic": 4})
    assert type(P({"cycles": "4"})["cycles"]) is int                       # once 4.0
    with pytest.raises(UsdemoError, match=r"^estimator .fourier. parameter min_period=2.0: must be below max_period=1.0 \(seconds\)$"):
        estimator.estimate(b, e, P({"min_period": 2.0, "max_period": 1.0}))
    c = estimator.estimate(b, e, P({"harmonics": 3, "cycles": 2}))
    assert c.values["delta_coeffs"].shape[1] == 4 and c.params["cycles"] == 2
    assert c.extra["cycles_neutral"] == pytest.approx(2.0, abs=0.05)


def test_keeps_the_estimator_contract():
    """usdemo.testing.check_estimator: its params round-trip from --param text, typed; its
    component is labelled fourier/1 over the neutral's joints; apply keeps the target's joints."""
    from usdemo_fourier import SPEC
    b, e = _pair(period=1.3, amplitude=[5.0, 45.0, 10.0])
    target = testing.swinging_chain(n_frames=100, period=0.7, amplitude=[3.0, 40.0, 25.0])
    component, out = testing.check_estimator(SPEC, b, e, target, params={"cycles": "1"})
    assert component.params["cycles"] == 1 and type(component.params["cycles"]) is int
    assert out.n_frames == target.n_frames


# -- through usdemo's API: the host, joint matching, the component file ------------------------
def test_registered_through_its_entry_point():
    reg = next(r for r in get_host().records["estimator"] if r.name == "fourier")
    assert (reg.plugin, reg.distribution) == ("fourier", "usdemo-fourier")
    assert reg.record.default_params["harmonics"] == 3 and reg.record.params["harmonics"].kind == "int"


def test_api_transfer_to_a_target_with_other_joint_names(tmp_path):
    b, e = _pair(period=1.3, amplitude=[5.0, 45.0, 10.0], posture=[0.0, 10.0, -5.0])
    target = testing.swinging_chain(n_frames=100, period=0.7, names=["root", "j_1", "j2"])
    c = usdemo.extract(b, e, estimator="fourier")
    out = usdemo.apply(c, target, 1.0)                  # loose names: Root~root, J1~j_1, J2~j2
    np.testing.assert_allclose(_lean(out) - _lean(target), [0.0, 10.0, -5.0], atol=0.1)
    path = save_component(c, tmp_path / "c.emotion.usda")
    again = usdemo.apply(load_component(path), target, 1.0)
    testing.assert_clips_close(again, out, rotation_atol=1e-6, translation_atol=1e-6)


# -- the CLI ---------------------------------------------------------------------------------
def test_cli_extract_apply_transfer_with_fourier(tmp_path, capsys):
    b, e = _pair(period=1.3, amplitude=[5.0, 45.0, 10.0], posture=[0.0, 10.0, -5.0])
    target = testing.swinging_chain(n_frames=100, period=0.7, speed=300.0)
    paths = {}
    for name, clip in (("b", b), ("e", e), ("t", target)):
        paths[name] = str(usdemo.write_clip(clip, tmp_path / f"{name}.usda"))
    comp = str(tmp_path / "c.emotion.usda")
    assert main(["extract", "--neutral", paths["b"], "--emotional", paths["e"], "--estimator", "fourier",
                 "--param", "harmonics=4", "-o", comp]) == 0
    assert load_component(comp).values["delta_coeffs"].shape == (3, 5, 2, 3)
    assert main(["apply", comp, paths["t"], "-o", str(tmp_path / "o1.usda")]) == 0
    assert main(["transfer", "--neutral", paths["b"], "--emotional", paths["e"], paths["t"],
                 "--estimator", "fourier", "--param", "harmonics=4", "-o", str(tmp_path / "o2.usda")]) == 0
    capsys.readouterr()
    for name in ("o1.usda", "o2.usda"):
        testing.assert_valid_layer(tmp_path / name)
    o1, o2 = usdemo.read_clip(tmp_path / "o1.usda"), usdemo.read_clip(tmp_path / "o2.usda")
    testing.assert_clips_close(o1, o2, rotation_atol=1e-5, translation_atol=1e-4)
    np.testing.assert_allclose(_lean(o1) - _lean(target), [0.0, 10.0, -5.0], atol=0.1)


def test_cli_non_periodic_input_is_one_line_exit_1(tmp_path, capsys):
    b = usdemo.write_clip(testing.swinging_chain(n_frames=151), tmp_path / "b.usda")
    bow = usdemo.write_clip(_bow(), tmp_path / "bow.usda")
    out = tmp_path / "o.usda"
    assert main(["transfer", "--neutral", str(b), "--emotional", str(bow), str(b),
                 "--estimator", "fourier", "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("usdemo: error: ") and "not periodic" in err[0]
    assert "bow.usda" in err[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["b.usda", "bow.usda"]


# -- real captures ---------------------------------------------------------------------------------
D2 = "bandai/dataset-2/dataset-2_{}.bvh"


def test_real_walk_exhausted_onto_run(data_file, tmp_path, capsys):
    b, e, t = (data_file(D2.format(n)) for n in ("walk_normal_001", "walk_exhausted_001", "run_normal_001"))
    comp, out = tmp_path / "tired.emotion.usda", tmp_path / "tired_run.usda"
    assert main(["transfer", "--neutral", str(b), "--emotional", str(e), str(t), "--estimator", "fourier",
                 "--component-out", str(comp), "-o", str(out)]) == 0
    capsys.readouterr()
    testing.assert_valid_layer(out)
    c = load_component(comp)
    # a stride of a walk is about a second; the exhausted walk is slower (dataset-2 walks travel)
    assert 0.9 < c.extra["period_neutral_s"] < 1.4 and 0.9 < c.extra["period_emotional_s"] < 1.6
    assert c.extra["frequency_ratio"] < 1.0
    hips = c.joints.index("Hips")
    assert c.values["animated_translation"][hips] == 1.0 and 0.5 < c.values["speed_ratio"][hips] < 1.0
    run, tired_run = usdemo.read_clip(t), usdemo.read_clip(out)
    assert tired_run.n_frames == run.n_frames and tired_run.joints == run.joints
    # the posture change is carried over: the target's mean pose moves by the pair's change
    pair = np.degrees(np.linalg.norm(c.values["delta_posture"], axis=-1))
    from usdemo_fourier import tangent
    moved = np.degrees(rot.angle_between(tangent.karcher_mean(np.asarray(tired_run.rotations)),
                                         tangent.karcher_mean(np.asarray(run.rotations))))
    big = pair > 3.0
    assert big.any() and np.all(np.abs(moved[big] - pair[big]) < 0.5 * pair[big])


def test_real_self_transfer_moves_the_neutral_towards_the_emotional(data_file):
    est, _ = _modules()
    from usdemo_fourier import tangent
    b = usdemo.read_clip(data_file(D2.format("walk_normal_002")))
    e = usdemo.read_clip(data_file(D2.format("walk_exhausted_002")))
    out = est.apply(est.estimate(b, e, P({})), b, 1.0, P({}))

    def posture(c):
        return tangent.karcher_mean(np.asarray(c.rotations))

    before = rot.angle_between(posture(b), posture(e)).mean()
    after = rot.angle_between(posture(out), posture(e)).mean()
    assert after < 0.25 * before


def test_real_non_periodic_and_loop_clips(data_file):
    est, period = _modules()
    bow = usdemo.read_clip(data_file("bandai/dataset-1/dataset-1_bow_normal_001.bvh"))
    with pytest.raises(InputError, match="not periodic"):
        period.detect_cycle(bow, **DETECT)
    loop = usdemo.read_clip(data_file("bandai/dataset-1/dataset-1_walk_normal_002.bvh"))
    assert period.detect_cycle(loop, **DETECT).period == pytest.approx(30.0, abs=0.01)


def test_usdemo_evaluate_judges_fourier(data_dir, data_file, tmp_path, capsys):
    from usdemo.evaluate.runner import default_estimators
    assert "fourier" in default_estimators()
    for n in ("walk_normal_001", "walk_exhausted_001", "run_normal_001", "run_exhausted_001",
              "run_exhausted_002"):
        data_file(D2.format(n))
    cases = tmp_path / "cases.toml"
    cases.write_text(f"""
data_root = "{data_dir}"
[[case]]
name = "walk-run-exhausted"
group = "walk -> run"
relation = "other"
style = "exhausted"
B = "{D2.format('walk_normal_001')}"
E = "{D2.format('walk_exhausted_001')}"
T = "{D2.format('run_normal_001')}"
G = ["{D2.format('run_exhausted_001')}", "{D2.format('run_exhausted_002')}"]
""", encoding="utf-8")
    out = tmp_path / "report"
    assert main(["evaluate", str(cases), "--estimator", "fourier", "-o", str(out), "--no-plots",
                 "--no-dtw"]) == 0
    capsys.readouterr()
    report = (out / "report.md").read_text(encoding="utf-8")
    row = next(line for line in report.splitlines() if line.startswith("| fourier |"))
    assert "nan" not in row.lower()
    csv = (out / "results.csv").read_text(encoding="utf-8")
    assert "fourier" in csv


def test_procedural_humanoid_tired_walk_onto_run():
    estimator, period = _modules()
    from usdemo import samples
    walk, tired, run = testing.humanoid_clips(n_cycles=3)
    c = estimator.estimate(walk, tired, P({}))
    cadence = samples.TIRED_WALK.cadence / samples.NEUTRAL_WALK.cadence
    assert c.extra["frequency_ratio"] == pytest.approx(cadence, rel=5e-3)
    out = estimator.apply(c, run, 1.0, P({}))
    assert out.n_frames == run.n_frames
    # the run's cadence slows by the walk's ratio
    p = period.detect_cycle(out, **DETECT).period / out.fps
    assert 1.0 / p == pytest.approx(samples.NEUTRAL_RUN.cadence * cadence, rel=1e-2)
    # and the trunk leans forward by what the tired walk adds (16 - 3 degrees, which the
    # samples split 15 % on the hips and 85 % over the three spine joints)
    trunk = [walk.joints.index(j) for j in ("Hips", "Spine", "Spine1", "Spine2")]
    lean = np.degrees(c.values["delta_posture"][trunk, 0])
    assert lean.sum() == pytest.approx(samples.TIRED_WALK.lean - samples.NEUTRAL_WALK.lean, abs=0.05)
    np.testing.assert_allclose(np.degrees(c.values["delta_posture"][trunk, 1:]), 0.0, atol=0.05)


def test_clips_at_different_frame_rates():
    estimator, period = _modules()
    from usdemo import samples
    b = samples.neutral_walk(n_cycles=3)                 # 30 fps
    e = samples.tired_walk(n_cycles=3, fps=60.0)
    t = samples.neutral_run(n_cycles=3, fps=24.0)
    c = estimator.estimate(b, e, P({}))
    ratio = samples.TIRED_WALK.cadence / samples.NEUTRAL_WALK.cadence
    assert c.extra["frequency_ratio"] == pytest.approx(ratio, rel=1e-4)   # in Hz, not frames
    out = estimator.apply(c, t, 1.0, P({}))
    assert out.fps == 24.0 and out.n_frames == t.n_frames
    cadence = out.fps / period.detect_cycle(out, **DETECT).period
    assert cadence == pytest.approx(samples.NEUTRAL_RUN.cadence * ratio, rel=1e-3)


def test_target_phase_comes_from_all_joints_not_one():
    estimator, period = _modules()
    from usdemo_fourier import series
    b = testing.swinging_chain(n_frames=151, amplitude=[5.0, 30.0, 20.0])
    e = testing.swinging_chain(n_frames=151, amplitude=[5.0, 30.0, 30.0])   # J2 swings 10 more
    c = estimator.estimate(b, e, P({}))
    assert c.extra["phase_joint"] == "J1"
    # a target whose J1 (B's biggest swing) does not move, starting at another phase
    t = testing.swinging_chain(n_frames=120, period=0.8, amplitude=[5.0, 0.0, 20.0], phase=1.0)
    out = estimator.apply(c, t, 1.0, P({}))
    fit = series.fit(out, period.detect_cycle(out, **DETECT), 3).rot_coeffs
    amplitude = np.degrees(np.hypot(fit[:, 1, 0, 0], fit[:, 1, 1, 0]))
    np.testing.assert_allclose(amplitude, [5.0, 0.0, 30.0], atol=0.1)       # added in phase


# -- periodic stretches: gestures --------------------------------------------------------------
def _wave(*, period=0.5, amplitude=20.0, lift=80.0, rest=1.0, lifting=0.6, waving=4.0, fps=30.0, path=None):
    """Arms at rest, lifted, waved (J1 and J2 swing about X), lowered, at rest: only the middle repeats.

    Returns the clip and the (start, stop) frames of the waving stretch."""
    t_up, t_wave = rest, rest + lifting
    t_down, t_end = t_wave + waving, t_wave + waving + lifting
    n = int(round((t_end + rest) * fps)) + 1
    t = np.arange(n) / fps
    ramp = np.clip(np.minimum((t - t_up) / lifting, (t_end - t) / lifting), 0.0, 1.0)
    ramp = 0.5 - 0.5 * np.cos(np.pi * ramp)                              # smooth lift and lowering
    waving_now = (t >= t_wave) & (t < t_down)
    swing = np.where(waving_now, amplitude * np.sin(2 * np.pi * (t - t_wave) / period), 0.0)
    angles = np.stack([np.zeros(n), lift * ramp + swing, 0.5 * swing], axis=1)   # (F, 3) degrees
    clip = testing.swinging_chain(n_frames=n, fps=fps, amplitude=0.0, path=path)
    half = np.radians(angles) / 2
    q = np.zeros((n, 3, 4))
    q[..., 0], q[..., 3] = np.sin(half), np.cos(half)
    return clip.replace(rotations=q), (int(np.ceil(t_wave * fps)), int(np.ceil(t_down * fps)))


def test_the_waving_stretch_of_a_gesture_is_found():
    _, period = _modules()
    clip, (start, stop) = _wave(period=0.5)
    lifted = int(np.ceil(clip.fps * 1.0))   # the lift starts after 1 s at rest, the lowering ends 1 s before the end
    # in the poses, lifting the arms is a bump whose own autocorrelation pulls the peak off the
    # cycle (13 frames, not 15); in the changes it is small
    whole = period._repeating_cycle(clip, period.detrend(period.pose_signal(clip)), **DETECT)
    assert whole.period < 14.0
    cycle = period.detect_cycle(clip, **DETECT)
    assert cycle.period == pytest.approx(15.0, rel=1e-2)
    # the stretch is the moving part: lift, wave and lowering, not the rest before and after
    a, b = cycle.span(clip.n_frames)
    assert lifted - 0.5 * cycle.period <= a < start and stop < b <= clip.n_frames - lifted + 0.5 * cycle.period
    assert cycle.score >= DETECT["min_periodicity"]
    # a slow wave too (4.6 cycles; the lifts bias it by a few per cent)
    assert period.detect_cycle(_wave(period=1.3, waving=6.0)[0], **DETECT).period == pytest.approx(39.0, rel=0.05)


def test_a_gait_keeps_its_whole_clip_cycle():
    _, period = _modules()
    clip = testing.swinging_chain(n_frames=151, period=1.1)
    cycle = period.detect_cycle(clip, **DETECT)
    assert (cycle.start, cycle.stop) == (0, None) and cycle.span(151) == (0, 151)
    # standing still for two seconds before the first step: the stretch starts with the walking
    # (to within the one period its windows span)
    still = np.repeat(np.asarray(clip.rotations)[:1], 60, axis=0)
    standing = clip.replace(rotations=np.concatenate([still, np.asarray(clip.rotations)]),
                            translations=np.concatenate([np.repeat(np.asarray(clip.translations)[:1], 60, axis=0),
                                                         np.asarray(clip.translations)]))
    cycle = period.detect_cycle(standing, **DETECT)
    assert cycle.period == pytest.approx(33.0, rel=2e-3)
    assert 60 - 33 <= cycle.start <= 60 and cycle.stop is None


def test_one_shot_motion_is_refused_with_the_numbers():
    _, period = _modules()
    clip, _ = _wave(waving=0.0, rest=1.5)   # lift the arms and lower them: no repeat
    with pytest.raises(InputError) as err:
        period.detect_cycle(clip, **DETECT)
    msg = err.value.message
    assert msg.startswith(f"clip is not periodic: neither the whole clip nor any stretch of it repeats "
                          f"({clip.n_frames} frames, {clip.duration:.3g} s; whole clip: ")
    assert "stretch holding 2 cycles" in msg and "variance-bbox" in msg
    bow = _bow()
    with pytest.raises(InputError, match="neither the whole clip nor any stretch of it repeats"):
        period.detect_cycle(bow, **DETECT)


def test_a_wave_pair_onto_another_wave_changes_only_the_waving():
    estimator, period = _modules()
    b, _ = _wave(period=0.5, amplitude=20.0)
    e, _ = _wave(period=0.6, amplitude=30.0, lift=70.0)          # slower, wider, lower arms
    t, (start, stop) = _wave(period=0.5, amplitude=20.0, rest=1.5)
    c = estimator.estimate(b, e, P({}))
    assert c.extra["frequency_ratio"] == pytest.approx(0.5 / 0.6, rel=1e-2)
    assert c.extra["periodic_span_neutral_s"][1] - c.extra["periodic_span_neutral_s"][0] > 3.0
    # the arms are 10 degrees lower while waving; the stretch also holds the lift and lowering,
    # where the two differ less, so the posture change is between
    assert -10.5 < np.degrees(c.values["delta_posture"][1, 0]) < -4.0
    out = estimator.apply(c, t, 1.0, P({}))
    assert out.n_frames == t.n_frames
    # standing at rest a cycle and more away from the waving: T exactly as it was (float precision)
    p = period.detect_cycle(t, **DETECT)
    a, z = p.span(t.n_frames)
    far = np.r_[0:max(0, a - int(np.ceil(p.period)) - 1), min(t.n_frames, z + int(np.ceil(p.period)) + 1):t.n_frames]
    assert len(far) > 20
    np.testing.assert_allclose(rot.angle_between(np.asarray(out.rotations)[far], np.asarray(t.rotations)[far]),
                               0.0, atol=1e-9)
    # while waving: E's wave (30 degrees about the lifted pose 70, at 0.6 s)
    cycle = period.detect_cycle(out, **DETECT)
    assert cycle.period / out.fps == pytest.approx(0.6, rel=0.05)
    def lift(clip):  # J1's angle about X, degrees, in (-180, 180]
        q = np.asarray(clip.rotations)[:, 1]
        return (np.degrees(2 * np.arctan2(q[:, 0], q[:, 3])) + 180.0) % 360.0 - 180.0
    waving = lift(out)[start + 20:stop - 20]
    assert (waving.max() - waving.min()) / 2 == pytest.approx(30.0, rel=0.1)     # T's 20 became E's 30
    assert 70.0 < waving.mean() < 80.0 - 3.0        # T's 80 lowered towards E's 70
    # intensity 0 and E = B give T back
    for o in (estimator.apply(c, t, 0.0, P({})), estimator.apply(estimator.estimate(b, b, P({})), t, 1.0, P({}))):
        np.testing.assert_allclose(rot.angle_between(np.asarray(o.rotations), np.asarray(t.rotations)), 0.0,
                                   atol=1e-9)
        np.testing.assert_allclose(o.translations, t.translations, atol=1e-9)


def _arm_frequency(clip) -> float:
    """Dominant frequency (Hz, 0.25-4) of the four joints that move most, over the clip's middle 60 %:
    an estimate independent of the autocorrelation."""
    _, period = _modules()
    x = period.pose_signal(clip).reshape(clip.n_frames, -1, 3)
    top = np.argsort(x.var(axis=0).sum(-1))[::-1][:4]
    a, b = int(0.2 * clip.n_frames), int(0.8 * clip.n_frames)
    seg = x[a:b, top].reshape(b - a, -1)
    spec = (np.abs(np.fft.rfft(seg - seg.mean(0), n=4096, axis=0)) ** 2).sum(1)
    freqs = np.fft.rfftfreq(4096, 1 / clip.fps)
    ok = (freqs > 0.25) & (freqs < 4)
    return float(freqs[ok][np.argmax(spec[ok])])


STYLES2 = ("active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful")


@pytest.mark.parametrize("style", STYLES2)
def test_real_waves_are_periodic(data_file, style):
    _, period = _modules()
    clip = usdemo.read_clip(data_file(D2.format(f"wave-both-hands_{style}_001")))
    cycle = period.detect_cycle(clip, **DETECT)
    assert cycle.period / clip.fps == pytest.approx(1.0 / _arm_frequency(clip), rel=0.08)
    a, b = cycle.span(clip.n_frames)
    assert (b - a) / cycle.period >= period.SPAN_CYCLES and (b - a) >= 0.6 * clip.n_frames


@pytest.mark.parametrize("style", STYLES2)
def test_real_raise_up_both_hands_is_refused_as_one_shot(data_file, style):
    _, period = _modules()
    clip = usdemo.read_clip(data_file(D2.format(f"raise-up-both-hands_{style}_001")))
    with pytest.raises(InputError) as err:
        period.detect_cycle(clip, **DETECT)
    assert err.value.message.startswith("clip is not periodic: neither the whole clip nor any stretch of it "
                                        f"repeats ({clip.n_frames} frames")


def test_real_wave_pair_onto_another_take(data_file):
    est, period = _modules()
    b = usdemo.read_clip(data_file(D2.format("wave-both-hands_normal_001")))
    e = usdemo.read_clip(data_file(D2.format("wave-both-hands_elderly_001")))
    t = usdemo.read_clip(data_file(D2.format("wave-both-hands_normal_002")))
    c = est.estimate(b, e, P({}))
    # the elderly wave is slower: 1.3 s against 0.48 s a cycle
    assert c.extra["period_neutral_s"] == pytest.approx(0.48, abs=0.03)
    assert c.extra["period_emotional_s"] == pytest.approx(1.29, abs=0.05)
    out = est.apply(c, t, 1.0, P({}))
    assert out.n_frames == t.n_frames
    # the output waves at the elderly pace: T's 0.52 s a cycle divided by the frequency ratio
    # (what T's own series do not hold stays at T's pace, so not exactly)
    p_out = period.detect_cycle(out, **DETECT).period / out.fps
    p_t = period.detect_cycle(t, **DETECT).period / t.fps
    assert p_out == pytest.approx(p_t / c.extra["frequency_ratio"], rel=0.15) and p_out > 2.5 * p_t
