"""``usdemo check`` and usdemo.usd.validate: each check fires on a layer broken on purpose."""
from __future__ import annotations

import json

import numpy as np
import pytest
from pxr import Sdf, Vt

from usdemo import rotations as rot
from usdemo.cli import main
from usdemo.clip import Clip, ClipSource, Skeleton
from usdemo.usd.validate import failed, validate_file
from usdemo.usd.writer import write_usdskel

ROOT = "/walk"
SKEL = ROOT + "/Skeleton"
ANIM = SKEL + "/Animation"


def good_clip(frames: int = 6) -> Clip:
    rng = np.random.default_rng(3)
    n = 4
    rest_t = np.array([[0, 90, 0], [0, 10, 0], [5, 10, 0], [0, 12, 1.0]])
    sk = Skeleton(joints=("Hips", "Spine", "Arm", "Head"), parents=np.array([-1, 0, 1, 1]),
                  rest_translations=rest_t, rest_rotations=rot.from_euler("XYZ", rng.normal(0, 10, (n, 3))))
    t = np.repeat(rest_t[None], frames, axis=0)
    t[:, 0, 2] = np.arange(frames)
    q = rot.make_continuous(rot.from_euler("ZXY", rng.normal(0, 20, (frames, n, 3))))
    return Clip(skeleton=sk, translations=t, rotations=q, fps=30.0, source=ClipSource(path="walk.bvh"))


@pytest.fixture
def layer_path(tmp_path):
    path = tmp_path / "walk.usda"
    write_usdskel(good_clip(), path, {})
    return path


def edit(path, fn):
    layer = Sdf.Layer.FindOrOpen(str(path))
    fn(layer)
    assert layer.Save()


def codes(path, severity=None):
    return {i.code for i in validate_file(path) if severity is None or i.severity == severity}


def test_written_layer_has_no_issues(layer_path):
    issues = validate_file(layer_path)
    assert [i.line() for i in issues if i.fails] == []
    assert not failed(issues)


def test_rest_written_as_inverse_bind_is_an_error(layer_path):
    def fn(layer):
        bind = np.array(layer.GetAttributeAtPath(SKEL + ".bindTransforms").default)
        layer.GetAttributeAtPath(SKEL + ".restTransforms").default = Vt.Matrix4dArray.FromNumpy(np.linalg.inv(bind))
    edit(layer_path, fn)
    assert "usdemo:RestIsInverseBind" in codes(layer_path, "error")


def test_missing_skel_binding_api_fails(layer_path):
    edit(layer_path, lambda layer: layer.GetPrimAtPath(SKEL).ClearInfo("apiSchemas"))
    found = codes(layer_path)
    assert "usdemo:SkelBindingAPI" in found
    assert failed(validate_file(layer_path))


def test_unresolved_animation_source_is_an_error(layer_path):
    def fn(layer):
        layer.GetRelationshipAtPath(SKEL + ".skel:animationSource").targetPathList.explicitItems = [
            Sdf.Path("/walk/Nope")]
    edit(layer_path, fn)
    assert "usdemo:AnimationSource" in codes(layer_path, "error")


def test_no_animation_bound_is_a_warning(layer_path):
    edit(layer_path, lambda layer: layer.GetPrimAtPath(SKEL).RemoveProperty(
        layer.GetRelationshipAtPath(SKEL + ".skel:animationSource")))
    assert "usdemo:AnimationSource" in codes(layer_path, "warning")


def test_array_size_mismatch_at_a_time_sample_is_an_error(layer_path):
    def fn(layer):
        value = np.array(layer.QueryTimeSample(ANIM + ".rotations", 3.0), dtype=np.float32)
        layer.SetTimeSample(ANIM + ".rotations", 3.0, Vt.QuatfArray.FromNumpy(value[:-1]))
    edit(layer_path, fn)
    issues = [i for i in validate_file(layer_path) if i.code == "usdemo:JointArrays"]
    assert issues and "time 3" in issues[0].message and issues[0].severity == "error"


def test_nan_is_an_error(layer_path):
    def fn(layer):
        value = np.array(layer.QueryTimeSample(ANIM + ".translations", 2.0), dtype=np.float32)
        value[1, 1] = np.nan
        layer.SetTimeSample(ANIM + ".translations", 2.0, Vt.Vec3fArray.FromNumpy(value))
    edit(layer_path, fn)
    assert "usdemo:Finite" in codes(layer_path, "error")


def test_non_unit_quaternion_is_an_error(layer_path):
    def fn(layer):
        value = np.array(layer.QueryTimeSample(ANIM + ".rotations", 1.0), dtype=np.float32)
        value[2] *= 1.1
        layer.SetTimeSample(ANIM + ".rotations", 1.0, Vt.QuatfArray.FromNumpy(value))
    edit(layer_path, fn)
    assert "usdemo:UnitQuaternions" in codes(layer_path, "error")


def test_missing_frames_per_second_is_a_warning(layer_path):
    edit(layer_path, lambda layer: layer.pseudoRoot.ClearInfo("framesPerSecond"))
    assert "usdemo:FramesPerSecond" in codes(layer_path, "warning")


