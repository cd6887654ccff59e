"""usdemo learn / --carry (issue 17): the library format, learning, recognition, the layer, the fallbacks."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from usdemo import api, samples
from usdemo.carry import layer, learn, library, recognise
from usdemo.carry import transfer as carry_transfer
from usdemo.cli import main
from usdemo.errors import InputError

#: style -> (walk overrides, run overrides); "flip" doubles the swing amplitude in the walk and
#: halves it in the run: the mapping the layer must recover
STYLES = {
    "flip": ({"amplitude": 2.0}, {"amplitude": 0.5}),
    "big": ({"amplitude": 1.5}, {"amplitude": 1.5}),
    "small": ({"amplitude": 0.7}, {"amplitude": 0.7}),
    "bent": ({"lean": 14.0}, {"lean": 2.0}),
}
GAITS = {"walk": samples.neutral_walk, "run": samples.neutral_run}


def _write_library(root: Path, styles=STYLES, extra: str = "") -> Path:
    lines = ['data_root = "."', 'neutral = "normal"', ""]
    for action, gait in GAITS.items():
        api.write_clip(gait(n_cycles=3.0), root / f"{action}_normal.usda")
        lines += ["[[entry]]", f'action = "{action}"', 'style = "normal"', f'files = ["{action}_normal.usda"]', ""]
        for style, overrides in styles.items():
            api.write_clip(gait(n_cycles=3.0, **overrides[0 if action == "walk" else 1]),
                           root / f"{action}_{style}.usda")
            lines += ["[[entry]]", f'action = "{action}"', f'style = "{style}"',
                      f'files = ["{action}_{style}.usda"]', ""]
    path = root / "library.toml"
    path.write_text("\n".join(lines) + extra, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = tmp_path_factory.mktemp("carrylib")
    lib = library.load_library(_write_library(root))
    return root, lib, learn.measure_library(lib)


def _limb_gain(parts: dict, joints, names=("LeftUpLeg", "RightUpLeg", "LeftArm", "RightArm")) -> float:
    idx = [list(joints).index(n) for n in names]
    return float(np.exp(np.mean(parts["amplitude"][idx, 0])))


def test_synthetic_mapping_recovered(synthetic):
    """The 'flip' style's walk (amplitude x2) is carried to the run as the library's run (x0.5), not as is."""
    _, _, measured = synthetic
    model = learn.fit_model(measured)
    x = model.samples[("flip", "walk")]
    y_true = model.samples[("flip", "run")]
    assert _limb_gain(x, model.joints) == pytest.approx(2.0, rel=0.15)   # what the walk says
    assert _limb_gain(y_true, model.joints) == pytest.approx(0.5, rel=0.15)
    y = model.predict(model.pair("walk", "run"), x)
    # kernel ridge (lambda 0.1, four styles) does not interpolate exactly: the halving is
    # recovered in direction and most of its size (0.78 measured; as is would be 2)
    assert _limb_gain(y, model.joints) < 0.85
    assert abs(np.log(_limb_gain(y, model.joints) / 0.5)) < 0.5 * abs(np.log(2.0 / 0.5))
    # and back: the run's halving carried to the walk is a doubling
    back = model.predict(model.pair("run", "walk"), y_true)
    assert _limb_gain(back, model.joints) > 1.0   # 1.17 measured: the direction, a third of the size


def test_a_new_emotion_like_a_library_one_carries_like_it(synthetic):
    """A 'flip'-like emotion the layer never saw (x1.9 in the walk) comes out smaller in the run."""
    root, lib, measured = synthetic
    model = learn.fit_model(measured, leave_out=["flip"])
    assert ("flip", "walk") not in model.samples
    model = learn.fit_model(measured)
    b = api.read_clip(root / "walk_normal.usda")
    e = samples.neutral_walk(n_cycles=3.0, amplitude=1.9)
    comp = api.extract(b, e, estimator="relation-aware")
    pair = model.pair("walk", "run")
    carried = carry_transfer.carried_component(comp, pair, model)
    idx = [comp.joints.index(n) for n in ("LeftUpLeg", "RightUpLeg")]
    assert np.all(carried.value("gains")[idx] < 1.0)      # as is would be ~1.9: a halving direction
    assert np.all(comp.value("gains")[idx].max(axis=1) > 1.5)


def test_thin_library_carries_as_is(synthetic):
    """With one style the prediction of a far-away emotion is its own parts (carries as is)."""
    _, _, measured = synthetic
    model = learn.fit_model(measured, leave_out=["big", "small", "bent"])
    pair = model.pair("walk", "run")
    assert pair.styles == ("flip",)
    x = {k: 0.0 * v + 0.3 for k, v in model.samples[("flip", "walk")].items()}
    y = model.predict(pair, x)
    for part in y:
        # far from the single library style: its kernel weight is ~0 and x carries unchanged
        np.testing.assert_allclose(y[part], x[part], atol=0.05)


def test_layer_roundtrip_provenance_and_inspect(synthetic, tmp_path, capsys):
    root, lib, measured = synthetic
    model = learn.fit_model(measured)
    out = layer.save_carry(model, tmp_path / "c.carry.usda")
    text = out.read_text(encoding="utf-8")
    assert text.startswith("#usda") and "usdemoCarry" in text and "sha256" in text
    back = layer.load_carry(out)
    assert back.actions == model.actions and back.styles == model.styles
    assert set(back.pairs) == {("walk", "run"), ("run", "walk")}
    for k, v in model.samples.items():
        for part in v:
            np.testing.assert_array_equal(back.samples[k][part], v[part])
    assert len(back.sources) == len(lib.files())
    from usdemo.atomic import sha256_file
    for s in back.sources:
        assert s["sha256"] == sha256_file(s["path"])
    assert main(["inspect", str(out)]) == 0
    shown = capsys.readouterr().out
    assert "actions (2): walk, run" in shown and "walk -> run" in shown and "styles" in shown
    assert main(["inspect", "--json", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {p["source"] for p in data["pairs"]} == {"walk", "run"} and data["pairs"][0]["styles"] == 4


def test_learn_cli_and_transfer_with_carry(synthetic, tmp_path, capsys):
    root, _, _ = synthetic
    carry = tmp_path / "c.usda"
    assert main(["learn", str(root / "library.toml"), "-o", str(carry)]) == 0
    assert "2 actions, 4 styles, 2 pairs" in capsys.readouterr().out
    e = tmp_path / "e.usda"
    api.write_clip(samples.neutral_walk(n_cycles=3.0, amplitude=1.9), e)
    out = tmp_path / "o.usda"
    assert main(["transfer", "--neutral", str(root / "walk_normal.usda"), "--emotional", str(e),
                 str(root / "run_normal.usda"), "--carry", str(carry), "-o", str(out)]) == 0
    said = capsys.readouterr().out
    assert "carry: walk -> run" in said
    assert str(carry) in out.read_text(encoding="utf-8")  # the layer is a recorded input
    # apply with the same layer gives the same output
    comp = tmp_path / "c.emotion.usda"
    assert main(["extract", "--estimator", "relation-aware", "--neutral", str(root / "walk_normal.usda"),
                 "--emotional", str(e), "-o", str(comp)]) == 0
    out2 = tmp_path / "o2.usda"
    assert main(["apply", str(comp), str(root / "run_normal.usda"), "--carry", str(carry), "-o", str(out2)]) == 0
    assert "carry: walk -> run" in capsys.readouterr().out
    a, b = api.read_clip(out), api.read_clip(out2)
    np.testing.assert_allclose(a.rotations, b.rotations, atol=1e-9)
    # another estimator is refused before any clip is read
    assert main(["transfer", "--estimator", "variance-bbox", "--neutral", str(root / "walk_normal.usda"),
                 "--emotional", str(e), str(root / "run_normal.usda"), "--carry", str(carry),
                 "-o", str(tmp_path / "o3.usda")]) != 0
    assert "relation-aware" in capsys.readouterr().err


def test_same_action_and_unknown_action_fall_back(synthetic, tmp_path):
    root, _, measured = synthetic
    model = learn.fit_model(measured)
    b = api.read_clip(root / "walk_normal.usda")
    e = samples.neutral_walk(n_cycles=3.0, amplitude=1.9)
    comp = api.extract(b, e, estimator="relation-aware")
    plain_walk = api.apply(comp, b)
    out, d = carry_transfer.apply(comp, b, model)
    assert d.pair is None and "same action" in d.message
    np.testing.assert_array_equal(out.rotations, plain_walk.rotations)
    # standing still: no action of the library
    still = samples.gait_clip(samples.Gait(amplitude=1e-3, speed=0.0, n_cycles=3.0))
    out, d = carry_transfer.apply(comp, still, model)
    assert d.pair is None and d.target.status == "unknown"
    assert "not an action of the library" in d.message and "relation-aware weights used" in d.message
    np.testing.assert_array_equal(out.rotations, api.apply(comp, still).rotations)
    assert out.metadata["estimator_report"]["carry"]["used"] is False


@pytest.mark.parametrize("edit, expect", [
    (lambda t: t.replace('files = ["walk_big.usda"]', 'files = ["walk_missing.usda"]'), "does not exist"),
    (lambda t: t.replace('style = "big"', 'style = "big"\ncolour = "red"', 1), "unknown key(s) colour"),
    (lambda t: t + '\n[[entry]]\naction = "wave"\nstyle = "normal"\nfiles = ["walk_normal.usda"]\n', "has one clip"),
    (lambda t: t.replace('neutral = "normal"', 'neutral = "normal"\nlibrary = 1'), "unknown top-level key"),
    (lambda t: t + '\n[[entry]]\naction = "hop"\nstyle = "big"\nfiles = ["walk_big.usda", "run_big.usda"]\n',
     "no 'normal' entry"),
])
def test_bad_library_files_refused_with_file_line(synthetic, tmp_path, capsys, edit, expect):
    root, _, _ = synthetic
    text = edit((root / "library.toml").read_text(encoding="utf-8"))
    bad = root / f"bad_{abs(hash(expect))}.toml"
    bad.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as err:
        library.load_library(bad)
    assert expect in str(err.value) and f"{bad}:" in str(err.value) and err.value.line
    out = tmp_path / "never.usda"
    assert main(["learn", str(bad), "-o", str(out)]) != 0
    msg = capsys.readouterr().err
    assert f"{bad}:{err.value.line}" in msg and not out.exists()


def _real_library(data_dir: Path, root: Path, takes=(1, 2, 3)) -> Path:
    lines = ['neutral = "normal"', ""]
    for action in ("walk", "run", "wave-both-hands"):
        for style in ("normal", "elderly"):
            files = ", ".join(f'"bandai/dataset-2/dataset-2_{action}_{style}_{k:03d}.bvh"' for k in takes)
            lines += ["[[entry]]", 'session = "dataset-2"', f'action = "{action}"', f'style = "{style}"',
                      f"files = [{files}]", ""]
    path = root / "real.toml"
    path.write_text(f'data_root = "{data_dir}"\n' + "\n".join(lines), encoding="utf-8")
    return path


def test_recognition_of_real_clips(data_dir, tmp_path):
    """Neutral walk, run and wave takes the library does not hold (take 4) are recognised, sure."""
    lib = library.load_library(_real_library(data_dir, tmp_path))
    model = learn.fit_model(learn.measure_library(lib, hash_sources=False))
    for action in ("walk", "run", "wave-both-hands"):
        clip = api.read_clip(data_dir / f"bandai/dataset-2/dataset-2_{action}_normal_004.bvh")
        r = recognise.recognise(model, clip)
        assert r.action == action and r.ok and r.confidence > 0.3, (action, r.describe())
    # an action the library does not hold: unknown or unsure, never a confident wrong answer
    other = recognise.recognise(model, api.read_clip(
        data_dir / "bandai/dataset-2/dataset-2_raise-up-both-hands_normal_004.bvh"))
    assert not other.ok, other.describe()


def test_shipped_library_parses(data_dir):
    lib = library.load_library(Path(__file__).parents[2] / "benchmarks/library/bandai.toml")
    assert {"walk", "run", "dash", "walk-turn-left", "wave-both-hands", "raise-up-both-hands"} <= set(lib.actions)
    assert len(lib.styles) == 20 and len(lib.files()) > 300


def test_batch_job_with_carry(synthetic, tmp_path, capsys):
    root, _, measured = synthetic
    carry = layer.save_carry(learn.fit_model(measured), tmp_path / "c.carry.usda")
    e = tmp_path / "walk_e.usda"
    api.write_clip(samples.neutral_walk(n_cycles=3.0, amplitude=1.9), e)
    job = tmp_path / "job.toml"
    job.write_text(f'''[defaults]
estimator = "relation-aware"

[output]
dir = "out"

[components.e]
neutral = "{root / 'walk_normal.usda'}"
emotional = "walk_e.usda"

[[apply]]
components = ["e"]
targets = ["{root / 'run_normal.usda'}"]
carry = "c.carry.usda"
''', encoding="utf-8")
    assert main(["batch", str(job), "--no-progress-bar"]) == 0
    out = tmp_path / "out" / "e" / "run_normal_x1.0.usda"
    text = out.read_text(encoding="utf-8")
    assert "c.carry.usda" in text and '"carry"' in text
    comp = api.load_component(tmp_path / "out" / "components" / "e.emotion.usda")
    expect, _ = carry_transfer.apply(comp, api.read_clip(root / "run_normal.usda"), layer.load_carry(carry))
    np.testing.assert_allclose(api.read_clip(out).rotations, expect.rotations, atol=1e-6)
    # a file that is not a carry layer is refused before any work, at its line
    job.write_text(job.read_text(encoding="utf-8").replace('carry = "c.carry.usda"', 'carry = "walk_e.usda"'),
                   encoding="utf-8")
    capsys.readouterr()
    assert main(["batch", str(job), "--no-progress-bar"]) == 1
    err = capsys.readouterr().err
    assert f"{job}:" in err and "carry" in err and "not a carry layer" in err


def test_related_action_keeps_relation_aware(synthetic, monkeypatch):
    """At or above MAX_RELATION (relation-aware's measure of B to T) no layer is used."""
    root, _, measured = synthetic
    model = learn.fit_model(measured)
    comp = api.extract(api.read_clip(root / "walk_normal.usda"), samples.neutral_walk(n_cycles=3.0, amplitude=1.9),
                       estimator="relation-aware")
    run = api.read_clip(root / "run_normal.usda")
    assert carry_transfer.decide(model, comp, run).pair is not None
    monkeypatch.setattr(carry_transfer, "MAX_RELATION", 0.0)
    d = carry_transfer.decide(model, comp, run)
    assert d.pair is None and "related action" in d.message
