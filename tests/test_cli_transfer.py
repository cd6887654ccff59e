"""``usdemo extract``, ``apply`` and ``transfer`` end to end on the procedural samples.

Most tests use a tiny in-process estimator ("tiny") so that they check the plumbing (params,
provenance, joint matching, refusals) independently of the built-in method; the mixed-format
and warning tests run the default estimator.
"""
from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf

from usdemo import api, hookimpl, samples
from usdemo import rotations as rot
from usdemo.atomic import sha256_file
from usdemo.cli import main
from usdemo.clip import Clip, Skeleton
from usdemo.component import FORMAT_VERSION, EmotionComponent
from usdemo.errors import OutputError, UsdemoWarning
from usdemo.plugins import PluginHost, reset_host
from usdemo.records import EstimatorSpec, Param, WriterSpec
from usdemo.samples import humanoid_skeleton


# -- a tiny estimator: per-joint ratio of RMS frame-to-frame rotation, applied about frame 0 ----
def _rms_step(clip: Clip) -> np.ndarray:
    step = rot.angle_between(clip.rotations[1:], clip.rotations[:-1])  # (F-1, J)
    return np.sqrt(np.mean(step ** 2, axis=0))


def _tiny_estimate(neutral: Clip, emotional: Clip, params) -> EmotionComponent:
    assert neutral.joints == emotional.joints  # the host matched them
    b, e = _rms_step(neutral), _rms_step(emotional)
    alpha = np.where(b > 1e-9, e / np.where(b > 1e-9, b, 1.0), 1.0)
    return EmotionComponent("tiny", "1.3", neutral.joints, {"alpha": alpha},
                            frame_ratio=emotional.n_frames / neutral.n_frames)


def _tiny_apply(component: EmotionComponent, target: Clip, intensity: float, params) -> Clip:
    q = np.array(target.rotations)
    first = q[:1]
    for name, a in zip(component.joints, component.value("alpha")):
        j = target.skeleton.index(name)  # the host re-keyed the component to target names
        scale = params["gain"] * a ** intensity
        rel = rot.as_rotation(rot.compose(rot.inverse(first[:, j]), q[:, j])).as_rotvec() * scale
        q[:, j] = rot.compose(first[:, j], rot.from_matrix(
            rot.as_rotation(rot.IDENTITY).from_rotvec(rel).as_matrix()))
    out = target.replace(rotations=rot.make_continuous(q, axis=0))
    if params["retime"]:
        out = out.resample(int(round(target.n_frames * component.frame_ratio ** intensity)))
    return out


def _failing_write(clip, path, options):
    Path(path).write_text("half")
    raise OutputError("disk full (test writer)")


class TinyPlugin:
    @hookimpl
    def usdemo_estimators(self):
        return [EstimatorSpec("tiny", "test estimator", _tiny_estimate, _tiny_apply, version="1.3",
                              params={"gain": Param(1.0, "rotation gain"), "retime": Param(True, "retime")})]

    @hookimpl
    def usdemo_writers(self):
        return [WriterSpec("failing", (".fail",), _failing_write, "always fails halfway")]


@pytest.fixture
def tiny():
    reset_host(PluginHost(autoload=False, extra_plugins={"tiny": TinyPlugin()}))
    yield
    reset_host(None)


