"""The UsdSkel writer: layout, values read back through pxr, determinism, names, atomicity."""
from __future__ import annotations

import subprocess
import sys
import types

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdSkel

from usdemo import rotations as rot
from usdemo.api import write_clip
from usdemo.clip import Clip, ClipSource, Skeleton
from usdemo.errors import OutputError
from usdemo.usd import names as nm
from usdemo.usd import writer as usd_writer
from usdemo.usd.validate import validate_file

JOINTS = ("mixamorig:Hips", "mixamorig:Spine", "mixamorig:Head", "mixamorig:LeftArm", "Left Hand",
          "mixamorig:RightArm", "3rd:joint")
PARENTS = (-1, 0, 1, 1, 3, 1, 5)


def make_clip(frames: int = 12, *, scales: bool = False, joints=JOINTS, parents=PARENTS, seed: int = 0,
              moving_root: bool = True, **kw) -> Clip:
    rng = np.random.default_rng(seed)
    n = len(joints)
    rest_t = rng.normal(0, 10, (n, 3))
    rest_t[0] = [0, 90, 0]
    rest_q = rot.from_euler("XYZ", rng.normal(0, 15, (n, 3)))
    sk = Skeleton(joints=joints, parents=np.array(parents), rest_translations=rest_t, rest_rotations=rest_q)
    t = np.repeat(rest_t[None], frames, axis=0)
    if moving_root:
        t[:, 0, 0] = np.linspace(0, 50, frames)
    q = rot.make_continuous(rot.from_euler("ZXY", rng.normal(0, 30, (frames, n, 3))), axis=0)
    s = rng.uniform(0.5, 1.5, (frames, n, 3)) if scales else None
    defaults = dict(fps=30.0, meters_per_unit=0.01, up_axis="Y",
                    source=ClipSource(path="/data/walk_tired.bvh", format="bvh"))
    defaults.update(kw)
    return Clip(skeleton=sk, translations=t, rotations=q, scales=s, **defaults)


def write(clip: Clip, path, **options) -> Usd.Stage:
    usd_writer.write_usdskel(clip, path, options)
    return Usd.Stage.Open(str(path))


def skel_query(stage: Usd.Stage):
    root = stage.GetDefaultPrim()
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(root), Usd.PrimDefaultPredicate)
    skel = UsdSkel.Skeleton(root.GetChild("Skeleton"))
    return cache.GetSkelQuery(skel)


# -- layout ---------------------------------------------------------------------------------

@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usd"])
def test_written_layer_passes_check_with_no_errors_or_warnings(tmp_path, ext):
    path = tmp_path / f"out{ext}"
    write(make_clip(scales=True), path)
    issues = validate_file(path)
    assert [i.line() for i in issues if i.severity in ("error", "warning")] == []


@pytest.mark.parametrize("ext,magic", [(".usda", b"#usda 1.0"), (".usdc", b"PXR-USDC"), (".usd", b"PXR-USDC")])
def test_format_follows_extension(tmp_path, ext, magic):
    path = tmp_path / f"out{ext}"
    write(make_clip(), path)
    assert path.read_bytes().startswith(magic)


