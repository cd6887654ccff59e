"""The relation-aware estimator: relation measure, weights, phase-aligned profiles, invariants."""
from __future__ import annotations

import numpy as np
import pytest

from usdemo import api
from usdemo import rotations as rot
from usdemo.clip import Clip
from usdemo.errors import UsdemoError
from usdemo.estimators.relation_aware import phase, plugin as ra, profile, relation, synthesis, tangent
from usdemo.metrics import plausibility
from usdemo.plugins import get_host

D2 = "bandai/dataset-2/dataset-2_{}_{}_{:03d}.bvh"
_READ: dict[str, Clip] = {}


@pytest.fixture
def take(data_file):
    """take(content, style, k): a dataset-2 clip, read once per module."""
    def read(content: str, style: str, k: int) -> Clip:
        key = D2.format(content, style, k)
        if key not in _READ:
            _READ[key] = api.read_clip(data_file(key))
        return _READ[key]
    return read


def test_registered_with_its_defaults():
    spec = get_host().by_name("estimator", ra.NAME)
    assert spec is ra.SPEC and spec.params == ra.PARAMS and spec.min_frames == 3
    assert spec.default_params["relation"] == -1.0 and spec.params["harmonics"].kind == "int"


def test_weights_run_from_the_base_to_full_strength():
    p = ra.SPEC.resolve()
    assert synthesis.weights(1.0, p) == {k: 1.0 for k in synthesis.PARTS}
    w0 = synthesis.weights(0.0, p)
    assert w0 == {k: p[f"{k}_base"] for k in synthesis.PARTS}
    w = synthesis.weights(0.5, p)
    assert all(w0[k] <= w[k] <= 1.0 for k in w) and w["shape"] == pytest.approx(0.5 * (1 + p["shape_base"]))


def test_relation_is_continuous_and_flat_at_both_ends():
    r = [relation.relation_of(d, 0.7) for d in (0.0, 0.14, 0.35, 0.7, 1.4, 2.0)]
    assert r[0] == 1.0 and r[1] > 0.99 and r[2] > 0.9 and r[3] == pytest.approx(0.5) and r[4] < 0.06
    assert all(a > b for a, b in zip(r, r[1:]))
    assert relation.relation_of(float("nan"), 0.7) == 0.0
    assert [relation.label(x) for x in (0.95, 0.6, 0.3, 0.2)] == \
        ["same action", "related action", "loosely related", "other action"]


def test_same_neutral_and_emotional_gives_the_target_exactly(clips):
    b, _, t = clips
    c = api.extract(b, b, estimator=ra.NAME)
    assert c.frame_ratio == 1.0
    np.testing.assert_array_equal(c.value("profile_neutral"), c.value("profile_emotional"))
    o = api.apply(c, t)
    np.testing.assert_array_equal(o.rotations, t.rotations)
    np.testing.assert_array_equal(o.translations, t.translations)


def test_intensity_zero_is_the_target(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=ra.NAME)
    assert ra.apply(c, t, 0.0, ra.SPEC.resolve()) is t
    assert api.apply(c, t, intensity=0.0) is t


def test_swing_twist_round_trip_and_the_bone_ignores_twist(clips):
    b = clips[0]
    axes = tangent.bone_axes(b)
    ref = rot.mean_rotation(b.rotations, axis=0)
    sw, a = tangent.swing_twist(b.rotations, axes, ref)
    back = rot.compose_unit(ref[None], rot.compose_unit(sw, tangent.twist(a, axes)))
    assert float(np.max(rot.angle_between(back, b.rotations))) < 1e-7
    # the swing turns each bone exactly as the whole rotation does
    np.testing.assert_allclose(rot.rotate(rot.compose_unit(ref[None], sw), axes[None]), rot.rotate(b.rotations, axes[None]), atol=1e-9)
    m, e = tangent.split(sw)
    assert float(np.max(rot.angle_between(tangent.rebuild(e, m), sw))) < 1e-7


def test_cycle_phase_of_a_sinusoid_and_the_shift_back():
    f = np.arange(400)
    period = 40.0
    w = 2 * np.pi * f / period
    x = np.stack([np.cos(w), np.sin(w), 0.3 * np.cos(2 * w)], axis=1)
    plane = phase.cycle_plane(x, period)
    u, rho = phase.cycle_phase(x, plane, period)
    assert np.all(np.diff(u) >= 0)
    assert (u[-1] - u[0]) == pytest.approx((len(f) - 1) / period, abs=0.2)
    assert np.median(np.diff(u)) == pytest.approx(1 / period, rel=0.05)
    # a copy a quarter cycle late is found a quarter cycle off by the profile shift
    coef = profile.fit(x, u, "cycle", 3)
    late = profile.fit(x, u + 0.25, "cycle", 3)
    assert abs(profile.best_shift(late, coef) - 0.25) < 0.02
    aligned = profile.aligned_fit(x, u + 0.25, "cycle", 3, np.ones(len(f)), coef)
    np.testing.assert_allclose(aligned, coef, atol=0.05)


def test_progress_does_not_advance_while_still():
    x = np.concatenate([np.zeros((10, 2)), np.linspace(0, 1, 20)[:, None] * [1.0, 0.0], np.ones((10, 2)) * [1, 0]])
    u = phase.progress(x)
    assert u[0] == 0.0 and u[-1] == 1.0 and np.all(u[:10] == 0.0) and np.all(u[-10:] == 1.0)


