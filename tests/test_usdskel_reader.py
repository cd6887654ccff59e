"""The UsdSkel reader against UsdSkel's own answers, on the real files and on written ones."""
from __future__ import annotations

import json

import numpy as np
import pytest
from pxr import Usd, UsdSkel

import usdemo
from usdemo.errors import InputError
from usdemo.usd.reader import read_usdskel
from usdemo.usd.stage_util import trs_matrices
from usdemo.usd.timing import decide_grid, snap_rate

USDSKEL = "usdskel"

#: every file in usdskel/: the skeletons it reads with (None: the only one), or the reason
#: it is refused
REAL = {
    "maya_via_houdini_repo/SkelTest.usda": [None],
    "openusd/usdImaging__bin__testusdview__testUsdviewSkinning__arm.usda": [None],
    "openusd/usdImaging__usdImagingGL__testUsdImagingGLSkelBlendShapes__blendshapes.usda": "only blend shapes",
    "openusd/usdImaging__usdImagingGL__testUsdImagingGLSkelSkinning__test_dqs.usda": [None],
    "openusd/usdImaging__usdImagingGL__testUsdImagingGLSkelSkinning__test_lbs.usda": [None],
    "openusd/usdImaging__usdImagingGL__testUsdImagingGLSkeleton__skeleton.usda": [None],
    "openusd/usdImaging__usdImagingGL__testUsdImagingGLUsdSkel__arm.usda": [None],
    "openusd/usdImaging__usdImagingGL__testUsdImagingGLUsdSkel__twoBends.usda": [None],
    "openusd/usd__usdSkel__doxygen__skinnedArm.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__baseline__blendshapes.baked.usda": "only blend shapes",
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__baseline__blendshapesWithNormals.baked.usda": "only blend shapes",
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__baseline__dqs.baked.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__baseline__dqs.bakedInterval.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__baseline__lbs.baked.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__baseline__lbs.bakedInterval.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__blendshapes.usda": "only blend shapes",
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__blendshapesWithNormals.usda": "only blend shapes",
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__dqs.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelBakeSkinning__lbs.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelCache__populate.usda": "no joint animation",
    "openusd/usd__usdSkel__testUsdSkelRoot__baseline__root.computedExtents.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelRoot__root.usda": [None],
    "openusd/usd__usdSkel__testUsdSkelSkinningQuery__jointInfluences.usda": "bound to no SkelAnimation",
    "usd-wg/BrainStem.usdz": [None],
    "usd-wg/CesiumMan.usdz": [None],
    "usd-wg/RiggedFigure.usdz": [None],
    "usd-wg/RiggedSimple.usdz": [None],
    "usd-wg/SoC-ElephantWithMonochord.usdc": [
        "/SoC_ElephantWithMonochord/Object/Elefant/_skel",
        "/SoC_ElephantWithMonochord/Object/Elefant_Monochord_Play/_skel"],
}
ELEPHANT = "usd-wg/SoC-ElephantWithMonochord.usdc"


