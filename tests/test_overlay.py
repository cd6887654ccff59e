"""Override layers over existing assets: composed, they play the new motion; the asset is untouched;
the layer holds only animation."""
from __future__ import annotations

import os

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdSkel

import usdemo
from usdemo import rotations as rot
from usdemo.atomic import sha256_file
from usdemo.cli import main
from usdemo.errors import OutputError
from usdemo.usd.validate import failed, validate_file

CESIUM = "usdskel/usd-wg/CesiumMan.usdz"
ELEPHANT = "usdskel/usd-wg/SoC-ElephantWithMonochord.usdc"
ELEFANT_SKEL = "/SoC_ElephantWithMonochord/Object/Elefant/_skel"
MONOCHORD_SKEL = "/SoC_ElephantWithMonochord/Object/Elefant_Monochord_Play/_skel"


def composed(layer_path, skeleton: str):
    """(stage, SkeletonQuery); the query is only valid while the stage is alive."""
    stage = Usd.Stage.Open(str(layer_path))
    prim = stage.GetPrimAtPath(skeleton)
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root.Find(prim), Usd.PrimDefaultPredicate)
    return stage, cache.GetSkelQuery(UsdSkel.Skeleton(prim))


def skel_space(query, times) -> np.ndarray:
    """(T, J, 4, 4) joint transforms in skeleton space, as UsdSkel composes them."""
    return np.array([np.array(query.ComputeJointSkelTransforms(float(t))) for t in times])


def new_motion(clip):
    """The clip with a bent second joint and the root moved: visibly different motion."""
    q = np.array(clip.rotations)
    bend = rot.from_euler("XYZ", np.array([0.0, 0.0, 25.0]))
    q[:, 1] = rot.compose(q[:, 1], bend)
    t = np.array(clip.translations)
    t[:, 0] += np.linspace(0.0, 0.5, clip.n_frames)[:, None] * np.array([1.0, 0.0, 0.0])
    return clip.replace(rotations=q, translations=t)


def assert_world_is(query, times, clip, frames):
    mats = skel_space(query, times)
    pos, wq = clip.world()
    scale = max(1.0, float(np.max(np.abs(pos))))
    np.testing.assert_allclose(mats[:, :, 3, :3], pos[frames], atol=2e-5 * scale)
    if clip.scales is None or np.allclose(clip.scales, 1.0):
        ours = np.swapaxes(rot.to_matrix(wq[frames]), -1, -2)
        np.testing.assert_allclose(mats[:, :, :3, :3], ours, atol=2e-5)


def layer_prims(path):
    layer = Sdf.Layer.FindOrOpen(str(path))
    specs = []
    layer.Traverse(layer.pseudoRoot.path, lambda p: specs.append(p) if p.IsPrimPath() else None)
    return layer, [layer.GetPrimAtPath(p) for p in specs]


@pytest.fixture
def cesium(data_file, tmp_path):
    return data_file(CESIUM)


def test_over_layer_plays_the_new_motion_and_leaves_the_asset(tmp_path, cesium):
    before = sha256_file(cesium)
    clip = usdemo.read_clip(cesium)
    motion = new_motion(clip)
    out = usdemo.write_clip(motion, tmp_path / "anim.usda", over=cesium, inputs=[cesium])
    assert sha256_file(cesium) == before
    stage, query = composed(out, clip.metadata["usd_skeleton"])
    frames = np.array([0, 7, 23, 47])
    times = stage.GetStartTimeCode() + frames  # CesiumMan: 24 time codes per second, 24 fps
    assert stage.GetStartTimeCode() == clip.metadata["usd_timing"]["first_time_code"]
    assert_world_is(query, times, motion, frames)
    # and it is not the asset's motion any more
    asset_stage, asset_query = composed(cesium, clip.metadata["usd_skeleton"])  # keep the stage alive
    orig = skel_space(asset_query, times)
    assert np.max(np.abs(orig[:, :, 3, :3] - skel_space(query, times)[:, :, 3, :3])) > 0.05
    assert_world_is(asset_query, times, clip, frames)


