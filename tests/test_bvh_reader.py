"""The built-in BVH reader on real files (bvh-quirks, Bandai) and on small files written here.

Forward kinematics of every clip is checked against tests/bvh_reference.py, an independent
naive evaluator (elementary rotation matrices, no scipy, no usdemo code).
"""
from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bvh_reference import reference_world_positions
from usdemo import rotations as rot
from usdemo.api import read_clip
from usdemo.atomic import sha256_file
from usdemo.bvh import BvhWarning, read_bvh
from usdemo.bvh.euler import euler_to_quat
from usdemo.errors import UsdemoError

QUIRKS = "bvh-quirks"

# file -> (frames, joints including End Sites, End Sites, fps)
EXPECTED = {
    "20tab__test_freebvh.bvh": (69, 70, 15, 30.0),
    "20tab__test_mocapbank.bvh": (455, 24, 5, 30.0),
    "assimp__01_01.bvh": (2752, 38, 7, 120.0),
    "assimp__01_03.bvh": (4511, 38, 7, 120.0),
    "assimp__Boxing_Toes.bvh": (3070, 26, 5, 100.0),
    "bandai__dataset-1_dash_normal_001.bvh": (20, 27, 5, 30.0),
    "bvhanim__test_mocapbank.bvh": (455, 24, 5, 30.0),
    "bvhanim__test_simple.bvh": (2, 3, 1, 30.0),
    "bvhio__example.bvh": (2, 23, 5, 30.0),
    "bvhtoolbox__walk01.bvh": (101, 24, 5, 24.0),
    "deepmotionediting__xia_rest.bvh": (1, 38, 7, 24.0),
    "fairmotion__pfnn_hierarchy.bvh": (60, 38, 7, 30.0),
    "fairmotion__sinusoidal.bvh": (120, 4, 0, 60.0),
    "pybvh__bvh_example.bvh": (75, 29, 5, 30.0),
    "pybvh__bvh_test2.bvh": (61, 28, 5, 120.0),
    "pybvh__bvh_test3.bvh": (100, 73, 13, 120.0),
    "pybvh__cmu_12_01_walk.bvh": (524, 38, 7, 120.0),
    "pybvh__full_precision_frame_time.bvh": (3, 3, 1, 1 / 0.0417083750417),
    "pybvh__rotation_first_root.bvh": (4, 6, 2, 25.0),
    "pybvh__standard_skeleton.bvh": (1, 29, 5, 120.0),
    "pymo__AV_8Walk_Meredith_HVHA_Rep1.bvh": (1064, 30, 7, 120.0),
}


def _read(path, **options):
    if Path(path).name == "assimp__Boxing_Toes.bvh":
        options.setdefault("warn", lambda message: None)
    return read_clip(path, **options)


def _subsample(n_frames: int, most: int = 150) -> np.ndarray:
    return np.unique(np.linspace(0, n_frames - 1, min(n_frames, most)).round().astype(int))


def _assert_matches_reference(clip, path, drop_end_sites=False):
    positions, _ = clip.world()  # every frame
    assert positions.shape == (clip.n_frames, clip.n_joints, 3)
    frames = _subsample(clip.n_frames)
    names, ref = reference_world_positions(path, drop_end_sites=drop_end_sites, frames=frames)
    assert list(clip.joints) == names
    tol = 1e-4 * clip.skeleton.height()
    err = np.abs(positions[frames] - ref).max()
    assert err <= tol, f"{path.name}: FK differs from the reference by {err} (tolerance {tol})"


def _assert_continuous(clip):
    q = clip.rotations
    if clip.n_frames > 1:
        assert np.all(np.sum(q[1:] * q[:-1], axis=-1) >= 0)