# -- input files ---------------------------------------------------------------------------------
def write_bvh(clip: Clip, path: Path) -> Path:
    """A BVH of ``clip`` (ZXY rotations, root with positions, no End Sites)."""
    sk = clip.skeleton
    kids = sk.children()
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        ind = "  " * depth
        t = sk.rest_translations[j]
        lines.append(f"{ind}{'ROOT' if sk.parents[j] < 0 else 'JOINT'} {sk.joints[j]}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}  OFFSET {t[0]:.6f} {t[1]:.6f} {t[2]:.6f}")
        lines.append(f"{ind}  CHANNELS " + ("6 Xposition Yposition Zposition " if sk.parents[j] < 0 else "3 ")
                     + "Zrotation Xrotation Yrotation")
        for k in kids[j]:
            emit(k, depth + 1)
        lines.append(f"{ind}}}")

    emit(0, 0)
    euler = rot.to_euler("ZXY", clip.rotations).reshape(clip.n_frames, -1)
    rows = np.concatenate([clip.translations[:, 0], euler], axis=1)
    lines += ["MOTION", f"Frames: {clip.n_frames}", f"Frame Time: {1.0 / clip.fps:.10f}"]
    lines += [" ".join(f"{v:.6f}" for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _renamed(clip: Clip, prefix: str) -> Clip:
    sk = clip.skeleton
    skel = Skeleton(tuple(f"{prefix}{i:02d}" for i in range(sk.n_joints)), sk.parents,
                    sk.rest_translations, sk.rest_rotations)
    return clip.replace(skeleton=skel)


def _with_jaw(clip: Clip) -> Clip:
    sk = clip.skeleton
    skel = Skeleton(sk.joints + ("Jaw",), np.append(sk.parents, sk.index("Head")),
                    np.vstack([sk.rest_translations, [0.0, 3.0, 5.0]]),
                    np.vstack([sk.rest_rotations, rot.IDENTITY]))
    f = clip.n_frames
    return clip.replace(skeleton=skel,
                        translations=np.concatenate([clip.translations, np.tile([0.0, 3.0, 5.0], (f, 1, 1))], axis=1),
                        rotations=np.concatenate([clip.rotations, np.tile(rot.IDENTITY, (f, 1, 1))], axis=1))


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("inputs")
    walk, tired, run = samples.neutral_walk(), samples.tired_walk(), samples.neutral_run()
    out = {}
    for name, clip in (("walk", walk), ("tired", tired), ("run", run),
                       ("short", run.sample_at(np.array([0.0, 1.0]))),
                       ("alien", _renamed(tired, "bone")), ("run_jaw", _with_jaw(run))):
        out[name] = api.write_clip(clip, d / f"{name}.usda")
    out["walk_bvh"] = write_bvh(walk, d / "walk.bvh")
    out["run_bvh"] = write_bvh(run, d / "run.bvh")
    reset_host(None)
    return out


def _usdemo_data(path: Path) -> dict:
    """customLayerData["usdemo"] as plain Python (index-keyed dictionaries back to lists)."""
    from usdemo.usd.stage_util import from_usd_dict
    return from_usd_dict(dict(Sdf.Layer.OpenAsAnonymous(os.fspath(path)).customLayerData)["usdemo"])


def _run(argv, capsys):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


# -- the happy paths ----------------------------------------------------------------------------------
def test_extract_then_apply(tmp_path, files, tiny, capsys):
    comp = tmp_path / "tired.emotion.usda"
    rc, out, err = _run(["extract", "--neutral", files["walk"], "--emotional", files["tired"], "-o", comp,
                         "--estimator", "tiny", "--param", "gain=2"], capsys)
    assert rc == 0, err
    assert f"wrote {comp}" in out
    c = api.load_component(comp)
    assert c.estimator == "tiny" and c.estimator_version == "1.3"
    assert c.params == {"gain": 2.0, "retime": True}  # merged over the defaults, typed
    assert c.joints == humanoid_skeleton().joints
    assert [(s["role"], s["path"], s["sha256"]) for s in c.sources] == [
        ("neutral", str(files["walk"]), sha256_file(files["walk"])),
        ("emotional", str(files["tired"]), sha256_file(files["tired"]))]
    assert c.frame_ratio == pytest.approx(samples.TIRED_WALK.n_frames / samples.NEUTRAL_WALK.n_frames)

    result = tmp_path / "tired_run.usda"
    rc, out, err = _run(["apply", comp, files["run"], "-o", result, "--intensity", "0.5"], capsys)
    assert rc == 0, err
    data = _usdemo_data(result)
    assert data["estimator"] == {"name": "tiny", "version": "1.3"}
    assert data["params"] == {"gain": 2.0, "retime": True}
    assert data["intensity"] == 0.5
    assert data["component"]["path"] == str(comp)
    assert data["component"]["sha256"] == sha256_file(comp)
    assert data["component"]["frameRatio"] == pytest.approx(c.frame_ratio)
    assert {s["role"] for s in data["component"]["sources"]} == {"neutral", "emotional"}
    assert {s["role"]: s["sha256"] for s in data["sources"]} == {
        "component": sha256_file(comp), "target": sha256_file(files["run"])}
    clip = api.read_clip(result)
    assert clip.n_frames == round(samples.NEUTRAL_RUN.n_frames * c.frame_ratio ** 0.5)


def test_apply_param_overrides_the_component(tmp_path, files, tiny, capsys):
    comp = tmp_path / "c.emotion.usda"
    assert _run(["extract", "--neutral", files["walk"], "--emotional", files["tired"], "-o", comp,
                 "--estimator", "tiny"], capsys)[0] == 0
    out = tmp_path / "o.usda"
    rc, _, err = _run(["apply", comp, files["run"], "-o", out, "--param", "retime=false"], capsys)
    assert rc == 0, err
    assert _usdemo_data(out)["params"] == {"gain": 1.0, "retime": False}
    assert api.read_clip(out).n_frames == samples.NEUTRAL_RUN.n_frames


def test_transfer_embeds_values_without_component_out(tmp_path, files, tiny, capsys):
    out = tmp_path / "o.usda"
    rc, _, err = _run(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
                       "-o", out, "--estimator", "tiny"], capsys)
    assert rc == 0, err
    data = _usdemo_data(out)
    assert data["estimator"]["name"] == "tiny" and data["intensity"] == 1.0
    assert data["params"] == {"gain": 1.0, "retime": True}
    comp = data["component"]
    assert list(comp["joints"]) == list(humanoid_skeleton().joints)
    assert len(comp["values"]["alpha"]) == len(comp["joints"])
    assert "path" not in comp
    assert {s["role"] for s in data["sources"]} == {"neutral", "emotional", "target"}


def test_transfer_with_component_out(tmp_path, files, tiny, capsys):
    out, comp = tmp_path / "o.usda", tmp_path / "c.emotion.usda"
    rc, stdout, err = _run(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
                            "-o", out, "--estimator", "tiny", "--component-out", comp], capsys)
    assert rc == 0, err
    assert f"wrote {comp}" in stdout and f"wrote {out}" in stdout
    data = _usdemo_data(out)
    assert data["component"]["sha256"] == sha256_file(comp)
    assert "values" not in data["component"]
    assert api.load_component(comp).estimator == "tiny"


