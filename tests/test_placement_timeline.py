"""Issue 15 items 1 and 2: a converted layer shows the character where and when the source did.

1. Placement: world joint positions of every shared UsdSkel file (every animated Skeleton on it),
   input against output, at several times, for .usda, .usdc and .bvh outputs. USD positions
   are OpenUSD's own (``UsdSkel.SkeletonQuery.ComputeJointWorldTransforms``), not usdemo's.
2. Timeline: the output's time codes are the source's (on its frame grid), ``--start-frame``
   moves them, and apply/transfer outputs start where their target does.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

from usdemo import api, samples
from usdemo.cli import main
from usdemo.errors import InputError
from usdemo.placement import bake_placement, similarity

USDSKEL_DIR = "usdskel"
#: Files in the shared folder that hold no joint animation (blend shapes only, or a skeleton
#: with no SkelAnimation): the reader refuses them, which the test checks.
NOT_ANIMATED = ("blendshapes", "jointInfluences", "populate")


def _shared_usd_files(data_dir: Path) -> list[Path]:
    files = sorted(p for p in (data_dir / USDSKEL_DIR).rglob("*") if p.suffix in (".usda", ".usdc", ".usdz"))
    assert len(files) >= 25, f"expected the shared UsdSkel files under {data_dir / USDSKEL_DIR}"
    return files


def _skeletons(path: Path) -> list[str]:
    stage = Usd.Stage.Open(str(path))
    return [str(p.GetPath()) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)]


def usd_world_positions(path: Path, skeleton: str, times: np.ndarray) -> np.ndarray:
    """(T, J, 3) joint world positions OpenUSD computes for ``skeleton`` at ``times``, in metres."""
    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath(skeleton)
    query = UsdSkel.Cache().GetSkelQuery(UsdSkel.Skeleton(prim))
    out = []
    for t in times:
        xfc = UsdGeom.XformCache(Usd.TimeCode(float(t)))
        m = np.array(query.ComputeJointWorldTransforms(xfc))  # (J, 4, 4) row-vector
        out.append(m[:, 3, :3])
    return np.array(out) * UsdGeom.GetStageMetersPerUnit(stage)


def _output_skeleton(path: Path) -> str:
    (skel,) = _skeletons(path)
    return skel


def _read(path: Path, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return api.read_clip(path, **options)


def _cases(data_dir: Path):
    for path in _shared_usd_files(data_dir):
        for skel in _skeletons(path):
            try:
                clip = _read(path, skeleton=skel)
            except InputError as exc:
                assert any(k in path.name for k in NOT_ANIMATED), f"{path.name} {skel}: {exc}"
                continue
            yield path, skel, clip


def _input_times(path: Path, skel: str, clip) -> np.ndarray:
    """The source time codes the clip's frames were read at (authored ones when drifting)."""
    facts = clip.metadata["usd_timing"]
    if facts["grid"] == "authored":
        stage = Usd.Stage.Open(str(path))
        binding = UsdSkel.Cache()
        query = binding.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath(skel)))
        anim = UsdSkel.Animation(query.GetAnimQuery().GetPrim())
        times = sorted(set().union(*(a.GetTimeSamples() for a in (
            anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr()))))
        return np.array(times)
    first = facts.get("first_time_code") or 0.0
    return first + np.arange(clip.n_frames) * (facts["time_codes_per_second"] / facts["frames_per_second"])


def _frames(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, 5).round().astype(int))


def _quat_norm_error(path: Path, skel: str, times: np.ndarray) -> float:
    """Largest | |q| - 1 | of the source's rotations at ``times``: usdemo reads rotations
    normalised, OpenUSD turns a non-unit quatf into a matrix as it is (BrainStem's are off by
    3.5e-6), so world positions may differ by that much per joint of a chain."""
    stage = Usd.Stage.Open(str(path))
    query = UsdSkel.Cache().GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath(skel)))
    attr = UsdSkel.Animation(query.GetAnimQuery().GetPrim()).GetRotationsAttr()
    worst = 0.0
    for t in times:
        q = np.array([[x.GetReal(), *x.GetImaginary()] for x in (attr.Get(float(t)) or ())])
        if len(q):
            worst = max(worst, float(np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0))))
    return worst


def _tolerance(pos: np.ndarray, clip, norm_error: float) -> float:
    # float32 storage of joint values: ~1e-7 relative per value, a few values deep; plus a
    # source's non-unit quaternions (2 * error per joint, down the deepest chain)
    depth = int(np.max([len(p.split("/")) for p in clip.skeleton.paths()]))
    size = max(1.0, float(np.max(np.abs(pos))))
    return size * (2e-6 + 2.0 * norm_error * depth)