# -- every quirk file -------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_quirk_file_reads_with_expected_shape_and_fk(data_file, name):
    path = data_file(f"{QUIRKS}/{name}")
    frames, joints, end_sites, fps = EXPECTED[name]
    clip = _read(path)
    assert clip.n_frames == frames
    assert clip.n_joints == joints
    assert len(clip.metadata["bvh_end_sites"]) == end_sites
    assert clip.fps == fps  # the clean rate the written Frame Time rounds, exactly
    assert clip.translations.shape == (frames, joints, 3)
    assert clip.rotations.shape == (frames, joints, 4)
    assert clip.meters_per_unit == 0.01 and clip.up_axis == "Y"
    assert clip.source.format == "bvh" and clip.source.path == str(path)
    assert clip.source.sha256 == sha256_file(path)
    assert len(clip.metadata["bvh_channels"]) == joints
    assert clip.metadata["original_names"] == list(clip.joints)
    for jname, channels in zip(clip.joints, clip.metadata["bvh_channels"]):
        if jname in clip.metadata["bvh_end_sites"]:
            assert channels == []
    np.testing.assert_array_equal(clip.skeleton.rest_rotations, np.tile(rot.IDENTITY, (joints, 1)))
    _assert_continuous(clip)
    _assert_matches_reference(clip, path)


@pytest.mark.parametrize("name", ["pybvh__bvh_test3.bvh", "pymo__AV_8Walk_Meredith_HVHA_Rep1.bvh"])
def test_drop_end_sites_matches_reference(data_file, name):
    path = data_file(f"{QUIRKS}/{name}")
    full = read_clip(path)
    clip = read_clip(path, drop_end_sites=True)
    assert clip.n_joints == full.n_joints - len(full.metadata["bvh_end_sites"])
    assert clip.metadata["bvh_end_sites"] == []
    assert all(ch for ch in clip.metadata["bvh_channels"])
    _assert_matches_reference(clip, path, drop_end_sites=True)


def test_boxing_toes_warns_and_keeps_every_row(data_file):
    path = data_file(f"{QUIRKS}/assimp__Boxing_Toes.bvh")
    with pytest.warns(BvhWarning, match=r"Frames: 3069.*3070"):
        clip = read_clip(path)
    assert clip.n_frames == 3070
    seen = []
    clip2 = read_clip(path, warn=seen.append)
    assert len(seen) == 1 and ":128:" in seen[0]
    np.testing.assert_array_equal(clip.rotations, clip2.rotations)


def test_crlf_and_lf_mocapbank_give_identical_clips(data_file):
    crlf = read_clip(data_file(f"{QUIRKS}/20tab__test_mocapbank.bvh"))
    lf = read_clip(data_file(f"{QUIRKS}/bvhanim__test_mocapbank.bvh"))
    assert crlf.joints == lf.joints
    assert crlf.fps == lf.fps
    assert crlf.metadata["bvh_channels"] == lf.metadata["bvh_channels"]
    np.testing.assert_array_equal(crlf.translations, lf.translations)
    np.testing.assert_array_equal(crlf.rotations, lf.rotations)
    np.testing.assert_array_equal(crlf.skeleton.rest_translations, lf.skeleton.rest_translations)
    assert crlf.source.sha256 != lf.source.sha256