def test_bad_params_and_foreign_components(clips):
    b, e, t = clips
    with pytest.raises(UsdemoError, match="parameter d_half=0: expected a number > 0"):
        api.extract(b, e, estimator=ra.NAME, params={"d_half": 0})
    with pytest.raises(UsdemoError, match="expected one of"):
        ra.SPEC.resolve({"phase": "spiral"})
    c = api.extract(b, e, estimator="posture-amplitude")
    with pytest.raises(UsdemoError, match="posture-amplitude"):
        api.apply(c, t, estimator=ra.NAME)


# -- real data ------------------------------------------------------------------------------------
def _relation(take, b, t) -> tuple[float, str]:
    c = api.extract(take(*b), take(*b), estimator=ra.NAME)
    rel, _ = synthesis.measured_relation(c, take(*t), ra.SPEC.resolve())
    return rel, relation.label(rel)


def test_relation_same_for_two_takes_of_one_action(take):
    rel, name = _relation(take, ("walk", "normal", 1), ("walk", "normal", 3))
    assert name == "same action" and rel > 0.95
    rel, name = _relation(take, ("wave-both-hands", "normal", 1), ("wave-both-hands", "normal", 3))
    assert name == "same action"


def test_relation_other_for_walk_against_run(take):
    rel, name = _relation(take, ("walk", "normal", 1), ("run", "normal", 3))
    assert name == "other action" and rel < 0.25
    rel, name = _relation(take, ("walk", "normal", 1), ("wave-both-hands", "normal", 3))
    assert name == "other action"


def test_real_same_pair_is_identity(take):
    b, t = take("walk", "normal", 1), take("walk", "normal", 3)
    o = api.transfer(b, b, t, estimator=ra.NAME)[0]
    np.testing.assert_array_equal(o.rotations, t.rotations)
    np.testing.assert_array_equal(o.translations, t.translations)


def test_real_within_an_action_full_strength_and_plausible(take):
    b, e, t = take("walk", "normal", 1), take("walk", "elderly", 1), take("walk", "normal", 3)
    o, c = api.transfer(b, e, t, estimator=ra.NAME)
    rep = o.metadata["estimator_report"]
    assert rep["label"] == "same action" and min(rep["weights"].values()) > 0.99
    assert c.extra["phase_kind"] == "cycle" and c.extra["timing_from"] == "period"
    p_o, p_t = plausibility.measure(o, reference=t), plausibility.measure(t)
    assert p_o.skating <= p_t.skating
    assert p_o.bone_dev < 1e-6
    # no drift: the last second's mean posture is as far from T's as the first second's
    n = int(t.fps)
    first = rot.angle_between(rot.mean_rotation(o.rotations[:n], axis=0), rot.mean_rotation(t.rotations[:n], axis=0))
    last = rot.angle_between(rot.mean_rotation(o.rotations[-n:], axis=0), rot.mean_rotation(t.rotations[-n:], axis=0))
    assert float(np.nanmax(np.abs(last - first))) < np.radians(20)


def test_real_other_action_is_shrunk(take):
    b, e, t = take("walk", "normal", 1), take("walk", "elderly", 1), take("run", "normal", 3)
    o, _ = api.transfer(b, e, t, estimator=ra.NAME)
    rep = o.metadata["estimator_report"]
    p = ra.SPEC.resolve()
    assert rep["label"] == "other action"
    assert rep["weights"]["shape"] < 0.25 and rep["weights"]["posture"] < p["posture_base"] + 0.15
    assert rep["weights"]["shape"] == pytest.approx(rep["relation"])


def test_real_gestures_are_accepted(take):
    """A periodic gesture (a wave) and a one-off one (raising both hands): no refusal."""
    for content, kind in (("wave-both-hands", "cycle"), ("raise-up-both-hands", "progress")):
        b, e, t = take(content, "normal", 1), take(content, "active", 1), take(content, "normal", 3)
        o, c = api.transfer(b, e, t, estimator=ra.NAME)
        assert c.extra["phase_kind"] == kind
        assert np.all(np.isfinite(o.rotations)) and o.metadata["estimator_report"]["relation"] > 0.5
        # the emotion moved the posture: O's mean pose is not T's
        moved = rot.angle_between(rot.mean_rotation(o.rotations, axis=0), rot.mean_rotation(t.rotations, axis=0))
        assert float(np.max(moved)) > np.radians(2)


def test_cli_prints_and_records_the_relation_and_weights(take, data_file, tmp_path, capsys):
    from pxr import Sdf

    from usdemo.cli import main
    take("walk", "normal", 1)
    paths = [str(data_file(D2.format(*x))) for x in (("walk", "normal", 1), ("walk", "feminine", 1),
                                                    ("walk", "normal", 3))]
    out = tmp_path / "O.usda"
    assert main(["transfer", "--estimator", ra.NAME, "--neutral", paths[0], "--emotional", paths[1], paths[2],
                 "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "relation-aware: relation 1.00 (same action" in printed and "weights posture 1.00" in printed
    applied = Sdf.Layer.FindOrOpen(str(out)).customLayerData["usdemo"]["applied"]
    assert applied["label"] == "same action"
    assert set(applied["weights"]) == set(synthesis.PARTS)
    comp = tmp_path / "c.emotion.usda"
    assert main(["extract", "--estimator", ra.NAME, "--neutral", paths[0], "--emotional", paths[1],
                 "-o", str(comp)]) == 0
    out2 = tmp_path / "O2.usda"
    assert main(["apply", str(comp), paths[2], "-o", str(out2), "--param", "relation=0"]) == 0
    assert "relation 0.00 (other action" in capsys.readouterr().out
    assert Sdf.Layer.FindOrOpen(str(out2)).customLayerData["usdemo"]["applied"]["weights"]["shape"] == 0.0