@pytest.mark.parametrize("ext", [".usda", ".usdc", ".bvh"])
def test_1_placement_world_joint_positions_kept(data_dir, tmp_path, ext):
    checked = 0
    placed = 0
    for path, skel, clip in _cases(data_dir):
        out = tmp_path / f"{path.stem}_{checked}{ext}"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            api.write_clip(clip, out)
        frames = _frames(clip.n_frames)
        in_times = _input_times(path, skel, clip)[frames]
        want = usd_world_positions(path, skel, in_times)
        tol = _tolerance(want, clip, _quat_norm_error(path, skel, in_times))
        if ext == ".bvh":
            back = _read(out)  # centimetres, as the writer writes them
            got = back.placed_world()[0][frames] * back.meters_per_unit
            if clip.up_axis == "Z":  # BVH is Y-up: the writer turns a Z-up stage -90 deg about X
                want = want[..., [0, 2, 1]] * [1, 1, -1]
        else:
            got = usd_world_positions(out, _output_skeleton(out), clip.time_codes()[frames])
        np.testing.assert_allclose(got, want, rtol=0, atol=tol, err_msg=f"{path.name} {skel}")
        checked += 1
        placed += clip.placement is not None or clip.metadata["usd_placement"] != "identity"
    assert checked >= 20 and placed >= 5  # CesiumMan, BrainStem, the Rigged*, the animated SkelRoot


def test_1_placement_is_authored_on_the_skel_root_or_baked(data_file, tmp_path):
    cesium = data_file("usdskel/usd-wg/CesiumMan.usdz")
    rc = main(["convert", str(cesium), "-o", str(tmp_path / "c.usda")])
    assert rc == 0
    stage = Usd.Stage.Open(str(tmp_path / "c.usda"))
    root = UsdGeom.Xformable(stage.GetDefaultPrim())
    np.testing.assert_allclose(np.array(root.ComputeLocalToWorldTransform(1.0)),
                               _read(cesium).placement, atol=1e-12)
    # standing along Y as the source stage shows it (the report: height along Z)
    pos = usd_world_positions(tmp_path / "c.usda", _output_skeleton(tmp_path / "c.usda"), [1.0])
    extent = np.ptp(pos[0], axis=0)
    assert np.argmax(extent) == 1
    # an animated SkelRoot transform is baked into the root joints, and the reader says so
    animated = data_file("usdskel/openusd/usdImaging__usdImagingGL__testUsdImagingGLSkeleton__skeleton.usda")
    with pytest.warns(UserWarning, match="world transform is animated; it is baked into the root joints"):
        clip = api.read_clip(animated)
    assert clip.placement is None and clip.metadata["usd_placement"] == "baked into the root joints"


def test_1_bake_placement_similarity_and_approximation():
    clip = samples.neutral_walk()
    turn = np.array([[2, 0, 0, 0], [0, 0, -2, 0], [0, 2, 0, 0], [5, 1, 0, 1.0]])  # 2x, -90 about X
    placed = clip.replace(placement=turn)
    baked, error = bake_placement(placed)
    assert error == 0.0 and baked.placement is None
    np.testing.assert_allclose(baked.world()[0], placed.placed_world()[0], atol=1e-9)
    assert similarity(turn).exact
    shear = np.eye(4)
    shear[1, 0] = 0.3
    _, error = bake_placement(clip.replace(placement=shear))
    assert error > 1e-3  # measured, not hidden


# -- 2. timeline ----------------------------------------------------------------------------

def _sample_times(path: Path) -> np.ndarray:
    stage = Usd.Stage.Open(str(path))
    anims = [UsdSkel.Animation(p) for p in stage.Traverse() if p.IsA(UsdSkel.Animation)]
    (anim,) = anims
    return np.array(anim.GetRotationsAttr().GetTimeSamples())


def test_2_timeline_real_files_keep_their_time_codes(data_dir, tmp_path):
    for path, skel, clip in _cases(data_dir):
        if clip.n_frames < 2:
            continue
        out = tmp_path / f"{path.stem}.usdc"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            api.write_clip(clip, out, force=True)
        got = _sample_times(out)
        source = _input_times(path, skel, clip)
        # on the source's frame grid: within a hundredth of a frame of the authored codes
        step = clip.timeline_rate / clip.fps
        np.testing.assert_allclose(got, source, rtol=0, atol=0.01 * step, err_msg=path.name)
        assert got[0] == clip.start_time_code
        stage = Usd.Stage.Open(str(out))
        assert stage.GetStartTimeCode() == got[0] and stage.GetEndTimeCode() == got[-1]