def test_over_layer_holds_only_animation(tmp_path, cesium):
    clip = usdemo.read_clip(cesium)
    out = usdemo.write_clip(new_motion(clip), tmp_path / "anim.usda", over=cesium)
    layer, prims = layer_prims(out)
    assert len(layer.subLayerPaths) == 1 and not os.path.isabs(layer.subLayerPaths[0])
    assert os.path.samefile(os.path.join(tmp_path, layer.subLayerPaths[0]), cesium)
    assert all(p.specifier == Sdf.SpecifierOver for p in prims)
    assert all(p.typeName in ("", "SkelAnimation") for p in prims)
    authored = {p.path.pathString: sorted(p.attributes.keys()) for p in prims if p.attributes}
    assert authored == {clip.metadata["usd_animation"]: ["rotations", "scales", "translations"]}
    assert os.path.getsize(out) < os.path.getsize(cesium)
    assert layer.timeCodesPerSecond == 24 and layer.framesPerSecond == 24
    assert layer.pseudoRoot.GetInfo("metersPerUnit") == 1.0
    assert layer.customLayerData["usdemo"]["over"]["asset_sha256"] == sha256_file(cesium)


def test_usdemo_check_passes_on_the_over_layer(tmp_path, cesium, capsys):
    out = usdemo.write_clip(new_motion(usdemo.read_clip(cesium)), tmp_path / "anim.usda", over=cesium)
    assert not failed(validate_file(out))
    assert main(["check", str(out)]) == 0


def test_joints_the_clip_lacks_keep_the_assets_animation(tmp_path, cesium):
    clip = usdemo.read_clip(cesium)
    leaf = next(j for j in range(clip.n_joints) if j not in clip.skeleton.parents)
    kept = [n for i, n in enumerate(clip.joints) if i != leaf]
    partial = new_motion(clip).with_joints(kept)
    out = usdemo.write_clip(partial, tmp_path / "anim.usda", over=cesium,
                            warn=lambda m: None)
    back = usdemo.read_clip(out)
    np.testing.assert_allclose(np.abs(np.sum(back.rotations[:, leaf] * clip.rotations[:, leaf], -1)), 1, atol=1e-6)
    np.testing.assert_allclose(back.translations[:, leaf], clip.translations[:, leaf], atol=1e-6)
    j1 = back.skeleton.index(partial.joints[1])
    np.testing.assert_allclose(np.abs(np.sum(back.rotations[:, j1] * partial.rotations[:, 1], -1)), 1, atol=1e-6)


def test_cli_convert_over_round_trips_the_asset(tmp_path, cesium, capsys):
    before = sha256_file(cesium)
    out = tmp_path / "anim.usda"
    assert main(["convert", str(cesium), "-o", str(out), "--over"]) == 0
    assert sha256_file(cesium) == before
    clip = usdemo.read_clip(cesium)
    stage, query = composed(out, clip.metadata["usd_skeleton"])
    times = stage.GetStartTimeCode() + np.array([0, 10, 40])
    asset_stage, asset_query = composed(cesium, clip.metadata["usd_skeleton"])  # keep the stage alive
    np.testing.assert_allclose(skel_space(query, times), skel_space(asset_query, times), atol=1e-5)
    assert main(["check", str(out)]) == 0


def test_cli_convert_over_hashes_the_asset_once(tmp_path, cesium, monkeypatch, capsys):
    import usdemo.provenance
    import usdemo.usd.overlay
    import usdemo.usd.reader
    hashed = []

    def counting(path, *args):
        hashed.append(os.path.abspath(path))
        return sha256_file(path, *args)
    for module in (usdemo.usd.reader, usdemo.usd.overlay, usdemo.provenance):
        monkeypatch.setattr(module, "sha256_file", counting)
    out = tmp_path / "anim.usda"
    assert main(["convert", str(cesium), "-o", str(out), "--over"]) == 0
    assert hashed == [os.path.abspath(cesium)]  # the reader's hash serves sources and over
    prov = Sdf.Layer.FindOrOpen(str(out)).customLayerData["usdemo"]
    assert prov["over"]["asset_sha256"] == prov["sources"]["0"]["sha256"] == sha256_file(cesium)


