"""The usdemo-bvh-writer plugin (plugins/usdemo-bvh-writer): BVH -> Clip -> BVH -> Clip round
trips on real files, the default channel layout, kept and added channels, End Sites, units, up
axis, several roots, options, bulk formatting, and every writing command choosing it by ``.bvh``."""
from __future__ import annotations

import io
from contextlib import nullcontext
import re

import numpy as np
import pytest

import usdemo
from usdemo import rotations as rot
from usdemo import testing
from usdemo.cli import main
from usdemo.clip import Skeleton
from usdemo.errors import UsdemoError, UsdemoWarning

QUIRKS = ["20tab__test_freebvh.bvh", "20tab__test_mocapbank.bvh", "assimp__01_01.bvh",
          "assimp__Boxing_Toes.bvh", "bandai__dataset-1_dash_normal_001.bvh", "bvhanim__test_simple.bvh",
          "bvhio__example.bvh", "bvhtoolbox__walk01.bvh", "deepmotionediting__xia_rest.bvh",
          "fairmotion__pfnn_hierarchy.bvh", "fairmotion__sinusoidal.bvh", "pybvh__bvh_example.bvh",
          "pybvh__bvh_test2.bvh", "pybvh__bvh_test3.bvh", "pybvh__cmu_12_01_walk.bvh",
          "pybvh__full_precision_frame_time.bvh", "pybvh__rotation_first_root.bvh",
          "pybvh__standard_skeleton.bvh", "pymo__AV_8Walk_Meredith_HVHA_Rep1.bvh"]


def _quat_close(a, b, atol):
    """Quaternions equal up to sign, component-wise (finer than the arccos of angle_between)."""
    a, b = np.asarray(a), np.asarray(b)
    s = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(a, s * b, rtol=0, atol=atol)


def _round_trip(clip, tmp_path, name="out.bvh", **read):
    out = usdemo.write_clip(clip, tmp_path / name)
    return out, usdemo.read_clip(out, **read)


def _channels(text: str) -> list[str]:
    return re.findall(r"CHANNELS \d+ ?(.*)", text)


# -- round trips on real files -------------------------------------------------------------
@pytest.mark.parametrize("name", QUIRKS)
def test_bvh_clip_bvh_clip_round_trip(name, data_file, tmp_path):
    # (pytest's filterwarnings=error fails any other file that warns)
    with pytest.warns(UsdemoWarning, match="3070") if name == "assimp__Boxing_Toes.bvh" else nullcontext():
        a = usdemo.read_clip(data_file(f"bvh-quirks/{name}"))
    out, b = _round_trip(a, tmp_path)
    assert b.joints == a.joints and np.array_equal(b.skeleton.parents, a.skeleton.parents)
    assert b.metadata["bvh_channels"] == a.metadata["bvh_channels"]
    assert b.metadata["bvh_end_sites"] == a.metadata["bvh_end_sites"]
    assert b.fps == pytest.approx(a.fps, rel=1e-15) and b.meters_per_unit == a.meters_per_unit
    _quat_close(b.rotations, a.rotations, atol=1e-9)
    np.testing.assert_allclose(b.translations, a.translations, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.skeleton.rest_translations, a.skeleton.rest_translations,
                               rtol=1e-9, atol=1e-9)
    # and once more: the second file holds the same numbers as the first
    c = usdemo.read_clip(usdemo.write_clip(b, tmp_path / "again.bvh"))
    _quat_close(c.rotations, a.rotations, atol=1e-9)


def test_real_take_round_trips_and_keeps_the_file_layout(data_file, tmp_path):
    src = data_file("bandai/dataset-2/dataset-2_walk_exhausted_001.bvh")
    a = usdemo.read_clip(src)
    out, b = _round_trip(a, tmp_path)
    _quat_close(b.rotations, a.rotations, atol=1e-9)
    np.testing.assert_allclose(b.translations, a.translations, rtol=1e-9, atol=1e-9)
    original = src.read_text().splitlines()
    written = out.read_text().splitlines()
    # the hierarchy is the file's, line for line, but for whitespace and number formatting
    def tokens(lines):
        return [[float(w) for w in ln.split()[1:]] if ln.split()[0] == "OFFSET" else ln.split()
                for ln in lines[:lines.index("MOTION")]]
    assert tokens(written) == tokens(original)


