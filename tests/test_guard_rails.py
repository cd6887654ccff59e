"""Issue 15, the guard rails: 4 (intensity range per estimator, bound on retiming), 7 (--min-match),
9 (parameters listed from the declaration the host checks; printed lines say what was done) and
11 (docs). Each test is named after its item.
"""
from __future__ import annotations

import json
import math
import warnings

import pytest

from batch_support import synthetic_tree, write_job
from usdemo import api, clip_ops, samples
from usdemo.cli import main
from usdemo.errors import InputError, UsdemoError, UsdemoWarning
from usdemo.joint_map import DEFAULT_MIN_MATCH, check_min_match, match_target


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("usdemo: error: "), err
    return lines[0]


def _sample_layers(tmp_path, target=None):
    """Neutral walk, tired walk and a run (or ``target``) written as b.usda, e.usda, t.usda."""
    paths = tuple(tmp_path / f"{n}.usda" for n in "bet")
    for path, clip in zip(paths, (samples.neutral_walk(), samples.tired_walk(), target or samples.neutral_run())):
        api.write_clip(clip, path)
    return paths


# -- 4. retiming bound ----------------------------------------------------------------------

def test_4_retiming_is_bounded_by_a_documented_factor():
    assert clip_ops.output_frames(68, 1.059, 1.0) == 72
    limit = clip_ops.MAX_RETIME_FACTOR
    assert clip_ops.output_frames(100, limit, 1.0) == 800  # the limit itself is allowed
    for s in (100.0, 1e6, -1e6):  # 20,232 frames, OverflowError, 0 frames before
        with pytest.raises(UsdemoError, match=rf"retimes by at most x{limit:g} either way"):
            clip_ops.output_frames(68, 1.059, s)
    with pytest.raises(UsdemoError, match="would retime the target's 68 frames by x308.7"):
        clip_ops.output_frames(68, 1.059, 100.0)