def test_2_timeline_drifting_elephant_lands_on_whole_frames(data_file, tmp_path):
    elephant = data_file("usdskel/usd-wg/SoC-ElephantWithMonochord.usdc")
    out = tmp_path / "e.usda"
    rc = main(["convert", str(elephant), "--skeleton",
               "/SoC_ElephantWithMonochord/Object/Elefant/_skel", "-o", str(out)])
    assert rc == 0
    times = _sample_times(out)
    np.testing.assert_array_equal(times, np.arange(1, 3024, dtype=float))  # was 0 ... 3022


def _generated_1001(tmp_path: Path) -> dict[str, Path]:
    """Neutral walk, tired walk and a neutral run as layers starting at time code 1001."""
    out = {}
    for name, clip in zip(("neutral", "emotional", "target"),
                          (samples.neutral_walk(), samples.tired_walk(), samples.neutral_run())):
        p = out[name] = tmp_path / f"{name}.usda"
        api.write_clip(clip.replace(start_time_code=1001.0), p)
    return out


def test_2_timeline_generated_layer_at_1001_through_convert_apply_transfer(tmp_path, capsys):
    src = _generated_1001(tmp_path)
    assert _sample_times(src["target"])[0] == 1001.0
    assert main(["convert", str(src["target"]), "-o", str(tmp_path / "c.usda")]) == 0
    np.testing.assert_array_equal(_sample_times(tmp_path / "c.usda"), _sample_times(src["target"]))
    comp = tmp_path / "x.emotion.usda"
    assert main(["extract", "--neutral", str(src["neutral"]), "--emotional", str(src["emotional"]),
                 "-o", str(comp)]) == 0
    assert main(["apply", str(comp), str(src["target"]), "-o", str(tmp_path / "a.usda")]) == 0
    assert _sample_times(tmp_path / "a.usda")[0] == 1001.0
    assert main(["transfer", "--neutral", str(src["neutral"]), "--emotional", str(src["emotional"]),
                 str(src["target"]), "-o", str(tmp_path / "t.usda")]) == 0
    times = _sample_times(tmp_path / "t.usda")
    assert times[0] == 1001.0 and np.all(np.diff(times) == 1.0)


def test_2_timeline_start_frame_option(tmp_path, capsys):
    src = _generated_1001(tmp_path)
    bvh = tmp_path / "walk.bvh"
    api.write_clip(samples.neutral_walk(), bvh)
    assert main(["convert", str(bvh), "-o", str(tmp_path / "b.usda")]) == 0
    assert _sample_times(tmp_path / "b.usda")[0] == 0.0  # BVH has no time codes: 0 unless given
    assert main(["convert", str(bvh), "-o", str(tmp_path / "b1001.usda"), "--start-frame", "1001"]) == 0
    assert _sample_times(tmp_path / "b1001.usda")[0] == 1001.0
    assert main(["convert", str(src["target"]), "-o", str(tmp_path / "s.usda"), "--start-frame", "1"]) == 0
    assert _sample_times(tmp_path / "s.usda")[0] == 1.0
    capsys.readouterr()
    assert main(["inspect", str(tmp_path / "b1001.usda")]) == 0
    text = capsys.readouterr().out
    n = samples.neutral_walk().n_frames
    assert f"time codes  1001 .. {1000 + n:g} (30 per second)" in text


def test_1_placement_over_layer_of_an_animated_skel_root_keeps_world_positions(data_file, tmp_path):
    """--over on the asset whose SkelRoot transform is animated: the baked roots are taken back
    out, so the composed stage shows the joints where the asset alone does."""
    asset = data_file("usdskel/openusd/usdImaging__usdImagingGL__testUsdImagingGLSkeleton__skeleton.usda")
    out = tmp_path / "over.usda"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["convert", str(asset), "-o", str(out), "--over"]) == 0
    clip = _read(asset)
    times = clip.time_codes()
    skel = clip.metadata["usd_skeleton"]
    want = usd_world_positions(asset, skel, times)
    got = usd_world_positions(out, skel, times)
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-6 * max(1.0, float(np.max(np.abs(want)))))


def test_1_placement_feet_space_sees_the_stage_heights(data_file):
    """The feet stage measures heights along the stage's up axis through the clip's placement
    (CesiumMan's Z_UP turn): its heights are the world heights OpenUSD's stage shows."""
    from usdemo.feet.space import pose, space_of
    path = data_file("usdskel/usd-wg/CesiumMan.usdz")
    clip = _read(path)
    assert clip.placement is not None and clip.up_axis == "Y"
    pos, _ = pose(clip, clip.translations, clip.rotations)
    heights = space_of(clip).heights(pos)
    world = usd_world_positions(path, clip.metadata["usd_skeleton"], clip.time_codes())[..., 1]
    np.testing.assert_allclose(heights, world, atol=1e-5)