def test_stage_metadata_and_layout(tmp_path):
    clip = make_clip(frames=7, fps=23.976, meters_per_unit=1.0, up_axis="Z")
    stage = write(clip, tmp_path / "o.usda", provenance={"version": "9", "command": "usdemo convert a b",
                                                         "sources": [{"path": "a", "sha256": "00ff"}]})
    layer = stage.GetRootLayer()
    assert layer.defaultPrim == "walk_tired"
    assert layer.timeCodesPerSecond == pytest.approx(23.976)
    assert layer.framesPerSecond == pytest.approx(23.976)
    assert (layer.startTimeCode, layer.endTimeCode) == (0.0, 6.0)
    assert layer.pseudoRoot.GetInfo("upAxis") == "Z"
    assert layer.pseudoRoot.GetInfo("metersPerUnit") == 1.0
    usdemo = layer.customLayerData["usdemo"]
    assert usdemo["command"] == "usdemo convert a b"
    assert usdemo["sources"]["0"]["sha256"] == "00ff"
    root = stage.GetDefaultPrim()
    assert root.GetTypeName() == "SkelRoot"
    skel = root.GetChild("Skeleton")
    assert skel.GetTypeName() == "Skeleton" and skel.HasAPI(UsdSkel.BindingAPI)
    targets = UsdSkel.BindingAPI(skel).GetAnimationSourceRel().GetTargets()
    assert targets == [Sdf.Path("/walk_tired/Skeleton/Animation")]
    anim = UsdSkel.Animation(stage.GetPrimAtPath(targets[0]))
    for attr, type_name in ((anim.GetTranslationsAttr(), "float3[]"), (anim.GetRotationsAttr(), "quatf[]"),
                            (anim.GetScalesAttr(), "half3[]")):
        assert attr.HasAuthoredValue() and str(attr.GetTypeName()) == type_name


def test_record_lists_are_keyed_zero_padded_so_usdcat_lists_them_in_order(tmp_path):
    from usdemo.usd.stage_util import from_usd_value, layer_info

    sources = [{"path": f"in{i}.bvh", "sha256": f"{i:02x}"} for i in range(11)]
    path = tmp_path / "o.usda"
    write(make_clip(), path, provenance={"version": "9", "sources": sources, "one": [{"a": 1}]})
    keys = list(Sdf.Layer.FindOrOpen(str(path)).customLayerData["usdemo"]["sources"])
    assert sorted(keys) == [f"{i:02d}" for i in range(11)]  # string order is index order
    text = path.read_text()
    assert text.index('"09"') < text.index('"10"')
    info = layer_info(path)["usdemo"]
    assert info["sources"] == sources and info["one"] == [{"a": 1}]
    # layers written before the padding (keys "0" ... "10") still read back in index order
    assert from_usd_value({str(i): {"i": i} for i in (10, 2, 0, 1, 3, 4, 5, 6, 7, 8, 9)}) == \
        [{"i": i} for i in range(11)]
    assert from_usd_value({"0": 1, "00": 2}) == {"0": 1, "00": 2}  # not an index list


def test_root_name_option_and_fallback(tmp_path):
    stage = write(make_clip(), tmp_path / "a.usda", root_name="Hero 1")
    assert stage.GetRootLayer().defaultPrim == "Hero_1"
    stage = write(make_clip(source=ClipSource()), tmp_path / "b.usda")
    assert stage.GetRootLayer().defaultPrim == usd_writer.DEFAULT_ROOT_NAME


def test_constant_attributes_get_defaults_animated_get_one_sample_per_frame(tmp_path):
    clip = make_clip(frames=9, moving_root=False)
    stage = write(clip, tmp_path / "o.usda")
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/walk_tired/Skeleton/Animation"))
    assert anim.GetRotationsAttr().GetTimeSamples() == [float(f) for f in range(9)]
    for attr in (anim.GetTranslationsAttr(), anim.GetScalesAttr()):
        assert attr.GetNumTimeSamples() == 0
        assert attr.Get() is not None
    np.testing.assert_allclose(np.array(anim.GetTranslationsAttr().Get()), clip.translations[0], atol=1e-4)
    np.testing.assert_array_equal(np.array(anim.GetScalesAttr().Get()), np.ones((clip.n_joints, 3)))


def test_a_held_pose_keeps_its_frame_count(tmp_path):
    clip = make_clip(frames=1, moving_root=False)
    held = clip.replace(translations=np.repeat(clip.translations, 8, axis=0),
                        rotations=np.repeat(clip.rotations, 8, axis=0))
    stage = write(held, tmp_path / "o.usda")
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/walk_tired/Skeleton/Animation"))
    assert anim.GetRotationsAttr().GetTimeSamples() == [float(f) for f in range(8)]
    assert anim.GetTranslationsAttr().GetNumTimeSamples() == 0
    from usdemo.api import read_clip
    back = read_clip(tmp_path / "o.usda")
    assert back.n_frames == 8 and back.fps == held.fps