def test_intensity_zero_gives_the_target(tmp_path, files, tiny, capsys):
    out = tmp_path / "o.usda"
    rc, _, err = _run(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
                       "-o", out, "--estimator", "tiny", "--intensity", "0"], capsys)
    assert rc == 0, err
    got, want = api.read_clip(out), api.read_clip(files["run"])
    assert got.joints == want.joints and got.n_frames == want.n_frames and got.fps == want.fps
    # the same values up to the float32 of the layers (quatf, float3)
    np.testing.assert_allclose(got.translations, want.translations, rtol=0, atol=1e-5)
    np.testing.assert_allclose(got.rotations, want.rotations, rtol=0, atol=1e-7)
    assert _usdemo_data(out)["intensity"] == 0.0


def test_mixed_bvh_and_usd_with_the_default_estimator(tmp_path, files, capsys):
    out = tmp_path / "tired_run.usda"
    rc, stdout, err = _run(["transfer", "--neutral", files["walk_bvh"], "--emotional", files["tired"],
                            files["run_bvh"], "-o", out], capsys)
    assert rc == 0, err
    data = _usdemo_data(out)
    assert data["estimator"]["name"] == "variance-bbox"
    assert {s["role"]: s["path"] for s in data["sources"]} == {
        "neutral": str(files["walk_bvh"]), "emotional": str(files["tired"]), "target": str(files["run_bvh"])}
    clip = api.read_clip(out)
    assert clip.joints == humanoid_skeleton().joints
    assert clip.n_frames > samples.NEUTRAL_RUN.n_frames  # the tired timing is slower


def test_joint_map_option(tmp_path, files, tiny, capsys):
    names = {n: f"bone{i:02d}" for i, n in enumerate(humanoid_skeleton().joints)}
    jm = tmp_path / "map.json"
    import json
    jm.write_text(json.dumps({"emotional": names}))
    comp = tmp_path / "c.emotion.usda"
    rc, _, err = _run(["extract", "--neutral", files["walk"], "--emotional", files["alien"], "-o", comp,
                       "--estimator", "tiny", "--joint-map", jm], capsys)
    assert rc == 0, err
    assert api.load_component(comp).joints == humanoid_skeleton().joints