def test_only_the_chosen_skeleton_of_two_is_overridden(tmp_path, data_file):
    asset = data_file(ELEPHANT)
    clip = usdemo.read_clip(asset, skeleton=ELEFANT_SKEL)
    short = clip.sample_at(np.arange(0, 120, dtype=float))  # 120 frames keep the test fast
    motion = new_motion(short)
    out = usdemo.write_clip(motion, tmp_path / "elephant_over.usdc", over=asset)
    stage, query = composed(out, ELEFANT_SKEL)
    assert stage.GetTimeCodesPerSecond() == 60 and stage.GetEndTimeCode() - stage.GetStartTimeCode() == 119
    frames = np.array([0, 50, 119])
    assert_world_is(query, stage.GetStartTimeCode() + frames, motion, frames)
    # the monochord keeps its own 3023 samples
    mono = UsdSkel.Animation(stage.GetPrimAtPath(
        "/SoC_ElephantWithMonochord/Object/Elefant_Monochord_Play/_anim")).GetRotationsAttr()
    assert len(mono.GetTimeSamples()) == 3023
    _, prims = layer_prims(out)
    assert [p.path.pathString for p in prims if p.attributes] == [clip.metadata["usd_animation"]]


ASSET_NO_ANIM = '''#usda 1.0
(
    defaultPrim = "Char"
    metersPerUnit = 1
    upAxis = "Y"
    timeCodesPerSecond = 30
    framesPerSecond = 30
)
def SkelRoot "Char"
{
    def Skeleton "Skel"
    {
        uniform token[] joints = ["Hips", "Hips/Spine", "Hips/Spine/Head"]
        uniform matrix4d[] restTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,1,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0.5,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0.5,0,1))]
        uniform matrix4d[] bindTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,1,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,1.5,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,2,0,1))]
    }
    def Mesh "Body"
    {
    }
}
'''


def test_asset_without_animation_gets_a_new_bound_skelanimation(tmp_path):
    asset = tmp_path / "asset" / "char.usda"
    asset.parent.mkdir()
    asset.write_text(ASSET_NO_ANIM)
    before = sha256_file(asset)
    # a centimetre clip of the same skeleton: 10 frames at 30 fps
    from usdemo.clip import Clip, Skeleton
    sk = Skeleton(joints=("Hips", "Spine", "Head"), parents=np.array([-1, 0, 1]),
                  rest_translations=[[0, 100, 0], [0, 50, 0], [0, 50, 0]],
                  rest_rotations=np.tile(rot.IDENTITY, (3, 1)))
    angles = np.zeros((10, 3, 3))
    angles[:, 1, 2] = np.linspace(0, 40, 10)
    q = rot.from_euler("XYZ", angles)
    t = np.tile(sk.rest_translations, (10, 1, 1))
    t[:, 0, 0] = np.linspace(0, 90, 10)
    clip = Clip(skeleton=sk, translations=t, rotations=q, fps=30.0, meters_per_unit=0.01)
    out = usdemo.write_clip(clip, tmp_path / "shots" / "over.usda", over=asset)
    assert sha256_file(asset) == before
    stage, query = composed(out, "/Char/Skel")
    assert str(query.GetAnimQuery().GetPrim().GetPath()) == "/Char/Skel/Animation"
    assert UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Skel")).GetPrim().HasAPI(UsdSkel.BindingAPI)
    frames = np.array([0, 4, 9])
    in_metres = clip.replace(translations=clip.translations * 0.01, meters_per_unit=1.0)
    assert_world_is(query, frames.astype(float), in_metres, frames)
    assert Sdf.Layer.FindOrOpen(str(out)).subLayerPaths[0] == "../asset/char.usda"
    assert main(["check", str(out)]) == 0


