"""``usdemo demo -o DIR``: the README's first command, with the default estimator and no data."""
from __future__ import annotations

import os

import numpy as np
import pytest
from pxr import Sdf

from usdemo import api
from usdemo.atomic import sha256_file
from usdemo.cli import main

FILES = ["neutral_walk.usda", "tired_walk.usda", "neutral_run.usda", "tired.emotion.usda", "tired_run.usda"]


def _stats(clip):
    pos, _ = clip.world()
    j = {n: i for i, n in enumerate(clip.joints)}
    rel = pos - pos[:, [j["Hips"]]]
    return {"lean": rel[:, j["Head"], 2].mean(), "arm": np.ptp(rel[:, j["LeftHand"], 2])}


def test_demo_writes_the_pipeline(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)  # and no temporary files
    for name in FILES:
        assert f"wrote {out / name}" in printed

    component = api.load_component(out / "tired.emotion.usda")
    assert component.estimator == "variance-bbox"
    assert component.frame_ratio > 1.0  # the tired walk is slower
    assert {s["role"]: s["sha256"] for s in component.sources} == {
        "neutral": sha256_file(out / "neutral_walk.usda"), "emotional": sha256_file(out / "tired_walk.usda")}

    data = Sdf.Layer.OpenAsAnonymous(os.fspath(out / "tired_run.usda")).customLayerData["usdemo"]
    assert data["estimator"]["name"] == "variance-bbox"
    assert data["intensity"] == 1.0
    assert data["component"]["sha256"] == sha256_file(out / "tired.emotion.usda")
    assert set(data["params"]) == set(component.params)

    run, tired_run = api.read_clip(out / "neutral_run.usda"), api.read_clip(out / "tired_run.usda")
    assert tired_run.joints == run.joints
    assert tired_run.n_frames > run.n_frames
    capsys.readouterr()
    for name in FILES:  # every file passes the OpenUSD validators and usdemo's UsdSkel checks
        assert main(["check", str(out / name)]) == 0, capsys.readouterr().out
    s_run, s_tired = _stats(run), _stats(tired_run)
    assert s_tired["lean"] > s_run["lean"] + 3.0   # cm: the tired run leans forward
    assert s_tired["arm"] < 0.8 * s_run["arm"]     # and swings its arms less


def test_12_demo_reruns_over_its_own_outputs_and_is_deterministic(tmp_path, capsys):
    """Issue 15 item 12: the README's first command can be run twice."""
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(tmp_path / "new"), "--force"]) == 0  # --force on a new directory is fine
    assert main(["demo", "-o", str(out)]) == 0
    first = {name: (out / name).read_bytes() for name in FILES}
    capsys.readouterr()
    assert main(["demo", "-o", str(out)]) == 0  # its own files (their provenance says so) are replaced
    # the same command gives byte-identical files (no timestamps in the provenance)
    assert {name: (out / name).read_bytes() for name in FILES} == first
    # a file of one of those names that the demo did not write is still refused without --force
    (out / "tired_run.usda").write_text("#usda 1.0\n")
    capsys.readouterr()
    assert main(["demo", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("usdemo: error: ") and "--force" in err and len(err.strip().splitlines()) == 1
    assert (out / "neutral_walk.usda").read_bytes() == first["neutral_walk.usda"]
    assert main(["demo", "-o", str(out), "--force"]) == 0
    assert (out / "tired_run.usda").read_bytes().startswith(b"#usda 1.0\n(\n    customLayerData")


def test_demo_refuses_bad_intensity_before_writing(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out), "--intensity", "nan"]) == 1
    assert "intensity must be a finite number" in capsys.readouterr().err
    assert not out.exists() or list(out.iterdir()) == []


def test_demo_into_a_file_or_below_one_is_one_line_error(tmp_path, capsys):
    """It was 'cannot write: [Errno 17] File exists' (or Errno 20) from the first sample write."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["demo", "-o", str(afile)]) == 1
    err = capsys.readouterr().err
    assert err == f"usdemo: error: output {afile} exists and is not a directory\n", err
    assert main(["demo", "-o", str(afile / "sub")]) == 1
    err = capsys.readouterr().err
    assert err == f"usdemo: error: {afile / 'sub'}: {afile} is a file, not a directory\n", err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"] and afile.read_text() == "x"


def test_demo_force_help_says_it_replaces_any_file_of_those_names(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "replace files of those five names in DIR, whoever wrote them" in help_text