def test_target_joints_without_component_are_warned(tmp_path, files, tiny, capsys):
    comp = tmp_path / "c.emotion.usda"
    assert _run(["extract", "--neutral", files["walk"], "--emotional", files["tired"], "-o", comp,
                 "--estimator", "tiny"], capsys)[0] == 0
    out = tmp_path / "o.usda"
    # main() prints warnings itself (so pytest.warns cannot record them): let them through
    with warnings.catch_warnings():
        warnings.simplefilter("always", UsdemoWarning)
        rc, _, err = _run(["apply", comp, files["run_jaw"], "-o", out], capsys)
    assert rc == 0, err
    assert err.splitlines() == ["usdemo: warning: target joints with no emotion component keep their motion: Jaw"]
    got, target = api.read_clip(out), api.read_clip(files["run_jaw"])
    jaw = got.skeleton.index("Jaw")
    np.testing.assert_allclose(got.rotations[:, jaw], np.tile(rot.IDENTITY, (got.n_frames, 1)), atol=1e-6)
    assert got.n_frames != target.n_frames  # retimed with the rest


def test_warning_is_one_line_on_stderr(tmp_path, files):
    out = tmp_path / "o.usda"
    proc = subprocess.run([sys.executable, "-m", "usdemo", "transfer", "--neutral", str(files["walk"]),
                           "--emotional", str(files["tired"]), str(files["run_jaw"]), "-o", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [
        "usdemo: warning: target joints with no emotion component keep their motion: Jaw"]
    assert out.exists()


# -- refusals ---------------------------------------------------------------------------------------
def _component_file(tmp_path: Path, **changes) -> Path:
    kw = dict(estimator="tiny", estimator_version="1.3", joints=humanoid_skeleton().joints,
              values={"alpha": np.ones(humanoid_skeleton().n_joints)}, frame_ratio=1.0)
    kw.update(changes)
    return api.save_component(EmotionComponent(**kw), tmp_path / "made.emotion.usda", force=True)


def _refused(argv, tmp_path: Path, capsys, match: str) -> None:
    before = sorted(p.name for p in tmp_path.iterdir())
    rc, stdout, err = _run(argv, capsys)
    assert rc == 1, (stdout, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("usdemo: error: "), err
    assert match in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, no temp files


def test_refuses_short_clips(tmp_path, files, tiny, capsys):
    out = tmp_path / "o.usda"
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["short"], "-o", out,
              "--estimator", "tiny"], tmp_path, capsys, f"{files['short']}: the target clip has 2 frames")
    _refused(["extract", "--neutral", files["short"], "--emotional", files["tired"], "-o",
              tmp_path / "c.emotion.usda", "--estimator", "tiny"], tmp_path, capsys,
             "the neutral clip has 2 frames; tiny needs at least 3")


def test_refuses_pair_without_common_joints(tmp_path, files, tiny, capsys):
    _refused(["extract", "--neutral", files["walk"], "--emotional", files["alien"], "-o",
              tmp_path / "c.emotion.usda", "--estimator", "tiny"], tmp_path, capsys,
             "the neutral and emotional clips have no joint in common")


def test_refuses_component_of_another_estimator(tmp_path, files, tiny, capsys):
    """Each refusal names the component file (they did not)."""
    comp = _component_file(tmp_path)
    _refused(["apply", comp, files["run"], "-o", tmp_path / "o.usda", "--estimator", "variance-bbox"],
             tmp_path, capsys, f"{comp}: the component was made by estimator 'tiny', not 'variance-bbox'")
    comp = _component_file(tmp_path, estimator="gone")
    _refused(["apply", comp, files["run"], "-o", tmp_path / "o.usda"], tmp_path, capsys,
             f"{comp}: the component was made by estimator 'gone', which is not available")
    comp = _component_file(tmp_path, estimator_version="2.0")
    _refused(["apply", comp, files["run"], "-o", tmp_path / "o.usda"], tmp_path, capsys,
             f"{comp}: the component was made by tiny version 2.0, but version 1.3 is installed")


def test_refuses_newer_format_and_non_components(tmp_path, files, tiny, capsys):
    comp = _component_file(tmp_path, format_version=FORMAT_VERSION + 1)
    _refused(["apply", comp, files["run"], "-o", tmp_path / "o.usda"], tmp_path, capsys,
             f"component format version {FORMAT_VERSION + 1} is newer")
    _refused(["apply", files["walk"], files["run"], "-o", tmp_path / "o.usda"], tmp_path, capsys,
             "is not an emotion component")


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "abc", ""])
def test_refuses_bad_intensity(tmp_path, files, tiny, capsys, value):
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
              "-o", tmp_path / "o.usda", "--estimator", "tiny", f"--intensity={value}"], tmp_path, capsys,
             "intensity must be a")