def test_4_retiming_bound_through_the_command(tmp_path, capsys, monkeypatch):
    """The bound holds for any estimator, whatever intensity range it declares (here: none)."""
    from usdemo.records import EstimatorSpec
    monkeypatch.setattr(EstimatorSpec, "check_intensity", lambda self, intensity: intensity)
    b, e, t = _sample_layers(tmp_path)
    comp = tmp_path / "c.emotion.usda"
    assert main(["extract", "--neutral", str(b), "--emotional", str(e), "-o", str(comp)]) == 0
    capsys.readouterr()
    assert main(["apply", str(comp), str(t), "-o", str(tmp_path / "o.usda"), "--intensity", "100"]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert "retimes by at most x8" in line and "Traceback" not in line
    assert not (tmp_path / "o.usda").exists()


# -- 7. --min-match -------------------------------------------------------------------------

def _renamed(clip, keep: int):
    """``clip`` with all but its first ``keep`` joints renamed (so they match nothing)."""
    import dataclasses
    names = tuple(n if j < keep else f"other{j}" for j, n in enumerate(clip.joints))
    return clip.replace(skeleton=dataclasses.replace(clip.skeleton, joints=names, joint_paths=None))


def test_7_min_match_share_of_the_target_animated_joints():
    component = api.extract(samples.neutral_walk(), samples.tired_walk())
    run = samples.neutral_run()
    full = match_target(component.joints, run)
    check_min_match(full, run, DEFAULT_MIN_MATCH)  # every joint matches
    few = _renamed(run, 5)
    with pytest.raises(InputError, match=r"only \d of the target's \d+ animated joints match the component's") as info:
        check_min_match(match_target(component.joints, few), few, 0.8)
    assert "--joint-map MAP.json" in str(info.value) and "other21" in str(info.value) or "... (" in str(info.value)
    check_min_match(match_target(component.joints, few), few, 0.0)  # 0 restores the old behaviour
    with pytest.raises(InputError, match="min-match must be a share from 0 to 1"):
        check_min_match(full, run, 1.5)


def test_7_min_match_in_apply_and_transfer(tmp_path, capsys):
    b, e, t = _sample_layers(tmp_path, target=_renamed(samples.neutral_run(), 5))
    comp = tmp_path / "c.emotion.usda"
    assert main(["extract", "--neutral", str(b), "--emotional", str(e), "-o", str(comp)]) == 0
    capsys.readouterr()
    for k, argv in enumerate((["apply", str(comp), str(t)],
                              ["transfer", "--neutral", str(b), "--emotional", str(e), str(t)])):
        out = tmp_path / f"o{k}.usda"
        assert main(argv + ["-o", str(out)]) == 1
        line = _one_error_line(capsys.readouterr().err)
        assert line.startswith(f"usdemo: error: {t}: only ") and "--min-match 0" in line and "other" in line
        assert not out.exists()
        with warnings.catch_warnings():  # the unmatched joints are warned about
            warnings.simplefilter("ignore", UsdemoWarning)
            assert main(argv + ["-o", str(out), "--min-match", "0"]) == 0
        capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:  # a usage error: exit 2
        main(["apply", str(comp), str(t), "-o", str(tmp_path / "x.usda"), "--min-match", "2"])
    assert exit_info.value.code == 2


def test_7_min_match_in_batch_is_a_failed_item(tmp_path, capsys):
    data = synthetic_tree(tmp_path)
    api.write_clip(_renamed(samples.neutral_run(), 5), data / "run_odd.usda")
    job = write_job(tmp_path, """\
        [output]
        dir = "out"
        application = "{component}/{target}.usda"

        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        estimator = "variance-bbox"

        [[apply]]
        components = "*"
        targets = ["data/run_a.usda", "data/run_odd.usda"]
        """)
    report = tmp_path / "report.json"
    assert main(["batch", str(job), "--workers", "1", "--report", str(report)]) == 1
    err = capsys.readouterr().err
    assert "run_odd.usda: only " in err and "Traceback" not in err
    items = {i["id"]: i for i in json.loads(report.read_text())["items"]}
    assert items["tired/run_a.usda"]["status"] == "done"
    assert items["tired/run_odd.usda"]["status"] == "failed"
    # the job can lower the threshold like the commands do
    job.write_text(job.read_text().replace('targets = ["data/run_a.usda", "data/run_odd.usda"]',
                                           'targets = ["data/run_a.usda", "data/run_odd.usda"]\nmin_match = 0'))
    assert main(["batch", str(job), "--workers", "1"]) == 0
    assert (tmp_path / "out" / "tired" / "run_odd.usda").is_file()
    capsys.readouterr()


def test_7_min_match_bad_value_in_a_job_is_refused_at_its_line(tmp_path):
    from usdemo.batch.jobfile import load_job
    synthetic_tree(tmp_path)
    job = write_job(tmp_path, """\
        [defaults]
        min_match = 1.5

        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"

        [[apply]]
        components = "*"
        targets = ["data/run_a.usda"]
        """)
    with pytest.raises(InputError, match="min_match must be a share from 0 to 1") as info:
        load_job(job)
    assert info.value.line == 2


# -- 9. printed lines say what was done -------------------------------------------------------

def test_9_printed_lines_say_what_was_done(tmp_path, capsys):
    b, e, t = _sample_layers(tmp_path)
    n_target = samples.neutral_run().n_frames
    assert main(["transfer", "--neutral", str(b), "--emotional", str(e), str(t), "-o", str(tmp_path / "v.usda")]) == 0
    out = capsys.readouterr().out
    n_out = api.read_clip(tmp_path / "v.usda").n_frames
    assert n_out != n_target and f"retimed {n_target} -> {n_out} frames" in out
    assert "frame ratio" not in out  # a ratio is not what happened to the file
    assert main(["transfer", "--neutral", str(b), "--emotional", str(e), str(t), "-o", str(tmp_path / "p.usda"),
                 "--estimator", "posture-amplitude"]) == 0
    out = capsys.readouterr().out
    assert ", not retimed" in out and api.read_clip(tmp_path / "p.usda").n_frames == n_target
    assert main(["convert", str(t), "-o", str(tmp_path / "c.usda"), "--start-frame", "1001"]) == 0
    assert f"time codes 1001 .. {1000 + n_target}" in capsys.readouterr().out
    assert math.isfinite(n_out)


# -- 4. intensity range per estimator ---------------------------------------------------------

def test_4_intensity_range_is_declared_on_the_record_and_enforced_by_the_host(tmp_path, capsys):
    from usdemo.plugins import get_host
    host = get_host()
    declared = {n: host.by_name("estimator", n).intensity_range for n in host.names("estimator")}
    assert declared["variance-bbox"] == (0.0, 2.0) and declared["posture-amplitude"] == (0.0, 4.0)
    assert all(lo <= 0.0 and hi >= 1.0 for lo, hi in declared.values())
    b, e, t = _sample_layers(tmp_path)
    comp = tmp_path / "c.emotion.usda"
    assert main(["extract", "--neutral", str(b), "--emotional", str(e), "-o", str(comp)]) == 0
    capsys.readouterr()
    missing = str(tmp_path / "missing.usda")  # refused before any clip is read
    for s, what in (("-5", "negative values are refused; got -5"), ("1e6", "got 1e+06"), ("2.5", "got 2.5")):
        for argv in (["apply", str(comp), missing], ["transfer", "--neutral", missing, "--emotional", missing, missing]):
            assert main(argv + ["-o", str(tmp_path / "o.usda"), "--intensity", s]) == 1
            line = _one_error_line(capsys.readouterr().err)
            assert "estimator 'variance-bbox' takes an intensity from 0 to 2" in line and what in line, line
    # the same limit for the Python API, and another estimator's own range
    with pytest.raises(UsdemoError, match="takes an intensity from 0 to 2"):
        api.apply(api.load_component(comp), samples.neutral_run(), intensity=3.0)
    out = api.transfer(samples.neutral_walk(), samples.tired_walk(), samples.neutral_run(),
                       estimator="posture-amplitude", intensity=3.0)[0]
    assert out.n_frames == samples.neutral_run().n_frames


def test_4_a_malformed_intensity_range_is_a_plugin_error():
    from usdemo.errors import PluginError
    from usdemo.records import EstimatorSpec
    from usdemo.estimators.variance_bbox.plugin import apply as vb_apply, estimate as vb_estimate
    for bad in ((0.5, 2.0), (0.0, 0.5), (0.0, math.inf), "wide"):
        with pytest.raises(PluginError, match="intensity_range"):
            EstimatorSpec(name="x", description="", estimate=vb_estimate, apply=vb_apply, intensity_range=bad)
    assert EstimatorSpec(name="x", description="", estimate=vb_estimate, apply=vb_apply).intensity_range == (0.0, 2.0)


# -- 9. parameters listed from the declaration the host checks -------------------------------

def test_9_plugins_params_lists_the_declaration_the_host_checks(capsys):
    from usdemo.plugins import get_host
    assert main(["plugins", "--params", "posture-amplitude"]) == 0
    text = capsys.readouterr().out
    spec = get_host().by_name("estimator", "posture-amplitude")
    assert text.startswith("estimator posture-amplitude (version 1, clips of at least 3 frames, "
                           "--intensity 0 to 4), --param KEY=VALUE:")
    for key, p in spec.params.items():  # every parameter: default, type and range, meaning
        line = next(ln for ln in text.splitlines() if ln.startswith(f"  {key} = "))
        assert p.expected() in line and p.description in line
    # what it lists is what the host enforces
    with pytest.raises(UsdemoError, match=r"estimator 'posture-amplitude' parameter max_ratio=0.5: expected "
                                          + spec.params["max_ratio"].expected().replace("[", r"\[")):
        spec.resolve({"max_ratio": 0.5})
    assert main(["plugins", "--params", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} == set(get_host().names("estimator"))
    assert all(r["kind"] == "estimator" and "intensity_range" in r for r in rows)
    assert main(["plugins", "--params", "nope"]) == 1
    assert "unknown estimator 'nope'" in capsys.readouterr().err


def test_9_descriptions_say_what_the_defaults_do():
    from usdemo.plugins import get_host
    pa = get_host().by_name("estimator", "posture-amplitude")
    assert pa.default_params["timing"] == "none"
    assert "timing kept unless timing=period or eq9" in pa.description
    vb = get_host().by_name("estimator", "variance-bbox")
    assert vb.default_params["timing"] == "period" and "retimed by eq. 9 (gait periods)" in vb.description


# -- 11. docs -------------------------------------------------------------------------------

def test_11_docs_exit_codes_public_modules_and_param_errors(capsys):
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    assert "Usage errors" in readme and "exit 2" in readme and "exit\ncode 1" in readme.replace("with exit code 1", "exit\ncode 1")
    plugins_md = (root / "docs" / "plugins.md").read_text()
    for module in ("usdemo.params", "usdemo.rotations", "usdemo.records", "usdemo.placement"):
        assert f"| `{module}` |" in plugins_md, module
    assert "the entry point's name" in plugins_md
    # a usage error really exits 2, a failure 1
    with pytest.raises(SystemExit) as info:
        main(["convert"])
    assert info.value.code == 2
    capsys.readouterr()
    # a plugin's own parameter check reads like the host's
    from usdemo.params import param_error
    err = param_error("fourier", "min_period", 2.0, "must be below max_period=1.0 (seconds)")
    assert str(err) == "estimator 'fourier' parameter min_period=2.0: must be below max_period=1.0 (seconds)"