SPARSE_ANIM = """    def Skeleton "Skel" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        rel skel:animationSource = </Char/Skel/Anim>
        def SkelAnimation "Anim"
        {
            uniform token[] joints = ["Hips/Spine"]
            float3[] translations = [(0, 0.5, 0)]
            quatf[] rotations.timeSamples = { 0: [(1, 0, 0, 0)], 9: [(0.7071068, 0.7071068, 0, 0)] }
            half3[] scales = [(1, 1, 1)]
        }
"""


def test_an_animation_of_some_joints_gets_defaults_for_its_longer_joint_list(tmp_path):
    """The asset animates one joint with one-value defaults; the layer lists three joints, so
    a default of one value under them was an invalid stage (usdemo check: 'translations has
    1 values for 3 joints at the default value')."""
    asset = tmp_path / "char.usda"
    asset.write_text(ASSET_NO_ANIM.replace('    def Skeleton "Skel"\n    {\n', SPARSE_ANIM))
    assert main(["check", str(asset)]) == 0
    from usdemo.clip import Clip, Skeleton
    sk = Skeleton(joints=("Hips", "Spine", "Head"), parents=np.array([-1, 0, 1]),
                  rest_translations=[[0, 1, 0], [0, 0.5, 0], [0, 0.5, 0]],
                  rest_rotations=np.tile(rot.IDENTITY, (3, 1)))
    angles = np.zeros((10, 3, 3))
    angles[:, 2, 2] = np.linspace(0, 40, 10)
    t = np.tile(sk.rest_translations, (10, 1, 1))
    t[:, 0, 0] = np.linspace(0, 0.9, 10)
    clip = Clip(skeleton=sk, translations=t, rotations=rot.from_euler("XYZ", angles), fps=30.0,
                meters_per_unit=1.0)
    out = usdemo.write_clip(clip, tmp_path / "over.usda", over=asset)
    stage, query = composed(out, "/Char/Skel")
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/Char/Skel/Anim"))
    assert len(anim.GetJointsAttr().Get()) == 3
    for attr in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr()):
        assert len(attr.Get(Usd.TimeCode.Default())) == 3
    frames = np.array([0, 4, 9])
    assert_world_is(query, frames.astype(float), clip, frames)
    assert not failed(validate_file(out))
    assert main(["check", str(out)]) == 0


def test_a_clip_sharing_no_joint_is_refused_and_nothing_written(tmp_path, cesium):
    clip = usdemo.read_clip(cesium)
    from usdemo.clip import Skeleton
    sk = clip.skeleton
    renamed = Skeleton(joints=tuple(f"x{j}" for j in range(sk.n_joints)), parents=sk.parents,
                       rest_translations=sk.rest_translations, rest_rotations=sk.rest_rotations)
    with pytest.raises(OutputError, match="shares no joint"):
        usdemo.write_clip(clip.replace(skeleton=renamed, metadata={}), tmp_path / "o.usda", over=cesium)
    assert list(tmp_path.iterdir()) == []


def test_clip_rate_other_than_the_assets_maps_frames_to_its_time_codes(tmp_path):
    asset = tmp_path / "char.usda"
    asset.write_text(ASSET_NO_ANIM)  # 30 time codes per second
    from usdemo.clip import Clip, Skeleton
    sk = Skeleton(joints=("Hips", "Spine", "Head"), parents=np.array([-1, 0, 1]),
                  rest_translations=[[0, 1, 0], [0, 0.5, 0], [0, 0.5, 0]],
                  rest_rotations=np.tile(rot.IDENTITY, (3, 1)))
    angles = np.zeros((7, 3, 3))
    angles[:, 1, 0] = np.linspace(0, 60, 7)
    clip = Clip(skeleton=sk, translations=np.tile(sk.rest_translations, (7, 1, 1)),
                rotations=rot.from_euler("XYZ", angles), fps=60.0, meters_per_unit=1.0)
    out = usdemo.write_clip(clip, tmp_path / "over.usda", over=asset)
    stage, query = composed(out, "/Char/Skel")
    anim = UsdSkel.Animation(query.GetAnimQuery().GetPrim())
    assert list(anim.GetRotationsAttr().GetTimeSamples()) == [0, 0.5, 1, 1.5, 2, 2.5, 3]
    assert stage.GetEndTimeCode() == 3.0
    assert_world_is(query, np.array([0.5, 2.0]), clip, np.array([1, 4]))