# -- layouts -------------------------------------------------------------------------------
def test_default_layout_for_a_clip_that_never_was_bvh(tmp_path):
    clip = testing.swinging_chain(n_frames=20, speed=50.0)
    moving = np.array(clip.translations)
    moving[:, 2, 0] += np.linspace(0.0, 3.0, 20)             # J2's translation varies along X
    clip = clip.replace(translations=moving)
    out, back = _round_trip(clip, tmp_path)
    text = out.read_text()
    assert _channels(text) == ["Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                               "Zrotation Xrotation Yrotation",
                               "Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    assert "End Site" not in text                              # leaves stay joints: same joints back
    assert text.splitlines()[:4] == ["HIERARCHY", "ROOT Root", "{", "\tOFFSET 0 0 0"]
    assert re.search(r"^Frames: 20$", text, re.M) and re.search(r"^Frame Time: 0.03333333333333333$", text, re.M)
    assert back.joints == clip.joints
    testing.assert_clips_close(back, clip, rotation_atol=1e-7, translation_atol=1e-7)
    np.testing.assert_allclose(back.skeleton.rest_translations[1], [0.0, 10.0, 0.0])


def test_channels_are_added_only_where_the_clip_needs_them(data_file, tmp_path):
    a = usdemo.read_clip(data_file("bvh-quirks/pybvh__rotation_first_root.bvh"))
    chans = a.metadata["bvh_channels"]
    j = next(i for i, c in enumerate(chans) if len(c) == 3)   # a rotation-only joint
    t = np.array(a.translations)
    t[:, j, 1] += np.arange(a.n_frames) * 0.5                  # now it moves along Y
    out, b = _round_trip(a.replace(translations=t), tmp_path)
    got = b.metadata["bvh_channels"]
    assert got[j] == ["Yposition", *chans[j]]                  # only the axis that moves
    assert [c for i, c in enumerate(got) if i != j] == [c for i, c in enumerate(chans) if i != j]
    assert chans[0][0].endswith("rotation")                    # the root lists rotations first...
    assert got[0] == chans[0]                                  # ...and still does
    np.testing.assert_allclose(b.translations, t, atol=1e-8)
    _quat_close(b.rotations, a.rotations, atol=1e-9)


def test_partial_rotation_channels_are_kept_or_completed(tmp_path):
    clip = testing.swinging_chain(n_frames=10, n_joints=2, axis="Z")
    meta = {"bvh_channels": [["Xposition", "Yposition", "Zposition", "Zrotation"], ["Zrotation"]]}
    out, back = _round_trip(clip.replace(metadata=meta), tmp_path, "z.bvh")
    assert _channels(out.read_text()) == ["Xposition Yposition Zposition Zrotation", "Zrotation"]
    testing.assert_clips_close(back, clip, rotation_atol=1e-7)
    tilted = clip.replace(rotations=rot.compose(clip.rotations, rot.from_euler("XYZ", np.broadcast_to([20.0, 0.0, 0.0], (10, 2, 3)))),
                          metadata=meta)
    out, back = _round_trip(tilted, tmp_path, "zx.bvh")
    assert _channels(out.read_text())[1] == "Zrotation Xrotation Yrotation"
    testing.assert_clips_close(back, tilted, rotation_atol=1e-7)


def test_end_sites_are_written_back_as_end_sites(data_file, tmp_path):
    a = usdemo.read_clip(data_file("bvh-quirks/bvhanim__test_simple.bvh"))
    ends = a.metadata["bvh_end_sites"]
    assert ends
    out, b = _round_trip(a, tmp_path)
    assert out.read_text().count("End Site") == len(ends) and b.metadata["bvh_end_sites"] == ends
    # an End Site whose translation is animated cannot be one any more: it becomes a JOINT
    j = a.joints.index(ends[0])
    t = np.array(a.translations)
    t[:, j, 0] += np.arange(a.n_frames) + 1.0
    out, b = _round_trip(a.replace(translations=t), tmp_path, "moved.bvh")
    assert f"JOINT {ends[0]}" in out.read_text() and b.joints == a.joints
    np.testing.assert_allclose(b.translations, t, atol=1e-8)


# -- units, up axis, order, roots, scales --------------------------------------------------------
def test_lengths_are_written_in_centimetres_unless_told(tmp_path):
    metres = testing.swinging_chain(n_frames=5, bone_length=0.25, speed=1.5, meters_per_unit=1.0)
    out, back = _round_trip(metres, tmp_path)
    assert "\tOFFSET 0 25 0" in out.read_text()
    assert back.meters_per_unit == 0.01
    testing.assert_clips_close(back, metres, rotation_atol=1e-7, translation_atol=1e-9)
    m = tmp_path / "m.bvh"
    usdemo.write_clip(metres, m, units="m")
    assert "\tOFFSET 0 0.25 0" in m.read_text()
    testing.assert_clips_close(usdemo.read_clip(m, units="m"), metres, rotation_atol=1e-7,
                               translation_atol=1e-9)
    with pytest.raises(UsdemoError, match="unknown BVH units 'furlong'"):
        usdemo.write_clip(metres, tmp_path / "f.bvh", units="furlong")
    with pytest.raises(UsdemoError, match="precision must be an integer from 4 to 17"):
        usdemo.write_clip(metres, tmp_path / "p.bvh", precision=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.bvh", "out.bvh"]   # nothing half-written


def test_precision_sets_the_digits(tmp_path):
    clip = testing.swinging_chain(n_frames=4, amplitude=33.3333333333)
    usdemo.write_clip(clip, tmp_path / "p6.bvh", precision=6)
    rows = (tmp_path / "p6.bvh").read_text().split("Frame Time: ")[1].splitlines()[1:]
    assert max(len(v.split(".")[1]) if "." in v else 0 for r in rows for v in r.split()) <= 6


def test_a_z_up_clip_is_written_y_up(tmp_path):
    clip = testing.swinging_chain(n_frames=12, speed=40.0, bob=3.0).replace(up_axis="Z")
    out, back = _round_trip(clip, tmp_path)
    assert back.up_axis == "Y"
    z_to_y = rot.from_euler("XYZ", np.array([-90.0, 0.0, 0.0]))
    pos, wq = clip.world()
    bpos, bwq = back.world()
    np.testing.assert_allclose(bpos, rot.rotate(z_to_y, pos), atol=1e-7)
    _quat_close(bwq, rot.compose(z_to_y, wq), atol=1e-9)


def _two_roots_breadth_first():
    """Root A with children A1, A2 (listed breadth first: A, B, A1, A2, A11), and root B."""
    names = ("A", "B", "A1", "A2", "A11")
    parents = np.array([-1, -1, 0, 0, 2])
    rest = np.array([[0, 0, 0], [50, 0, 0], [0, 10, 0], [5, 0, 0], [0, 8, 0]], dtype=float)
    skel = Skeleton(joints=names, parents=parents, rest_translations=rest,
                    rest_rotations=np.tile(rot.IDENTITY, (5, 1)))
    f = 6
    angles = np.zeros((f, 5, 3))
    angles[..., 0] = np.linspace(0, 50, f)[:, None] * np.arange(1, 6)
    angles[..., 2] = 10.0
    return usdemo.Clip(skeleton=skel, translations=np.broadcast_to(rest, (f, 5, 3)),
                       rotations=rot.from_euler("ZXY", angles), fps=60.0)


def test_several_roots_and_breadth_first_order(tmp_path):
    clip = _two_roots_breadth_first()
    out, back = _round_trip(clip, tmp_path)
    text = out.read_text()
    assert text.count("ROOT ") == 2
    assert back.joints == ("A", "A1", "A11", "A2", "B")        # BVH order: depth first
    order = [clip.joints.index(n) for n in back.joints]
    assert [back.joints[p] if p >= 0 else None for p in back.skeleton.parents] == \
        [clip.joints[clip.skeleton.parents[i]] if clip.skeleton.parents[i] >= 0 else None for i in order]
    _quat_close(back.rotations, clip.rotations[:, order], atol=1e-9)
    np.testing.assert_allclose(back.world()[0], clip.world()[0][:, order], atol=1e-7)


def test_scales_are_dropped_with_a_warning(tmp_path):
    clip = testing.swinging_chain(n_frames=3)
    scaled = clip.replace(scales=np.full((3, 3, 3), 2.0))
    with pytest.warns(UsdemoWarning, match="no scale channels"):
        usdemo.write_clip(scaled, tmp_path / "s.bvh")
    messages = []
    usdemo.write_clip(scaled, tmp_path / "t.bvh", warn=messages.append)
    assert len(messages) == 1 and "scale" in messages[0]


def test_names_come_from_original_names_and_stay_parseable(tmp_path):
    clip = testing.swinging_chain(n_frames=3, names=["mixamorig_Hips", "a_b", "c"])
    meta = {"original_names": ["mixamorig:Hips", "a  {b}", "c"]}
    out, back = _round_trip(clip.replace(metadata=meta), tmp_path)
    assert back.joints == ("mixamorig:Hips", "a _b_", "c")


# -- formatting ------------------------------------------------------------------------------
def test_bulk_formatting_matches_savetxt():
    from usdemo_bvh_writer.writer import motion_text
    rng = np.random.default_rng(3)
    data = rng.normal(scale=100.0, size=(1000, 37)) * 10.0 ** rng.integers(-8, 4, size=(1000, 37))
    buf = io.StringIO()
    np.savetxt(buf, data, fmt="%.10g", delimiter=" ")
    assert motion_text(data, "%.10g") == buf.getvalue()
    assert motion_text(np.zeros((3, 0)), "%g") == "\n\n\n"


# -- every writing command picks it by extension ------------------------------------------------
def test_convert_and_transfer_write_bvh_by_extension(tmp_path, capsys, data_file):
    walk = usdemo.write_clip(testing.swinging_chain(n_frames=40, speed=80.0), tmp_path / "walk.usda")
    assert main(["convert", str(walk), "-o", str(tmp_path / "walk.bvh")]) == 0
    testing.assert_clips_close(usdemo.read_clip(tmp_path / "walk.bvh"), usdemo.read_clip(walk),
                               rotation_atol=1e-6, translation_atol=1e-5)
    assert main(["convert", str(walk), "-o", str(tmp_path / "walk.bvh")]) == 1     # exists: refused
    assert "exists" in capsys.readouterr().err
    d2 = "bandai/dataset-2/dataset-2_{}.bvh"
    b, e, t = (str(data_file(d2.format(n))) for n in ("walk_normal_001", "walk_exhausted_001", "run_normal_001"))
    out = tmp_path / "tired_run.bvh"
    assert main(["transfer", "--neutral", b, "--emotional", e, t, "-o", str(out)]) == 0
    run, tired = usdemo.read_clip(t), usdemo.read_clip(out)
    assert tired.joints == run.joints and tired.metadata["bvh_channels"] == run.metadata["bvh_channels"]
    assert main(["convert", t, "-o", str(tmp_path / "x.out"), "--writer", "bvh"]) == 0
    assert (tmp_path / "x.out").read_text().startswith("HIERARCHY\nROOT ")


@pytest.mark.parametrize("name", ["usd-wg/CesiumMan.usdz",
                                  "openusd/usdImaging__usdImagingGL__testUsdImagingGLUsdSkel__arm.usda"])
def test_usdskel_to_bvh_keeps_the_world_motion(name, data_file, tmp_path):
    a = usdemo.read_clip(data_file(f"usdskel/{name}"))            # metres, or Z-up centimetres
    out, b = _round_trip(a, tmp_path)
    assert b.meters_per_unit == 0.01 and b.up_axis == "Y"
    order = [a.joints.index(n) for n in b.joints]
    pa, _ = a.placed_world()  # the Skeleton's world transform is baked into the roots
    pa = pa * a.meters_per_unit
    if a.up_axis == "Z":
        pa = rot.rotate(rot.from_euler("XYZ", np.array([-90.0, 0.0, 0.0])), pa)
    pb, _ = b.world()
    np.testing.assert_allclose(pb * b.meters_per_unit, pa[:, order], atol=1e-8)