def test_fairmotion_sinusoidal_exact_analytic_values(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/fairmotion__sinusoidal.bvh"))
    assert clip.joints == ("base", "child1", "child2", "child3")
    assert clip.metadata["bvh_end_sites"] == []
    f = np.arange(120)
    angle = np.radians(-90.0 + np.minimum(f % 90, 90 - f % 90))  # child2 Xrotation, a triangle wave
    pos, _ = clip.world()
    np.testing.assert_allclose(pos[:, 0], np.tile([-3.0, 6.0, 5.0], (120, 1)), atol=1e-12)
    np.testing.assert_allclose(pos[:, 1], np.tile([-3.0, 11.0, 5.0], (120, 1)), atol=1e-12)
    np.testing.assert_allclose(pos[:, 2], np.tile([-8.0, 11.0, 5.0], (120, 1)), atol=1e-12)
    want = np.stack([np.full(120, -8.0), 11.0 + 3.0 * np.cos(angle), 5.0 + 3.0 * np.sin(angle)], axis=1)
    np.testing.assert_allclose(pos[:, 3], want, atol=1e-12)
    q = clip.rotations[:, 2]
    expect = np.stack([np.sin(angle / 2), 0 * angle, 0 * angle, np.cos(angle / 2)], axis=1)
    np.testing.assert_allclose(np.abs(np.sum(q * expect, axis=1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(clip.rotations[:, [0, 1, 3]], np.tile(rot.IDENTITY, (120, 3, 1)), atol=1e-15)


def test_frame_time_full_precision(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/pybvh__full_precision_frame_time.bvh"))
    assert clip.fps == 1.0 / 0.0417083750417
    assert round(clip.fps, 3) == 23.976


def test_leading_dot_frame_time_is_120_fps(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/assimp__01_01.bvh"))
    assert clip.fps == pytest.approx(120.0, rel=1e-5)


def test_rotation_first_root(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/pybvh__rotation_first_root.bvh"))
    assert clip.metadata["bvh_channels"][0] == ["Zrotation", "Xrotation", "Yrotation",
                                                "Xposition", "Yposition", "Zposition"]
    np.testing.assert_array_equal(clip.translations[:, 0],
                                  [[10, 50, -20], [11, 51, -19], [12, 52, -18], [13, 53, -17]])
    want = Rotation.from_euler("ZXY", [[5, -3, 0], [6, -2, 2], [7, -1, 4], [8, 0, 6]], degrees=True)
    got = Rotation.from_quat(np.array(clip.rotations[:, 0]))
    assert np.all((got.inv() * want).magnitude() < 1e-12)
    # Head uses Z Y X: columns 6..8 of the row in that order
    want = Rotation.from_euler("ZYX", [[4, 5, 6]], degrees=True)
    assert (Rotation.from_quat(np.array(clip.rotations[:1, clip.skeleton.index("Head")])).inv()
            * want).magnitude()[0] < 1e-12


def test_per_joint_orders_and_zup_skeleton_kept_y_up(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/pybvh__bvh_example.bvh"))
    orders = {"".join(c[0] for c in ch if c.endswith("rotation")) for ch in clip.metadata["bvh_channels"]}
    assert {"XZY", "XYZ", "YZX", "ZYX"} <= orders
    assert clip.up_axis == "Y"


def test_colon_names_kept_as_in_file(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/20tab__test_freebvh.bvh"))
    assert clip.joints[0] == "mixamorig:Hips"
    assert clip.metadata["original_names"][1] == "mixamorig:Spine"


def test_pymo_nonzero_root_offset_and_real_end_named_joints(data_file):
    clip = read_clip(data_file(f"{QUIRKS}/pymo__AV_8Walk_Meredith_HVHA_Rep1.bvh"))
    ends = clip.metadata["bvh_end_sites"]
    assert "LeftHand_End" in clip.joints and "LeftHand_End" not in ends
    assert "LeftHand_End_End" in ends
    assert clip.metadata["bvh_channels"][clip.skeleton.index("LeftHand_End")] == [
        "Xrotation", "Yrotation", "Zrotation"]


def test_bandai_every_joint_six_channels_positions_replace_offset(data_file):
    path = data_file(f"{QUIRKS}/bandai__dataset-1_dash_normal_001.bvh")
    clip = read_clip(path)
    ends = set(clip.metadata["bvh_end_sites"])
    for name, ch in zip(clip.joints, clip.metadata["bvh_channels"]):
        assert len(ch) == (0 if name in ends else 6)
    # reading the file's first row by hand: Hips' position channels are its translation
    lines = path.read_text().splitlines()
    first = np.array(lines[lines.index(next(l for l in lines if l.startswith("Frame Time"))) + 1].split(),
                     dtype=float)
    hips = clip.skeleton.index("Hips")
    np.testing.assert_array_equal(clip.translations[0, hips], first[6:9])


def _bandai_sample(data_dir):
    files = sorted((data_dir / "bandai" / "dataset-1").glob("*.bvh"))[::12]
    files += sorted((data_dir / "bandai" / "dataset-2").glob("*.bvh"))[::7]
    return files


def test_bandai_files_read_and_match_reference(data_dir):
    files = _bandai_sample(data_dir)
    assert len(files) >= 20
    for path in files:
        clip = read_clip(path)
        assert clip.n_joints == 27 and clip.fps == pytest.approx(30.0, rel=1e-5)
        assert clip.joints[:2] == ("joint_Root", "Hips")
        _assert_continuous(clip)
        _assert_matches_reference(clip, path)


def test_every_bandai_file_reads(data_dir):
    files = sorted((data_dir / "bandai").glob("dataset-*/*.bvh"))
    assert len(files) == 314  # dataset-1: 174, dataset-2: 5 contents x 7 styles x 4 takes
    for path in files:
        clip = read_bvh(path)
        assert clip.n_joints == 27 and clip.n_frames >= 1


# -- small files written here -----------------------------------------------------------
SIMPLE = """HIERARCHY
ROOT Hips
{
\tOFFSET 1 2 3
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 4 Yposition Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
\tJOINT Hips_End
\t{
\t\tOFFSET .5 -1 0
\t\tCHANNELS 1 Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0 0
\t\t}
\t}
\tEnd Site
\t{
\t\tOFFSET 0 0 1
\t}
}
MOTION
Frames: 3
Frame Time: .04
0 0 0 0 0 0 7 0 0 0 0
1.5 2e-001 -3E+00 10 20 30 8 40 50 60 70
-1 -2 -3 -170 80 175 9 -175 10 20 -90
"""


def _write(tmp_path, text, name="t.bvh", newline="\n"):
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode())
    return p


def test_positions_replace_offset_and_missing_axes_come_from_offset(tmp_path):
    clip = read_clip(_write(tmp_path, SIMPLE))
    np.testing.assert_array_equal(clip.translations[:, 0], [[0, 0, 0], [1.5, 0.2, -3], [-1, -2, -3]])
    # Chest has only Yposition: X and Z stay the OFFSET's
    np.testing.assert_array_equal(clip.translations[:, 1], [[0, 7, 0], [0, 8, 0], [0, 9, 0]])
    np.testing.assert_array_equal(clip.skeleton.rest_translations[1], [0, 10, 0])


def test_end_site_names_made_unique_and_keep_offsets(tmp_path):
    clip = read_clip(_write(tmp_path, SIMPLE))
    assert clip.joints == ("Hips", "Chest", "Chest_End", "Hips_End", "Hips_End_End", "Hips_End_2")
    assert clip.metadata["bvh_end_sites"] == ["Chest_End", "Hips_End_End", "Hips_End_2"]
    assert clip.metadata["bvh_channels"] == [
        ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"],
        ["Yposition", "Zrotation", "Xrotation", "Yrotation"], [], ["Xrotation"], [], []]
    np.testing.assert_array_equal(clip.skeleton.parents, [-1, 0, 1, 0, 3, 0])
    np.testing.assert_array_equal(clip.skeleton.rest_translations[[2, 4, 5]], [[0, 5, 0], [0, 0, 0], [0, 0, 1]])
    np.testing.assert_array_equal(clip.translations[:, 5], np.tile([0, 0, 1], (3, 1)))
    np.testing.assert_array_equal(clip.rotations[:, 2], np.tile(rot.IDENTITY, (3, 1)))
    dropped = read_clip(tmp_path / "t.bvh", drop_end_sites=True)
    assert dropped.joints == ("Hips", "Chest", "Hips_End")


def test_small_file_matches_reference(tmp_path):
    p = _write(tmp_path, SIMPLE)
    _assert_matches_reference(read_clip(p), p)
    _assert_matches_reference(read_clip(p, drop_end_sites=True), p, drop_end_sites=True)


def test_single_axis_rotation_channel(tmp_path):
    clip = read_clip(_write(tmp_path, SIMPLE))
    x = Rotation.from_euler("X", [[0], [70], [-90]], degrees=True)
    got = Rotation.from_quat(np.array(clip.rotations[:, 3]))
    assert np.all((got.inv() * x).magnitude() < 1e-12)


@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"])
def test_line_endings_tabs_blank_lines_trailing_spaces_give_the_same_clip(tmp_path, newline):
    base = read_clip(_write(tmp_path, SIMPLE, "base.bvh"))
    messy = SIMPLE.replace("MOTION\n", "MOTION\n\n").replace("\n0 0 0", "\n\n  0\t0 0").replace(
        "OFFSET 1 2 3", "OFFSET\t1   2\t3   ").rstrip("\n") + "   \n\n"
    clip = read_clip(_write(tmp_path, messy, "messy.bvh", newline))
    np.testing.assert_array_equal(clip.translations, base.translations)
    np.testing.assert_array_equal(clip.rotations, base.rotations)


def test_mixed_line_endings_in_one_file(tmp_path):
    base = read_clip(_write(tmp_path, SIMPLE, "base.bvh"))
    lines = SIMPLE.split("\n")
    text = "".join(line + ("\r\n", "\n", "\r")[i % 3] for i, line in enumerate(lines[:-1]))
    p = tmp_path / "mixed.bvh"
    p.write_bytes(text.encode())
    clip = read_clip(p)
    np.testing.assert_array_equal(clip.rotations, base.rotations)


def test_units_option(tmp_path):
    p = _write(tmp_path, SIMPLE)
    for units, mpu in [("cm", 0.01), ("m", 1.0), ("mm", 0.001), ("inch", 0.0254)]:
        clip = read_clip(p, units=units)
        assert clip.meters_per_unit == mpu
        np.testing.assert_array_equal(clip.translations[1, 0], [1.5, 0.2, -3])  # file units kept
    assert read_clip(p).meters_per_unit == 0.01
    with pytest.raises(UsdemoError, match="unknown BVH units 'ft'"):
        read_clip(p, units="ft")


def test_input_is_not_modified(tmp_path):
    p = _write(tmp_path, SIMPLE)
    before = (p.read_bytes(), p.stat().st_mtime_ns)
    read_clip(p)
    assert (p.read_bytes(), p.stat().st_mtime_ns) == before


def test_reader_registered_for_bvh_extension(tmp_path):
    from usdemo.plugins import get_host
    spec = get_host().by_extension("reader", tmp_path / "x.BVH")
    assert spec.name == "bvh" and spec.read is read_bvh


ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]


@pytest.mark.parametrize("order", ORDERS + ["X", "ZY", "YX", "XZX", "ZYZ"])
def test_euler_to_quat_equals_scipy_intrinsic(order):
    rng = np.random.default_rng(len(order) * 7 + ord(order[0]))
    angles = rng.uniform(-360, 360, (500, len(order)))
    angles[:5] = [[180.0] * len(order), [90.0] * len(order), [-90.0] * len(order), [0.0] * len(order),
                  [1e-9] * len(order)]
    q = euler_to_quat(order, angles)
    want = Rotation.from_euler(order, angles, degrees=True).as_quat()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(np.abs(np.sum(q * want, axis=1)), 1.0, atol=1e-12)
    assert math.isclose(float(np.abs(np.sum(q * want, axis=1)).min()), 1.0, abs_tol=1e-12)


def test_frame_blocks_do_not_change_the_result(data_file):
    """joint_motion works in frame blocks; tiny blocks must give the same (continuous) clip."""
    from usdemo.bvh.convert import joint_motion
    from usdemo.bvh.hierarchy import parse_hierarchy
    from usdemo.bvh.motion import parse_motion_header, read_rows
    from usdemo.bvh.tokens import TokenStream
    path = data_file(f"{QUIRKS}/pybvh__cmu_12_01_walk.bvh")
    with open(path, encoding="utf-8", newline=None) as f:
        ts = TokenStream(f, str(path))
        h = parse_hierarchy(ts)
        rows = read_rows(f, h.n_channels, parse_motion_header(ts), path)
    keep, t_big, q_big = joint_motion(h, rows)
    _, t_small, q_small = joint_motion(h, rows, block=7)
    np.testing.assert_array_equal(t_small, t_big)
    np.testing.assert_array_equal(q_small, q_big)
    assert np.all(np.sum(q_small[1:] * q_small[:-1], axis=-1) >= 0)
    assert not t_big.flags.writeable and not q_big.flags.writeable


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_frame_spans_in_threads_do_not_change_the_result(data_file, monkeypatch, threads):
    """Spans of frames converted in threads: the same clip, continuous across the seams
    (where a span that starts afresh comes out in the other hemisphere for some joints)."""
    from usdemo import parallel
    from usdemo.bvh.convert import joint_motion
    from usdemo.bvh.hierarchy import parse_hierarchy
    from usdemo.bvh.motion import parse_motion_header, read_rows
    from usdemo.bvh.tokens import TokenStream
    path = data_file(f"{QUIRKS}/pybvh__cmu_12_01_walk.bvh")
    with open(path, encoding="utf-8", newline=None) as f:
        ts = TokenStream(f, str(path))
        h = parse_hierarchy(ts)
        rows = read_rows(f, h.n_channels, parse_motion_header(ts), path)
    monkeypatch.setattr(parallel, "MIN_FRAMES", 1)
    monkeypatch.setenv(parallel.THREADS_VARIABLE, threads)
    spans = parallel.spans(len(rows))
    assert len(spans) == int(threads)
    seam = spans[-1][0] or len(rows)
    # spin every joint, its angles wrapping at +-180 degrees as BVH writers print them: each
    # wrap flips the raw quaternion's sign, so a span that starts afresh after one is in the
    # other hemisphere than the continuous clip, and only the seam fix joins them
    rows = rows.copy()
    spin = rows[:, 3:] + 540.0 * np.arange(len(rows))[:, None] / seam
    rows[:, 3:] = (spin + 180.0) % 360.0 - 180.0
    _, t_many, q_many = joint_motion(h, rows)
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "1")
    _, t_one, q_one = joint_motion(h, rows)
    np.testing.assert_array_equal(t_many, t_one)
    np.testing.assert_array_equal(q_many, q_one)
    if threads != "1":
        _, _, q_fresh = joint_motion(h, rows[seam:])
        assert np.any(np.einsum("jk,jk->j", q_fresh[0], q_one[seam]) < 0)


def test_joints_without_channels_and_several_roots(tmp_path):
    text = """HIERARCHY
ROOT A
{
  OFFSET 1 0 0
  CHANNELS 3 Xrotation Yrotation Zrotation
  JOINT Fixed
  {
    OFFSET 0 2 0
    CHANNELS 0
    JOINT Tip
    {
      CHANNELS 2 Zrotation Xposition
      OFFSET 0 3 0
    }
  }
}
ROOT B
{
  OFFSET 5 5 5
  JOINT NoChannelLine
  {
    OFFSET 0 0 1
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 90 0 7
10 20 30 45 8
"""
    p = _write(tmp_path, text)
    clip = read_clip(p)
    assert clip.joints == ("A", "Fixed", "Tip", "B", "NoChannelLine")
    np.testing.assert_array_equal(clip.skeleton.parents, [-1, 0, 1, -1, 3])
    assert clip.metadata["bvh_channels"] == [["Xrotation", "Yrotation", "Zrotation"], [],
                                             ["Zrotation", "Xposition"], [], []]
    assert clip.fps == 2.0
    np.testing.assert_array_equal(clip.translations[:, 2], [[7, 3, 0], [8, 3, 0]])
    np.testing.assert_array_equal(clip.translations[:, 3], [[5, 5, 5], [5, 5, 5]])
    np.testing.assert_array_equal(clip.rotations[:, [1, 3, 4]], np.tile(rot.IDENTITY, (2, 3, 1)))
    _assert_matches_reference(clip, p)


def test_bvh_warning_is_a_user_warning():
    assert issubclass(BvhWarning, UserWarning)


def test_braces_on_the_name_line_spaced_names_and_keyword_case(tmp_path):
    text = ("HIERARCHY\nROOT Hips {\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
            " JOINT Left Up Leg{\n  offset 1 0 0\n  channels 3 zrotation xrotation yrotation\n"
            "  End site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n"
            "1 2 3 90 0 0\n")
    clip = read_clip(_write(tmp_path, text))
    assert clip.joints == ("Hips", "Left Up Leg", "Left Up Leg_End")
    assert clip.metadata["bvh_channels"][1] == ["zrotation", "xrotation", "yrotation"]
    pos, _ = clip.world()
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [2, 2, 3], [3, 2, 3]], atol=1e-12)


@pytest.mark.parametrize("text, fps", [("0.0333333", 30.0), (".0083333", 120.0), ("0.041667", 24.0),
                                       ("3.33333e-2", 30.0), ("0.0417083", 24000 / 1001),
                                       ("0.0417083750417", 1 / 0.0417083750417), ("0.0123456", 1 / 0.0123456)])
def test_frame_rate_is_the_clean_rate_the_written_frame_time_rounds(text, fps):
    from usdemo.bvh.motion import frame_rate_from_text
    assert frame_rate_from_text(text) == fps