@pytest.mark.parametrize("param, match", [
    ("nope=1", "estimator 'tiny' has no parameter 'nope' (known: gain, retime)"),
    ("gain=abc", "estimator 'tiny' parameter gain='abc': expected a finite number"),
    ("retime=2", "estimator 'tiny' parameter retime='2': expected true or false"),
    ("gain", "expected KEY=VALUE"),
])
def test_refuses_bad_params(tmp_path, files, tiny, capsys, param, match):
    _refused(["extract", "--neutral", files["walk"], "--emotional", files["tired"], "-o",
              tmp_path / "c.emotion.usda", "--estimator", "tiny", "--param", param], tmp_path, capsys, match)


def test_refuses_overwriting(tmp_path, files, tiny, capsys):
    comp = _component_file(tmp_path)
    before = files["run"].read_bytes()
    _refused(["apply", comp, files["run"], "-o", files["run"], "--force"], tmp_path, capsys, "is also an input")
    assert files["run"].read_bytes() == before
    existing = tmp_path / "exists.usda"
    existing.write_text("#usda 1.0\n")
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
              "-o", existing, "--estimator", "tiny"], tmp_path, capsys, "exists; pass --force")
    assert existing.read_text() == "#usda 1.0\n"
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
              "-o", tmp_path / "o.usda", "--component-out", comp, "--estimator", "tiny"], tmp_path, capsys,
             "exists; pass --force")
    rc, _, err = _run(["apply", comp, files["run"], "-o", existing, "--force"], capsys)
    assert rc == 0, err
    assert api.read_clip(existing).n_frames == samples.NEUTRAL_RUN.n_frames


# -- real captures (skipped unless USDEMO_DATA is set) ----------------------------------------------
def test_real_bandai_walk_exhausted_to_run(tmp_path, data_file, capsys):
    d = "bandai/dataset-2/dataset-2_{}_001.bvh"
    neutral, emotional, target = (data_file(d.format(n)) for n in ("walk_normal", "walk_exhausted", "run_normal"))
    out, comp = tmp_path / "exhausted_run.usda", tmp_path / "exhausted.emotion.usda"
    rc, _, err = _run(["transfer", "--neutral", neutral, "--emotional", emotional, target, "-o", out,
                       "--component-out", comp], capsys)
    assert rc == 0, err
    c = api.load_component(comp)
    run, got = api.read_clip(target), api.read_clip(out)
    assert c.joints == run.joints  # one skeleton for the three takes
    assert got.joints == run.joints
    assert abs(got.n_frames - run.n_frames * c.frame_ratio) <= 1
    assert _usdemo_data(out)["component"]["sha256"] == sha256_file(comp)


XIA_TO_BANDAI = {"Spine1": "Chest"} | {
    f"{side}{xia}": f"{bandai}_{side[0]}" for side in ("Left", "Right")
    for xia, bandai in (("Shoulder", "Shoulder"), ("Arm", "UpperArm"), ("ForeArm", "LowerArm"), ("Hand", "Hand"),
                        ("UpLeg", "UpperLeg"), ("Leg", "LowerLeg"), ("Foot", "Foot"), ("ToeBase", "Toes"))}