def test_missing_default_prim_is_an_error(layer_path):
    edit(layer_path, lambda layer: layer.pseudoRoot.ClearInfo("defaultPrim"))
    errors = [i for i in validate_file(layer_path) if i.severity == "error"]
    assert any("defaultPrim" in i.message for i in errors)


def test_duplicate_joints_are_an_error(layer_path):
    def fn(layer):
        layer.GetAttributeAtPath(ANIM + ".joints").default = Vt.TokenArray(
            ["Hips", "Hips/Spine", "Hips/Spine", "Hips/Spine/Head"])
    edit(layer_path, fn)
    assert "usdemo:JointArrays" in codes(layer_path, "error")


def test_animated_joint_missing_from_the_skeleton_is_an_error(layer_path):
    def fn(layer):
        layer.GetAttributeAtPath(ANIM + ".joints").default = Vt.TokenArray(
            ["Hips", "Hips/Spine", "Hips/Spine/Arm", "Hips/Spine/Tail"])
    edit(layer_path, fn)
    issues = [i for i in validate_file(layer_path) if i.code == "usdemo:JointArrays"]
    assert issues and "'Hips/Spine/Tail'" in issues[0].message


def test_skeleton_outside_a_skel_root_is_reported(layer_path):
    edit(layer_path, lambda layer: setattr(layer.GetPrimAtPath(ROOT), "typeName", "Xform"))
    found = codes(layer_path)
    assert "usdemo:SkelRoot" in found
    assert failed(validate_file(layer_path))


# -- the command ----------------------------------------------------------------------------

def test_cli_success(layer_path, capsys):
    assert main(["check", str(layer_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["Success!"]


def test_cli_failure_lists_issues(layer_path, capsys):
    edit(layer_path, lambda layer: layer.pseudoRoot.ClearInfo("framesPerSecond"))
    assert main(["check", str(layer_path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == "Failed!"
    assert any(line.startswith("Warning: framesPerSecond") for line in out[:-1])


def test_cli_json(layer_path, capsys):
    edit(layer_path, lambda layer: layer.pseudoRoot.ClearInfo("framesPerSecond"))
    assert main(["check", "--json", str(layer_path)]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] is False
    assert [i["code"] for i in doc["issues"]] == ["usdemo:FramesPerSecond"]


def test_cli_unreadable_layer_is_one_error_line_with_the_line_number(tmp_path, capsys):
    bad = tmp_path / "broken.usda"
    bad.write_text('#usda 1.0\ndef Xform "A" {\n  float[] x = [1,\n}\n')
    assert main(["check", str(bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"usdemo: error: {bad}:4:")


def test_cli_unresolved_reference_is_a_finding_and_usd_noise_one_warning_line(tmp_path, capfd):
    bad = tmp_path / "refs.usda"
    bad.write_text('#usda 1.0\n(\n    defaultPrim = "A"\n    metersPerUnit = 0.01\n    upAxis = "Y"\n)\n'
                   'def Xform "A" (\n    prepend references = @missing.usda@\n)\n{\n}\n')
    assert main(["check", str(bad)]) == 1
    out, err = capfd.readouterr()
    assert "CompositionError" in out and "missing.usda" in out
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("usdemo: warning: ") for line in lines)  # no C++ noise
    assert "missing.usda" in err


def test_cli_refuses_non_usd_and_missing_files(tmp_path, capsys):
    (tmp_path / "a.bvh").write_text("HIERARCHY\n")
    assert main(["check", str(tmp_path / "a.bvh")]) == 1
    assert main(["check", str(tmp_path / "missing.usda")]) == 1
    err = capsys.readouterr().err
    assert "validates USD files" in err and "no such file" in err
    assert "Traceback" not in err


def test_real_files(data_file):
    # a Maya-style export with every piece usdemo checks for passes ...
    assert not failed(validate_file(data_file("usdskel/maya_via_houdini_repo/SkelTest.usda")))
    # ... an Apple export without framesPerSecond does not
    issues = validate_file(data_file("usdskel/usd-wg/CesiumMan.usdz"))
    assert [i.code for i in issues if i.fails] == ["usdemo:FramesPerSecond"]


def test_usd_validators_report_in_one_order_every_run(tmp_path):
    # OpenUSD runs its validators in parallel: their findings arrive in a changing order
    from usdemo.usd.validate import SEVERITIES, usd_validators
    from usdemo.usd.opening import open_stage
    (tmp_path / "a.usda").write_text('#usda 1.0\n(defaultPrim="A")\ndef "A" (prepend references = @./b.usda@) {}\n')
    (tmp_path / "b.usda").write_text('#usda 1.0\n(defaultPrim="B")\ndef "B" (prepend references = @./a.usda@) {}\n')
    runs = [[i.line() for i in usd_validators(open_stage(tmp_path / "a.usda"))] for _ in range(8)]
    assert len(runs[0]) >= 3  # the cycle, metersPerUnit, upAxis
    assert all(r == runs[0] for r in runs)
    issues = usd_validators(open_stage(tmp_path / "a.usda"))
    keys = [(SEVERITIES.index(i.severity), i.code, i.site, i.message) for i in issues]
    assert keys == sorted(keys)