def test_an_asset_with_a_zero_time_code_rate_is_refused_naming_it(tmp_path):
    asset = tmp_path / "char.usda"
    asset.write_text(ASSET_NO_ANIM.replace("timeCodesPerSecond = 30", "timeCodesPerSecond = 0"))
    from usdemo.clip import Clip, Skeleton
    from usdemo.errors import InputError
    sk = Skeleton(joints=("Hips", "Spine", "Head"), parents=np.array([-1, 0, 1]),
                  rest_translations=[[0, 1, 0], [0, 0.5, 0], [0, 0.5, 0]],
                  rest_rotations=np.tile(rot.IDENTITY, (3, 1)))
    clip = Clip(skeleton=sk, translations=np.tile(sk.rest_translations, (3, 1, 1)),
                rotations=np.tile(rot.IDENTITY, (3, 3, 1)), fps=30.0, meters_per_unit=1.0)
    with pytest.raises(InputError, match="timeCodesPerSecond is 0") as info:
        usdemo.write_clip(clip, tmp_path / "over.usda", over=asset)
    assert info.value.path == os.fspath(asset)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["char.usda"]


def test_transfer_over_the_target_asset(tmp_path, cesium, capsys):
    """usdemo transfer ... TARGET.usdz --over: the output overrides the target asset."""
    clip = usdemo.read_clip(cesium)
    emotional = usdemo.write_clip(new_motion(clip), tmp_path / "emotional.usda", over=cesium)
    out = tmp_path / "result.usda"
    before = sha256_file(cesium)
    assert main(["transfer", "--neutral", str(cesium), "--emotional", str(emotional), str(cesium),
                 "-o", str(out), "--over"]) == 0
    assert sha256_file(cesium) == before
    layer = Sdf.Layer.FindOrOpen(str(out))
    assert os.path.samefile(os.path.join(tmp_path, layer.subLayerPaths[0]), cesium)
    result = usdemo.read_clip(out)
    assert result.skeleton.joint_paths == clip.skeleton.joint_paths
    # the emotion moved the motion away from the neutral target
    assert np.max(np.abs(result.world()[0] - clip.world()[0][:result.n_frames])) > 1e-3
    assert main(["check", str(out)]) == 0


def test_over_a_file_that_is_not_usd_is_refused(tmp_path, data_file):
    bvh = data_file("bvh-quirks/bvhanim__test_simple.bvh")
    clip = usdemo.read_clip(bvh)
    with pytest.raises(OutputError, match="not one"):
        usdemo.write_clip(clip, tmp_path / "o.usda", over=bvh)
    assert list(tmp_path.iterdir()) == []


def test_an_instanced_skeleton_is_refused_with_the_reason(tmp_path):
    from test_usdskel_reader import INSTANCED, JOINTS, anim_prim, skeleton_prim
    anim = anim_prim("Anim", JOINTS, " = [(0,0,0), (0,1,0), (0,1,0)]",
                     ".timeSamples = { 1: [(1,0,0,0), (1,0,0,0), (1,0,0,0)], 2: [(0,1,0,0), (1,0,0,0), (1,0,0,0)] }",
                     " = [(1,1,1), (1,1,1), (1,1,1)]")
    asset = tmp_path / "inst.usda"
    asset.write_text(INSTANCED.replace("SKELETON", skeleton_prim("Skel", JOINTS, "/Proto/Skel/Anim", anim)))
    clip = usdemo.read_clip(asset, skeleton="/World/B/Skel")
    with pytest.raises(OutputError, match="inside an instance"):
        usdemo.write_clip(clip, tmp_path / "out" / "o.usda", over=asset)
    assert not (tmp_path / "out" / "o.usda").exists()