def test_real_cross_skeleton_with_a_joint_map(tmp_path, data_file, capsys):
    """Xia (CMU names, 120 fps) neutral and sexy walks onto a Bandai run (other names, 30 fps)."""
    import json
    jm = tmp_path / "xia_to_bandai.json"
    jm.write_text(json.dumps(XIA_TO_BANDAI))
    target = data_file("bandai/dataset-2/dataset-2_run_normal_001.bvh")
    out = tmp_path / "o.usda"
    with warnings.catch_warnings():
        warnings.simplefilter("always", UsdemoWarning)
        rc, _, err = _run(["transfer", "--neutral", data_file("xia/neutral_01_000.bvh"),
                           "--emotional", data_file("xia/sexy_01_000.bvh"), target, "-o", out,
                           "--joint-map", jm], capsys)
    assert rc == 0, err
    [warning] = err.splitlines()
    kept = warning.split("keep their motion: ")[1].split(";")[0].split(", ")
    # Head_End exists in both (an exact match); the other end sites and the static top root do not
    assert set(kept) == {"joint_Root", "Hand_L_End", "Hand_R_End", "Toes_L_End", "Toes_R_End"}
    assert "component joints not in the target are unused: LHipJoint" in warning
    got = api.read_clip(out)
    assert got.joints == api.read_clip(target).joints and got.fps == pytest.approx(30.0, rel=1e-4)


def test_real_mixamo_target_matches_through_the_namespace(tmp_path, data_file, capsys):
    """A component of the samples (plain names) on a Mixamo export (``mixamorig:`` names)."""
    comp = api.save_component(api.extract(samples.neutral_walk(), samples.tired_walk()),
                              tmp_path / "tired.emotion.usda")
    target = data_file("bvh-quirks/20tab__test_freebvh.bvh")
    out = tmp_path / "o.usda"
    with warnings.catch_warnings():
        warnings.simplefilter("always", UsdemoWarning)
        rc, _, err = _run(["apply", comp, target, "-o", out], capsys)
    # the export's 26 animated finger joints have no counterpart: 22 of 48 is below the default
    # --min-match (issue 15 item 7), so the body-only transfer needs its threshold lowered
    assert rc == 1 and "only 22 of the target's 48 animated joints match" in err, err
    with warnings.catch_warnings():
        warnings.simplefilter("always", UsdemoWarning)
        rc, _, err = _run(["apply", comp, target, "-o", out, "--min-match", "0.4"], capsys)
    assert rc == 0, err
    kept = err.split("keep their motion: ")[1]
    assert "unused" not in err  # every sample joint found its mixamorig: counterpart
    for body in ("mixamorig:Hips", "mixamorig:Spine", "mixamorig:LeftArm", "mixamorig:RightUpLeg"):
        assert body not in kept.split(", ")


# -- the Python API -----------------------------------------------------------------------------------
def test_param_assignments_are_split_once_and_typed_by_the_estimator(tiny):
    from usdemo.cli.common import parse_params
    from usdemo.emotion_transfer import check_params
    from usdemo.errors import UsdemoError
    raw = parse_params(["gain= 3", "retime=TRUE"])
    assert raw == {"gain": " 3", "retime": "TRUE"}                      # strings: not typed here
    assert check_params("tiny", raw) == {"gain": 3.0, "retime": True}    # typed by the Param, once
    with pytest.raises(UsdemoError, match="given twice"):
        parse_params(["a=1", "a=2"])
    with pytest.raises(UsdemoError, match="expected KEY=VALUE"):
        parse_params(["a"])


def test_check_intensity():
    from usdemo.emotion_transfer import check_intensity
    from usdemo.errors import UsdemoError
    assert check_intensity(" 0.25 ") == 0.25 and check_intensity(2) == 2.0 and check_intensity(np.float32(1)) == 1.0
    for bad in (True, None, float("nan"), "1e999", [1]):
        with pytest.raises(UsdemoError, match="intensity must be a"):
            check_intensity(bad)