def usdskel_answers(path, skeleton: str, times: np.ndarray):
    """UsdSkel's own local transforms for ``skeleton`` at ``times``: the AnimQuery components
    (in the animation's order, its joint order) and the SkeletonQuery local matrices (J,4,4)."""
    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath(skeleton)
    cache = UsdSkel.Cache()
    root = UsdSkel.Root.Find(prim)
    if root:
        cache.Populate(root, Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(UsdSkel.Skeleton(prim))
    anim = query.GetAnimQuery()
    comps, mats = [], []
    for t in times:
        tr, r, s = anim.ComputeJointLocalTransformComponents(float(t))
        comps.append((np.array(tr, float), np.array(r, float), np.array(s, float)))
        mats.append(np.array(query.ComputeJointLocalTransforms(float(t)), float))
    return [str(j) for j in anim.GetJointOrder()], comps, np.array(mats)


def assert_matches_usdskel(clip, path):
    grid = _grid_times(clip)
    assert len(grid) == clip.n_frames
    anim_joints, comps, mats = usdskel_answers(path, clip.metadata["usd_skeleton"], grid)
    index = {p: i for i, p in enumerate(clip.skeleton.joint_paths)}
    baked = clip.metadata["usd_placement"] == "baked into the root joints"
    if baked:
        # an animated Skeleton transform is in the roots' rotations and translations and its
        # scale in every translation (test_placement_timeline checks the world positions); the
        # other joints' rotations are UsdSkel's as they are
        roots = {clip.skeleton.joint_paths[j] for j in np.flatnonzero(clip.skeleton.parents < 0)}
        index = {p: i for p, i in index.items() if p not in roots}
    cols = [index[j] for j in anim_joints if j in index]
    keep = [k for k, j in enumerate(anim_joints) if j in index]
    tr, r, s = (np.stack([c[i] for c in comps])[:, keep] for i in range(3))
    if baked:
        dots = np.abs(np.sum(clip.rotations[:, cols] * r / np.linalg.norm(r, axis=-1, keepdims=True), axis=-1))
        np.testing.assert_allclose(dots, 1.0, atol=1e-6)
        return
    np.testing.assert_allclose(clip.translations[:, cols], tr, atol=1e-6, rtol=1e-6)
    dots = np.abs(np.sum(clip.rotations[:, cols] * r / np.linalg.norm(r, axis=-1, keepdims=True), axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-6)
    np.testing.assert_allclose(clip.scales_or_ones()[:, cols], s, atol=1e-3)
    # every joint, rest-filled ones included, against UsdSkel's local matrices
    # UsdSkel builds matrices from the stored quaternions as they are; the reader normalises
    # them (BrainStem's are up to 1e-5 off unit), so allow for |q|^2 - 1 in the rotation block
    off_unit = float(np.max(np.abs(np.sum(r * r, -1) - 1.0), initial=0.0))
    ours = trs_matrices(clip.translations, clip.rotations, clip.scales)
    scale = max(1.0, float(np.max(np.abs(mats[..., 3, :3]))))
    np.testing.assert_allclose(ours, mats, atol=2e-5 * scale + 2 * off_unit)


def _grid_times(clip) -> np.ndarray:
    facts = clip.metadata["usd_timing"]
    if facts["grid"] == "static":
        return np.array([facts.get("first_time_code", facts.get("stage_start_time_code") or 0.0)])
    first = facts["first_time_code"]
    if facts["grid"] == "authored":
        stage = Usd.Stage.Open(clip.metadata["usd_layer"])
        anim = UsdSkel.Animation(stage.GetPrimAtPath(clip.metadata["usd_animation"]))
        times = set()
        for a in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr()):
            times.update(a.GetTimeSamples())
        return np.array(sorted(times))
    return first + np.arange(clip.n_frames) * facts["frame_step_time_codes"]


@pytest.mark.parametrize("rel", sorted(REAL))
def test_every_real_file_reads_as_usdskel_computes_or_is_refused(data_file, rel):
    path = data_file(f"{USDSKEL}/{rel}")
    expected = REAL[rel]
    if isinstance(expected, str):
        with pytest.raises(InputError, match=expected) as info:
            read_usdskel(path, {"warn": lambda m: None})
        assert str(path) in str(info.value)
        return
    for skeleton in expected:
        clip = read_usdskel(path, {"skeleton": skeleton, "warn": lambda m: None})
        assert clip.source.format == "usdskel" and clip.source.sha256
        assert clip.metadata["usd_layer"] == str(path)
        assert clip.skeleton.joint_paths is not None
        if skeleton:
            assert clip.metadata["usd_skeleton"] == skeleton
        json.dumps(clip.metadata)  # writers and component files record it
        assert_matches_usdskel(clip, path)


def test_the_real_data_list_is_complete(data_dir):
    found = {str(p.relative_to(data_dir / USDSKEL)) for p in (data_dir / USDSKEL).rglob("*")
             if p.suffix in (".usda", ".usdc", ".usd", ".usdz")}
    assert found == set(REAL)


def test_brainstem_timing_is_decided_and_reported(data_file):
    warnings_seen: list[str] = []
    clip = read_usdskel(data_file(f"{USDSKEL}/usd-wg/BrainStem.usdz"), {"warn": warnings_seen.append})
    t = clip.metadata["usd_timing"]
    assert (t["time_codes_per_second"], t["frames_per_second"]) == (37.0, 24.0)
    assert t["rates_disagree"] and t["fractional_time_codes"]
    assert t["grid"] == "authored" and clip.n_frames == t["authored_times"] == 1309
    assert clip.fps == 37.5  # 0.98667 time codes per sample at 37 time codes per second
    # one sentence: what the viewer does with the numbers, and what usdemo keeps
    assert any("so a viewer plays it at 0.649x speed; usdemo keeps the motion's own timing: 1309 frames "
               "at 37.5 fps" in w for w in warnings_seen), warnings_seen
    assert clip.meters_per_unit == 1.0 and clip.up_axis == "Y"


def test_elephant_drifting_time_codes_keep_every_sample(data_file):
    clip = read_usdskel(data_file(f"{USDSKEL}/{ELEPHANT}"),
                        {"skeleton": "/SoC_ElephantWithMonochord/Object/Elefant/_skel"})
    t = clip.metadata["usd_timing"]
    assert clip.n_frames == 3023 and clip.fps == 60.0
    assert 1e-5 < t["max_time_code_drift"] < 1e-3
    assert t["read"] == {"translations": "bulk", "rotations": "bulk", "scales": "default"}
    assert clip.meters_per_unit == 0.01
    assert clip.metadata["usd_skel_root"] == "/SoC_ElephantWithMonochord/Object/Elefant"


def test_elephant_without_skeleton_option_names_both(data_file):
    with pytest.raises(InputError) as info:
        read_usdskel(data_file(f"{USDSKEL}/{ELEPHANT}"))
    msg = str(info.value)
    assert "--skeleton" in msg and "Elefant/_skel" in msg and "Elefant_Monochord_Play/_skel" in msg


def test_two_keys_are_interpolated_on_stage_frames(data_file):
    clip = read_usdskel(data_file(f"{USDSKEL}/usd-wg/RiggedFigure.usdz"))
    t = clip.metadata["usd_timing"]
    assert t["authored_times"] == 2 and t["grid"] == "regular" and clip.n_frames == 31
    assert t["read"]["rotations"] == "interpolated"
    # the middle frame is neither key: interpolation happened
    assert not np.allclose(clip.rotations[15], clip.rotations[0], atol=1e-4)


def test_sparse_animation_fills_joints_from_rest(data_file):
    clip = read_usdskel(data_file(f"{USDSKEL}/openusd/usd__usdSkel__doxygen__skinnedArm.usda"))
    filled = clip.metadata["usd_rest_filled_joints"]
    assert len(filled) == 2 and clip.n_joints == 3
    for name in filled:
        j = clip.skeleton.index(name)
        np.testing.assert_allclose(clip.translations[:, j], clip.skeleton.rest_translations[j][None].repeat(clip.n_frames, 0))


def test_z_up_human_keeps_axis_and_names(data_file):
    seen: list[str] = []
    clip = read_usdskel(data_file(f"{USDSKEL}/openusd/usdImaging__usdImagingGL__testUsdImagingGLSkeleton__skeleton.usda"),
                        {"warn": seen.append})
    assert seen == ["the Skeleton </SkelChar/Skeleton>'s world transform is animated; it is baked into the root joints"]
    assert clip.up_axis == "Z" and clip.n_joints == 66
    assert len(set(clip.joints)) == 66
    assert all(p.rsplit("/", 1)[-1] == n or "/" in p for n, p in zip(clip.joints, clip.skeleton.joint_paths))


# -- files the tests write ------------------------------------------------------------------

IDENTITY = "((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1))"


def _mat(tx: float, ty: float, tz: float) -> str:
    return f"((1,0,0,0),(0,1,0,0),(0,0,1,0),({tx},{ty},{tz},1))"


def write_stage(tmp_path, body: str, *, name="t.usda", up="Y", mpu=0.01, tcps=24, fps=24) -> str:
    p = tmp_path / name
    p.write_text(f'#usda 1.0\n(\n    upAxis = "{up}"\n    metersPerUnit = {mpu}\n'
                 f"    timeCodesPerSecond = {tcps}\n    framesPerSecond = {fps}\n)\n{body}")
    return str(p)


def skeleton_prim(name: str, joints: list[str], anim_rel: str | None, children: str = "",
                  rest: list[str] | None = None) -> str:
    rest = rest or [_mat(0, 0, 0)] + [_mat(0, 1, 0)] * (len(joints) - 1)
    toks = ", ".join(f'"{j}"' for j in joints)
    rel = f"        rel skel:animationSource = <{anim_rel}>\n" if anim_rel else ""
    return (f'    def Skeleton "{name}" (prepend apiSchemas = ["SkelBindingAPI"])\n    {{\n'
            f"        uniform token[] joints = [{toks}]\n"
            f"        uniform matrix4d[] restTransforms = [{', '.join(rest)}]\n"
            f"        uniform matrix4d[] bindTransforms = [{', '.join([IDENTITY] * len(joints))}]\n"
            f"{rel}{children}    }}\n")


def anim_prim(name: str, joints: list[str], translations: str, rotations: str, scales: str) -> str:
    toks = ", ".join(f'"{j}"' for j in joints)
    return (f'        def SkelAnimation "{name}"\n        {{\n'
            f"            uniform token[] joints = [{toks}]\n"
            f"            float3[] translations{translations}\n"
            f"            quatf[] rotations{rotations}\n"
            f"            half3[] scales{scales}\n        }}\n")


JOINTS = ["Hips", "Hips/Spine", "Hips/Spine/Head"]


def test_animation_joints_in_another_order_are_mapped(tmp_path):
    # the animation lists Head, Hips, Spine; values tell them apart
    anim = anim_prim("Anim", ["Hips/Spine/Head", "Hips", "Hips/Spine"],
                     ".timeSamples = { 0: [(0,3,0), (0,1,0), (0,2,0)], 1: [(0,3,1), (0,1,1), (0,2,1)] }",
                     " = [(1,0,0,0), (0.7071068,0.7071068,0,0), (0.7071068,0,0.7071068,0)]",
                     " = [(1,1,1), (1,1,1), (2,2,2)]")
    body = 'def SkelRoot "Char"\n{\n' + skeleton_prim("Skel", JOINTS, "/Char/Skel/Anim", anim) + "}\n"
    path = write_stage(tmp_path, body)
    clip = read_usdskel(path)
    assert clip.joints == ("Hips", "Spine", "Head")
    np.testing.assert_allclose(clip.translations[:, :, 1], [[1, 2, 3], [1, 2, 3]])
    np.testing.assert_allclose(clip.translations[:, :, 2], [[0, 0, 0], [1, 1, 1]])
    np.testing.assert_allclose(clip.scales[0, 1], [2, 2, 2])
    np.testing.assert_allclose(np.abs(clip.rotations[0, 0]), [0.7071068, 0, 0, 0.7071068], atol=1e-6)
    assert clip.metadata["usd_rest_filled_joints"] == []
    assert_matches_usdskel(clip, path)


def test_binding_inherited_from_skelroot_and_sparse_keys_per_attribute(tmp_path):
    anim = anim_prim("Anim", ["Hips/Spine"],
                     ".timeSamples = { 0: [(0,1,0)], 10: [(0,2,0)] }",
                     ".timeSamples = { 0: [(1,0,0,0)], 4: [(0.7071068,0.7071068,0,0)], 7: [(0,1,0,0)] }",
                     " = [(1,1,1)]")
    body = ('def SkelRoot "Char" (prepend apiSchemas = ["SkelBindingAPI"])\n{\n'
            "    rel skel:animationSource = </Char/Anims/Anim>\n"
            + skeleton_prim("Skel", JOINTS, None)
            + '    def Scope "Anims"\n    {\n' + anim + "    }\n}\n")
    path = write_stage(tmp_path, body)
    clip = read_usdskel(path)
    t = clip.metadata["usd_timing"]
    assert t["grid"] == "regular" and t["per_attribute_times_differ"]
    assert clip.n_frames == 11 and clip.fps == 24.0
    assert clip.metadata["usd_animation"] == "/Char/Anims/Anim"
    np.testing.assert_allclose(clip.translations[5, 1], [0, 1.5, 0], atol=1e-6)
    assert sorted(clip.metadata["usd_rest_filled_joints"]) == ["Head", "Hips"]
    assert_matches_usdskel(clip, path)


def _two_skeletons(tmp_path):
    a = anim_prim("Anim", JOINTS, " = [(0,0,0), (0,1,0), (0,1,0)]",
                  ".timeSamples = { 0: [(1,0,0,0), (1,0,0,0), (1,0,0,0)], 1: [(0,1,0,0), (1,0,0,0), (1,0,0,0)] }",
                  " = [(1,1,1), (1,1,1), (1,1,1)]")
    b = anim_prim("Anim", ["Root"], " = [(0,0,0)]",
                  ".timeSamples = { 0: [(1,0,0,0)], 1: [(0,0,1,0)] }", " = [(1,1,1)]")
    body = ('def SkelRoot "A"\n{\n' + skeleton_prim("Skel", JOINTS, "/A/Skel/Anim", a) + "}\n"
            'def SkelRoot "B"\n{\n' + skeleton_prim("Skel", ["Root"], "/B/Skel/Anim", b,
                                                    rest=[_mat(0, 0, 0)]) + "}\n")
    return write_stage(tmp_path, body)


def test_two_skeletons_need_a_choice_and_the_message_lists_them(tmp_path):
    path = _two_skeletons(tmp_path)
    with pytest.raises(InputError) as info:
        read_usdskel(path)
    assert "</A/Skel>" in str(info.value) and "</B/Skel>" in str(info.value)
    assert read_usdskel(path, {"skeleton": "/B/Skel"}).n_joints == 1
    assert read_usdskel(path, {"skeleton": "/A"}).n_joints == 3  # a SkelRoot holding one
    with pytest.raises(InputError, match="no Skeleton at </C>"):
        read_usdskel(path, {"skeleton": "/C"})


def test_z_up_and_meters_per_unit_one_are_kept(tmp_path):
    a = anim_prim("Anim", JOINTS, " = [(0,0,0), (0,0,1), (0,0,1)]",
                  " = [(1,0,0,0), (1,0,0,0), (1,0,0,0)]", " = [(1,1,1), (1,1,1), (1,1,1)]")
    path = write_stage(tmp_path, 'def SkelRoot "R"\n{\n' + skeleton_prim("S", JOINTS, "/R/S/Anim", a) + "}\n",
                       up="Z", mpu=1)
    clip = read_usdskel(path)
    assert clip.up_axis == "Z" and clip.meters_per_unit == 1.0
    assert clip.n_frames == 1 and clip.metadata["usd_timing"]["grid"] == "static"
    assert clip.scales is None


def test_repeated_last_elements_fall_back_to_full_paths(tmp_path):
    joints = ["Hips", "Hips/L", "Hips/L/Hand", "Hips/R", "Hips/R/Hand"]
    a = anim_prim("Anim", joints, " = [" + ", ".join(["(0,1,0)"] * 5) + "]",
                  " = [" + ", ".join(["(1,0,0,0)"] * 5) + "]", " = [" + ", ".join(["(1,1,1)"] * 5) + "]")
    path = write_stage(tmp_path, 'def SkelRoot "R"\n{\n' + skeleton_prim("S", joints, "/R/S/Anim", a) + "}\n")
    clip = read_usdskel(path)
    assert clip.joints == ("Hips", "L", "Hips_L_Hand", "R", "Hips_R_Hand")
    assert clip.skeleton.joint_paths == tuple(joints)


def test_round_trip_through_the_writer_keeps_paths_and_values(tmp_path, data_file):
    src = data_file(f"{USDSKEL}/usd-wg/CesiumMan.usdz")
    clip = usdemo.read_clip(src)
    out = usdemo.write_clip(clip, tmp_path / "cesium.usda")
    back = usdemo.read_clip(out)
    assert back.joints == clip.joints and back.skeleton.joint_paths == clip.skeleton.joint_paths
    np.testing.assert_array_equal(back.skeleton.parents, clip.skeleton.parents)
    np.testing.assert_allclose(back.translations, clip.translations, atol=1e-6)
    np.testing.assert_allclose(np.abs(np.sum(back.rotations * clip.rotations, -1)), 1.0, atol=1e-6)
    assert back.n_frames == clip.n_frames and back.fps == clip.fps


@pytest.mark.parametrize("rel,skeleton", [(rel, s) for rel, v in sorted(REAL.items())
                                          if not isinstance(v, str) for s in v])
def test_usd_clip_layer_clip_is_the_same_within_float32(tmp_path, data_file, rel, skeleton):
    clip = usdemo.read_clip(data_file(f"{USDSKEL}/{rel}"), skeleton=skeleton, warn=lambda m: None)
    back = usdemo.read_clip(usdemo.write_clip(clip, tmp_path / "out.usdc"), warn=lambda m: None)
    assert back.skeleton.joint_paths == clip.skeleton.joint_paths and back.fps == clip.fps
    scale = max(1.0, float(np.max(np.abs(clip.translations))))
    np.testing.assert_allclose(back.translations, clip.translations, atol=1e-6 * scale)
    np.testing.assert_allclose(np.abs(np.sum(back.rotations * clip.rotations, -1)), 1.0, atol=1e-6)
    np.testing.assert_allclose(back.scales_or_ones(), clip.scales_or_ones(), atol=1e-3)


def test_bvh_layer_clip_layer_round_trip(tmp_path, data_file):
    src = data_file("bvh-quirks/20tab__test_freebvh.bvh")  # names with ':' get sanitised
    clip = usdemo.read_clip(src)
    first = usdemo.write_clip(clip, tmp_path / "a.usda")
    again = usdemo.read_clip(first)
    assert again.joints == clip.joints
    second = usdemo.write_clip(again, tmp_path / "b.usda")
    twice = usdemo.read_clip(second)
    for a, b in ((clip, again), (again, twice)):
        scale = max(1.0, float(np.max(np.abs(a.translations))))
        np.testing.assert_allclose(b.translations, a.translations, atol=2e-7 * scale)
        np.testing.assert_allclose(np.abs(np.sum(b.rotations * a.rotations, -1)), 1.0, atol=1e-6)
        assert b.fps == a.fps and b.n_frames == a.n_frames  # 1 / 0.0333333, not snapped to 30
    assert twice.skeleton.joint_paths == again.skeleton.joint_paths


def test_reader_is_the_builtin_for_usd_extensions():
    from usdemo.plugins import get_host
    for ext in (".usda", ".usdc", ".usd", ".usdz"):
        assert get_host().by_extension("reader", f"x{ext}").name == "usdskel"


# -- the frame-grid decision itself ---------------------------------------------------------

def test_grid_authored_when_dense_and_regular_else_stage_frames():
    dense = decide_grid([np.arange(10) * 1.0000001 + 1], time_codes_per_second=60, frames_per_second=60)
    assert dense.kind == "authored" and dense.fps == 60.0 and dense.n_frames == 10
    for rate in (23.976, 1 / 0.0333333, 29.97):  # one sample per time code: the layer's own rate
        assert decide_grid([np.arange(10.0)], time_codes_per_second=rate, frames_per_second=rate).fps == rate
    sparse = decide_grid([np.array([0.0, 30.0])], time_codes_per_second=24, frames_per_second=24)
    assert sparse.kind == "regular" and sparse.n_frames == 31
    gap = decide_grid([np.array([0.0, 1, 2, 4, 5])], time_codes_per_second=24, frames_per_second=24)
    assert gap.kind == "regular" and gap.n_frames == 6
    half = decide_grid([np.array([0.0, 1.5, 3.0])], time_codes_per_second=24, frames_per_second=24)
    assert half.kind == "regular" and half.facts["keys_between_frames"] == 1
    static = decide_grid([], time_codes_per_second=24, frames_per_second=24)
    assert static.kind == "static" and static.n_frames == 1


def test_snap_rate():
    assert snap_rate(59.999997) == 60.0
    assert snap_rate(23.976, declared=23.976) == 23.976  # the declared rate wins over NTSC
    assert snap_rate(1 / 0.0333333 + 1e-9, declared=1 / 0.0333333) == 1 / 0.0333333
    assert snap_rate(37.50004, declared=37.0) == 37.5
    assert snap_rate(37.50004) == 37.5
    assert snap_rate(24000 / 1001 + 1e-7) == pytest.approx(24000 / 1001, abs=1e-12)
    assert snap_rate(41.234567) == 41.234567


@pytest.mark.parametrize("ext", [".usda", ".usd", ".usdc", ".usdz"])
def test_every_usd_container_reads_the_same(tmp_path, ext):
    from pxr import Sdf, UsdUtils
    anim = anim_prim("Anim", JOINTS, ".timeSamples = { 0: [(0,0,0), (0,1,0), (0,1,0)], 1: [(1,0,0), (0,1,0), (0,1,0)] }",
                     " = [(1,0,0,0), (0.7071068,0.7071068,0,0), (1,0,0,0)]", " = [(1,1,1), (1,1,1), (1,1,1)]")
    text = write_stage(tmp_path, 'def SkelRoot "R"\n{\n' + skeleton_prim("S", JOINTS, "/R/S/Anim", anim) + "}\n")
    path = tmp_path / f"copy{ext}"
    if ext == ".usdz":
        assert UsdUtils.CreateNewUsdzPackage(text, str(path))
    else:
        assert Sdf.Layer.FindOrOpen(text).Export(str(path))
    ref, clip = read_usdskel(text), usdemo.read_clip(path)
    assert clip.n_frames == 2 and clip.joints == ref.joints
    np.testing.assert_allclose(clip.translations, ref.translations)
    np.testing.assert_allclose(clip.rotations, ref.rotations)


def test_a_layer_offset_is_applied_and_the_bulk_path_steps_aside(tmp_path):
    anim = anim_prim("Anim", JOINTS, ".timeSamples = { 0: [(0,0,0), (0,1,0), (0,1,0)], 1: [(1,0,0), (0,1,0), (0,1,0)], 2: [(2,0,0), (0,1,0), (0,1,0)] }",
                     " = [(1,0,0,0), (1,0,0,0), (1,0,0,0)]", " = [(1,1,1), (1,1,1), (1,1,1)]")
    write_stage(tmp_path, 'def SkelRoot "R"\n{\n' + skeleton_prim("S", JOINTS, "/R/S/Anim", anim) + "}\n",
                name="inner.usda")
    outer = tmp_path / "outer.usda"
    outer.write_text('#usda 1.0\n(\n    subLayers = [@./inner.usda@ (offset = 10)]\n)\n')
    clip = read_usdskel(outer)
    t = clip.metadata["usd_timing"]
    assert t["first_time_code"] == 10.0 and clip.n_frames == 3
    assert t["read"]["translations"] == "interpolated"  # the layer's own times are not the stage's
    np.testing.assert_allclose(clip.translations[:, 0, 0], [0, 1, 2])
    assert_matches_usdskel(clip, outer)


INSTANCED = '''#usda 1.0
def SkelRoot "Proto"
{
SKELETON}
def Xform "World"
{
    def "A" (
        instanceable = true
        prepend references = </Proto>
    )
    {
    }
    def "B" (
        instanceable = true
        prepend references = </Proto>
    )
    {
    }
}
'''


def test_skeletons_inside_instances_read_with_instance_paths(tmp_path):
    anim = anim_prim("Anim", JOINTS, " = [(0,0,0), (0,1,0), (0,1,0)]",
                     ".timeSamples = { 1: [(1,0,0,0), (1,0,0,0), (1,0,0,0)], 2: [(0,1,0,0), (1,0,0,0), (1,0,0,0)] }",
                     " = [(1,1,1), (1,1,1), (1,1,1)]")
    path = tmp_path / "inst.usda"
    path.write_text(INSTANCED.replace("SKELETON", skeleton_prim("Skel", JOINTS, "/Proto/Skel/Anim", anim)))
    with pytest.raises(InputError) as info:
        read_usdskel(path)
    assert "</World/B/Skel>" in str(info.value) and "</World/B/Skel/Anim>" in str(info.value)
    assert "Prototype" not in str(info.value)
    clip = read_usdskel(path, {"skeleton": "/World/B/Skel"})
    assert clip.metadata["usd_animation"] == "/World/B/Skel/Anim" and clip.n_frames == 2
    assert_matches_usdskel(clip, path)
