"""usdemo.estimators.posture_amplitude.plugin: the estimator through the host, the CLI and real captures."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from usdemo import api
from usdemo.clip import Clip
from usdemo.errors import UsdemoError
from usdemo.estimators.posture_amplitude import plugin as pa
from usdemo.metrics import plausibility, style
from usdemo.plugins import get_host
from usdemo.testing import humanoid_clips

from posture_support import max_angle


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


def test_registered_with_its_defaults():
    spec = get_host().by_name("estimator", pa.NAME)
    assert spec is pa.SPEC and spec.params == pa.PARAMS and spec.min_frames == 3
    assert spec.default_params["timing"] == "none" and spec.params["posture"].kind == "bool"
    assert not any(k.startswith("foot") for k in spec.params)  # the feet are the host's stage


def test_intensity_zero_is_the_target(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    assert api.apply(c, t, intensity=0.0) is t                    # the host's rule
    zero = pa.apply(c, t, 0.0, pa.SPEC.resolve())                  # the method's own s = 0
    np.testing.assert_allclose(zero.rotations, t.rotations, atol=1e-12)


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
    assert max_angle(o1.rotations, o2.rotations) < 1e-5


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
    got = pa.SPEC.resolve({"posture": "false", "posture_weight": "0.25", "max_ratio": "4"})
    assert got["posture_weight"] == 0.25 and got["posture"] is False and got["max_ratio"] == 4.0
    assert pa.SPEC.resolve({"posture": "1"})["posture"] is True
    with pytest.raises(UsdemoError, match="no parameter 'foot_lock'"):  # moved to the feet stage
        api.extract(b, e, estimator=pa.NAME, params={"foot_lock": "off"})
    other = api.extract(b, e, estimator="variance-bbox")
    with pytest.raises(UsdemoError, match="variance-bbox"):
        api.apply(other, t, estimator=pa.NAME)
    with pytest.raises(UsdemoError, match="posture-amplitude needs at least 3"):
        api.extract(b.replace(translations=b.translations[:2], rotations=b.rotations[:2]), e, estimator=pa.NAME)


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
    assert max_angle(o.rotations, t.rotations) > 0.01
    capsys.readouterr()
    assert main(["apply", str(comp), str(paths["T"]), "-o", str(tmp_path / "O2.usda"), "--param", "timing=fast"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["usdemo: error: estimator 'posture-amplitude' parameter timing='fast': expected one of period, "
                   "eq9, none"]
    assert main(["apply", str(comp), str(paths["T"]), "-o", str(tmp_path / "O3.usda"), "--param", "posture=1"]) == 0
    assert not (tmp_path / "O2.usda").exists()


def test_any_skeleton_not_only_bipeds():
    """A plain chain (no pelvis, no legs): local rotations throughout, no feet to plant, energy timing."""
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


def test_the_estimator_leaves_the_feet_to_the_host(clips):
    """posture-amplitude's own apply keeps T's root path; the host's feet stage (tests/feet/)
    then plants the feet, once: the host's output is the stage run on the estimator's."""
    from usdemo.feet import plant
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    raw = api.apply(c, t, feet="off")
    np.testing.assert_array_equal(raw.translations, t.translations)
    o = api.apply(c, t)
    staged = plant(t, raw)
    np.testing.assert_array_equal(o.rotations, staged.rotations)
    np.testing.assert_array_equal(o.translations, staged.translations)
    # a component that recorded the old foot_* params still applies (the keys are ignored)
    old = dataclasses.replace(c, params={**c.params, "foot_lock": "target", "foot_ik_max": 0.05})
    np.testing.assert_array_equal(api.apply(old, t).rotations, o.rotations)