def test_api_matches_joints_across_names(tiny):
    neutral, tired, run = samples.neutral_walk(), samples.tired_walk(), samples.neutral_run()
    sk = tired.skeleton
    ns = Skeleton(tuple("mixamorig:" + n for n in sk.joints), sk.parents, sk.rest_translations, sk.rest_rotations)
    component = api.extract(neutral, tired.replace(skeleton=ns), estimator="tiny")  # tiny asserts equal names
    assert component.joints == neutral.joints
    reference = api.extract(neutral, tired, estimator="tiny")
    np.testing.assert_allclose(component.value("alpha"), reference.value("alpha"), rtol=1e-12)
    target = run.replace(skeleton=Skeleton(tuple(n.lower() for n in run.joints), run.skeleton.parents,
                                           run.skeleton.rest_translations, run.skeleton.rest_rotations))
    out = api.apply(component, target)
    assert out.joints == target.joints
    np.testing.assert_allclose(out.rotations, api.apply(component, run).rotations)
    assert api.apply(component, target, intensity=0) is target


def test_api_warns_about_unmatched_pair_joints(tiny):
    with pytest.warns(UsdemoWarning, match=r"no counterpart get no emotion component: emotional: Jaw"):
        c = api.extract(samples.neutral_walk(), _with_jaw(samples.tired_walk()), estimator="tiny")
    assert "Jaw" not in c.joints


def test_api_params_recorded_and_validated(tiny):
    from usdemo.errors import UsdemoError
    c = api.extract(samples.neutral_walk(), samples.tired_walk(), estimator="tiny", params={"gain": 3})
    assert c.params == {"gain": 3.0, "retime": True} and type(c.params["gain"]) is float
    with pytest.raises(UsdemoError, match=r"has no parameter 'gian' \(known: gain, retime\)"):
        api.apply(c, samples.neutral_run(), params={"gian": 1})
    out, c2 = api.transfer(samples.neutral_walk(), samples.tired_walk(), samples.neutral_run(),
                           estimator="tiny", params={"retime": False}, intensity=0.5)
    assert out.n_frames == samples.neutral_run().n_frames and c2.params["retime"] is False


def test_resolve_params_coerces_to_the_defaults_types(tiny):
    from usdemo.emotion_transfer import check_params
    from usdemo.errors import UsdemoError
    assert check_params("tiny", {"gain": "0.5", "retime": "no"}) == {"gain": 0.5, "retime": False}
    assert check_params("tiny", {"gain": 2}) == {"gain": 2.0, "retime": True}
    assert check_params("tiny", {"retime": "1"}) == {"gain": 1.0, "retime": True}
    for bad in ({"gain": "nan"}, {"gain": True}, {"retime": 1}, {"retime": "maybe"}):
        with pytest.raises(UsdemoError, match="estimator 'tiny' parameter .*: expected"):
            check_params("tiny", bad)


def test_unmatched_target_joint_keeps_its_motion_with_the_default_estimator():
    from scipy.spatial.transform import Rotation
    run = samples.neutral_run()
    jaw = Rotation.from_euler("x", np.linspace(0.0, 20.0, run.n_frames)[:, None], degrees=True).as_quat()
    target = _with_jaw(run)
    target = target.replace(rotations=np.concatenate([run.rotations, jaw[:, None]], axis=1))
    component = api.extract(samples.neutral_walk(), samples.tired_walk())
    with pytest.warns(UsdemoWarning, match=r"keep their motion: Jaw$"):
        out = api.apply(component, target)
    j = out.skeleton.index("Jaw")
    retimed = target.resample(out.n_frames)  # the whole clip is retimed, the jaw with it
    assert out.n_frames != target.n_frames
    assert np.degrees(rot.angle_between(out.rotations[:, j], retimed.rotations[:, j])).max() < 1e-6
    assert np.degrees(rot.angle_between(out.rotations[:, 1:22], retimed.rotations[:, 1:22])).max() > 1.0


def test_flat_joint_map_maps_component_joints_to_the_target(tmp_path, files, tiny, capsys):
    import json
    comp = tmp_path / "c.emotion.usda"
    assert _run(["extract", "--neutral", files["walk"], "--emotional", files["tired"], "-o", comp,
                 "--estimator", "tiny"], capsys)[0] == 0
    names = {n: f"bone{i:02d}" for i, n in enumerate(humanoid_skeleton().joints)}
    jm = tmp_path / "map.json"
    jm.write_text(json.dumps(names))
    out = tmp_path / "o.usda"
    # the target's joints (boneNN) share nothing with the component's names but through the map
    rc, _, err = _run(["apply", comp, files["alien"], "-o", out, "--joint-map", jm], capsys)
    assert rc == 0, err
    assert err == ""  # every joint matched: no warning
    _refused(["apply", comp, files["alien"], "-o", tmp_path / "o2.usda"], tmp_path, capsys,
             "the emotion component and the target clip have no joint in common")