# -- values read back -----------------------------------------------------------------------

def test_anim_query_returns_the_clip_at_every_frame(tmp_path):
    clip = make_clip(frames=15, scales=True)
    stage = write(clip, tmp_path / "o.usdc")
    anim_query = skel_query(stage).GetAnimQuery()
    for f in range(clip.n_frames):
        t, q, s = anim_query.ComputeJointLocalTransformComponents(Usd.TimeCode(f))
        np.testing.assert_allclose(np.array(t), clip.translations[f], rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(np.array([[*x.GetImaginary(), x.GetReal()] for x in q]),
                                   clip.rotations[f], atol=1e-6)
        np.testing.assert_allclose(np.array(s), clip.scales[f], rtol=1e-3)  # half precision


def test_bind_is_world_rest_and_rest_is_local_not_inverse_bind(tmp_path):
    clip = make_clip()
    stage = write(clip, tmp_path / "o.usda")
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/walk_tired/Skeleton"))
    rest = np.array(skel.GetRestTransformsAttr().Get())
    bind = np.array(skel.GetBindTransformsAttr().Get())
    sk = clip.skeleton
    # row-vector: rotation block is scipy's matrix transposed, translation in the last row
    np.testing.assert_allclose(rest[:, :3, :3], np.swapaxes(rot.to_matrix(sk.rest_rotations), 1, 2), atol=1e-12)
    np.testing.assert_allclose(rest[:, 3, :3], sk.rest_translations, atol=1e-12)
    pos, q = sk.rest_world()
    np.testing.assert_allclose(bind[:, 3, :3], pos, atol=1e-9)
    np.testing.assert_allclose(bind[:, :3, :3], np.swapaxes(rot.to_matrix(q), 1, 2), atol=1e-12)
    assert not np.allclose(rest, np.linalg.inv(bind), atol=1e-3)
    # pxr agrees that the rest pose's world transforms are the bind transforms
    query = skel_query(stage)
    rest_skel = np.array(query.ComputeJointSkelTransforms(Usd.TimeCode.Default(), True))
    np.testing.assert_allclose(rest_skel, bind, atol=1e-6)


def test_explicit_bind_transforms_are_written_as_given(tmp_path):
    clip = make_clip()
    bind = np.tile(np.eye(4), (clip.n_joints, 1, 1))
    bind[:, 3, :3] = np.arange(clip.n_joints * 3).reshape(-1, 3)
    sk = clip.skeleton
    skel = Skeleton(sk.joints, sk.parents, sk.rest_translations, sk.rest_rotations, bind_transforms=bind)
    stage = write(clip.replace(skeleton=skel), tmp_path / "o.usda")
    got = np.array(UsdSkel.Skeleton(stage.GetPrimAtPath("/walk_tired/Skeleton")).GetBindTransformsAttr().Get())
    np.testing.assert_array_equal(got, bind)


def test_world_transforms_from_pxr_match_clip_forward_kinematics(tmp_path):
    clip = make_clip(frames=10)
    stage = write(clip, tmp_path / "o.usda")
    query = skel_query(stage)
    pos, _ = clip.world()
    for f in range(clip.n_frames):
        m = np.array(query.ComputeJointSkelTransforms(Usd.TimeCode(f)))
        np.testing.assert_allclose(m[:, 3, :3], pos[f], atol=1e-4 * clip.skeleton.height())


# -- names ----------------------------------------------------------------------------------

def test_sanitize_unique():
    assert nm.sanitize("mixamorig:Hips") == "mixamorig_Hips"
    assert nm.sanitize("3rd") == "_3rd"
    assert nm.sanitize("") == "_"
    assert nm.sanitize_unique(["A:B", "A_B", "A B", "C"]) == ["A_B_2", "A_B", "A_B_3", "C"]
    out = nm.sanitize_unique(JOINTS)
    assert len(set(out)) == len(out) and all(nm.is_identifier(n) for n in out)


def test_paths_and_short_names_round_trip():
    paths = nm.build_paths(["Hips", "Spine", "Hand", "Hand"], [-1, 0, 1, 0])
    assert paths == ["Hips", "Hips/Spine", "Hips/Spine/Hand", "Hips/Hand"]
    assert nm.parents_from_paths(paths) == [-1, 0, 1, 0]
    assert nm.short_names(paths) == ["Hips", "Spine", "Hips_Spine_Hand", "Hips_Hand"]
    assert nm.short_names(["Hips", "Hips/Spine"]) == ["Hips", "Spine"]
    assert nm.valid_paths(paths, [-1, 0, 1, 0])
    assert not nm.valid_paths(paths, [-1, 0, 0, 0])
    assert not nm.valid_paths(["Hips", "Hips/a:b"], [-1, 0])


def test_sanitised_joint_names_keep_originals_in_custom_data(tmp_path):
    clip = make_clip()
    stage = write(clip, tmp_path / "o.usda")
    skel = stage.GetPrimAtPath("/walk_tired/Skeleton")
    joints = [str(j) for j in UsdSkel.Skeleton(skel).GetJointsAttr().Get()]
    assert joints[0] == "mixamorig_Hips"
    assert joints[4] == "mixamorig_Hips/mixamorig_Spine/mixamorig_LeftArm/Left_Hand"
    assert joints[6] == "mixamorig_Hips/mixamorig_Spine/mixamorig_RightArm/_3rd_joint"
    assert all(Sdf.Path.IsValidPathString(j) for j in joints)
    originals = skel.GetCustomDataByKey(f"{nm.CUSTOM_DATA_KEY}:{nm.ORIGINAL_NAMES_KEY}")
    assert list(originals) == list(clip.joints)
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/walk_tired/Skeleton/Animation"))
    assert [str(j) for j in anim.GetJointsAttr().Get()] == joints


def test_clean_names_need_no_custom_data_and_joint_paths_are_kept(tmp_path):
    joints = ("Hips", "Spine", "Head")
    clip = make_clip(joints=joints, parents=(-1, 0, 1))
    sk = clip.skeleton
    kept = ("Root_Hips", "Root_Hips/Spine", "Root_Hips/Spine/Head")
    skel = Skeleton(sk.joints, sk.parents, sk.rest_translations, sk.rest_rotations, joint_paths=kept)
    stage = write(clip, tmp_path / "a.usda")
    prim = stage.GetPrimAtPath("/walk_tired/Skeleton")
    assert nm.CUSTOM_DATA_KEY not in prim.GetCustomData()
    assert list(UsdSkel.Skeleton(prim).GetJointsAttr().Get()) == ["Hips", "Hips/Spine", "Hips/Spine/Head"]
    stage = write(clip.replace(skeleton=skel), tmp_path / "b.usda")
    prim = stage.GetPrimAtPath("/walk_tired/Skeleton")
    assert list(UsdSkel.Skeleton(prim).GetJointsAttr().Get()) == list(kept)
    # "Hips" is not the last element of "Root_Hips": the originals are recorded
    assert list(prim.GetCustomDataByKey("usdemo:originalJointNames")) == list(joints)


# -- determinism, atomicity, delegation -----------------------------------------------------

def test_same_input_gives_byte_identical_usda(tmp_path):
    prov = {"version": "0.1.0", "command": "usdemo convert x -o y", "sources": [{"path": "x", "sha256": "ab"}]}
    (tmp_path / "1").mkdir()
    (tmp_path / "2").mkdir()
    a, b = tmp_path / "1" / "out.usda", tmp_path / "2" / "out.usda"
    write_clip(make_clip(scales=True), a, provenance=prov)
    write_clip(make_clip(scales=True), b, provenance=prov)
    assert a.read_bytes() == b.read_bytes()
    assert b"timeSamples" in a.read_bytes()


def test_same_input_gives_byte_identical_usdc(tmp_path):
    a, b = tmp_path / "a.usdc", tmp_path / "b.usdc"
    usd_writer.write_usdskel(make_clip(scales=True), a, {})
    usd_writer.write_usdskel(make_clip(scales=True), b, {})
    assert a.read_bytes() == b.read_bytes()


def test_registering_the_writer_and_building_the_cli_do_not_import_pxr():
    code = ("import sys, usdemo.builtin.usdskel_writer, usdemo.cli, usdemo.usd.names; "
            "usdemo.cli.build_parser(); print(any(m.startswith('pxr') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_write_clip_selects_writer_and_refuses_existing_output(tmp_path):
    out = tmp_path / "o.usdc"
    write_clip(make_clip(), out)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="exists"):
        write_clip(make_clip(seed=1), out)
    assert out.read_bytes() == before
    write_clip(make_clip(seed=1), out, force=True)
    assert out.read_bytes() != before


def test_failing_write_leaves_nothing_behind(tmp_path, monkeypatch):
    def boom(clip, layer, options):
        raise RuntimeError("disk on fire")
    monkeypatch.setattr(usd_writer, "build_layer", boom)
    with pytest.raises(RuntimeError):
        write_clip(make_clip(), tmp_path / "o.usda")
    assert list(tmp_path.iterdir()) == []


def test_a_layer_that_cannot_be_written_is_an_output_error_with_usds_reason(tmp_path):
    (tmp_path / "file").write_text("")
    target = tmp_path / "file" / "o.usda"  # the parent is a file
    with pytest.raises(OutputError) as info:
        usd_writer.write_usdskel(make_clip(), target)
    msg = str(info.value)
    assert str(target) in msg and "Could not create directory" in msg
    assert "pxrInternal" not in msg and "Error in" not in msg


def test_unknown_extension_is_refused(tmp_path):
    with pytest.raises(OutputError, match="usdskel writer"):
        usd_writer.write_usdskel(make_clip(), tmp_path / "o.abc", {})


def test_over_option_delegates_to_overlay(tmp_path, monkeypatch):
    calls = []
    fake = types.ModuleType("usdemo.usd.overlay")
    fake.write_over_layer = lambda clip, path, options: calls.append((clip, path, dict(options)))
    monkeypatch.setitem(sys.modules, "usdemo.usd.overlay", fake)
    clip = make_clip()
    usd_writer.write_usdskel(clip, tmp_path / "o.usda", {"over": "asset.usd"})
    assert len(calls) == 1 and calls[0][0] is clip and calls[0][2]["over"] == "asset.usd"
    assert not (tmp_path / "o.usda").exists()


def test_single_frame_clip(tmp_path):
    path = tmp_path / "o.usda"
    stage = write(make_clip(frames=1), path)
    assert stage.GetRootLayer().endTimeCode == 0.0
    assert b"timeSamples" not in path.read_bytes()
    assert [i for i in validate_file(path) if i.fails] == []


def test_quaternion_array_layout_is_xyzw():
    # the writer hands numpy (x, y, z, w) straight to Vt.QuatfArray.FromNumpy
    from pxr import Vt
    q = Vt.QuatfArray.FromNumpy(np.array([[0.1, 0.2, 0.3, 0.9]], dtype=np.float32))
    assert q[0].GetReal() == pytest.approx(0.9)
    assert tuple(q[0].GetImaginary()) == pytest.approx((0.1, 0.2, 0.3))
    assert isinstance(q[0], Gf.Quatf)