def test_refuses_a_clip_output_named_like_a_component(tmp_path, files, tiny, capsys):
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
              "-o", tmp_path / "tired.emotion.usda", "--estimator", "tiny"], tmp_path, capsys,
             "is a component file name (*.emotion.usda); name the animation layer otherwise "
             "(the component goes to --component-out)")


def test_refuses_a_component_given_as_a_clip(tmp_path, files, tiny, capsys):
    comp = _component_file(tmp_path)
    _refused(["apply", comp, comp, "-o", tmp_path / "o.usda"], tmp_path, capsys,
             f"{comp}: is an emotion component, not a clip; the target must be an animation")
    _refused(["transfer", "--neutral", comp, "--emotional", files["tired"], files["run"], "-o",
              tmp_path / "o.usda", "--estimator", "tiny"], tmp_path, capsys, "the neutral must be an animation")


def test_a_failed_layer_write_leaves_no_component_either(tmp_path, files, tiny, capsys):
    comp = tmp_path / "c.emotion.usda"
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
              "-o", tmp_path / "o.fail", "--component-out", comp, "--estimator", "tiny"], tmp_path, capsys,
             "disk full (test writer)")
    # an existing component is kept as it was
    old = _component_file(tmp_path)
    before = old.read_bytes()
    _refused(["transfer", "--neutral", files["walk"], "--emotional", files["tired"], files["run"],
              "-o", tmp_path / "o.fail", "--component-out", old, "--force", "--estimator", "tiny"], tmp_path,
             capsys, "disk full (test writer)")
    assert old.read_bytes() == before


@pytest.mark.parametrize("estimator", ["variance-bbox", "posture-amplitude"])
def test_clips_of_either_up_axis_give_the_same_motion(estimator):
    # BVH is Y-up, USD exports are often Z-up, and a root's rotation is a world orientation:
    # a Z-up E used to put the 90 deg between the worlds into the component (O's root tipped
    # over), and a Z-up T got the root's posture offset about the wrong axes
    from usdemo.clip_ops import to_up_axis

    b, e, t = samples.neutral_walk(), samples.tired_walk(), samples.neutral_run()
    q = np.array(e.rotations)  # a sideways roll of the pelvis: an offset that does not commute with the turn
    q[:, 0] = rot.compose(rot.from_euler("XYZ", np.array([0.0, 0.0, 8.0])), q[:, 0])
    e = e.replace(rotations=q)
    same = api.extract(b, e, estimator=estimator)
    assert same.extra["up_axis"] == "Y"
    mixed = api.extract(b, to_up_axis(e, "Z"), estimator=estimator)
    for key, value in same.values.items():
        np.testing.assert_allclose(mixed.values[key], value, atol=1e-9, err_msg=key)
    ref = api.apply(same, t)
    tz = to_up_axis(t, "Z")
    out = api.apply(same, tz)
    assert out.up_axis == "Z" and np.array_equal(out.skeleton.rest_rotations, tz.skeleton.rest_rotations)
    back = to_up_axis(out, "Y")
    assert np.all(rot.angle_between(back.rotations, ref.rotations) < 1e-6)
    np.testing.assert_allclose(back.translations, ref.translations, atol=1e-6)


def test_an_out_of_range_param_is_refused_before_any_input_is_read(tmp_path, capsys):
    """The parameter's declared range (a Param on the record) is checked before reading:
    the inputs here do not even exist, and the error is about the parameter."""
    missing = [str(tmp_path / f"{n}.bvh") for n in ("walk", "tired", "run")]
    rc = main(["transfer", "--neutral", missing[0], "--emotional", missing[1], missing[2],
               "-o", str(tmp_path / "out.usda"), "--param", "box_trim=0.9"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.strip() == "usdemo: error: estimator 'variance-bbox' parameter box_trim='0.9': expected a number in [0, 0.5)"
    assert list(tmp_path.iterdir()) == []
