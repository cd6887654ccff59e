"""Bad USD input: each a clear InputError naming the file (and prim/attribute, line/column),
exit code 1 with one ``usdemo: error:`` line from the CLI, no output left behind, inputs unchanged."""
from __future__ import annotations

import zipfile

import pytest

import usdemo
from usdemo.atomic import sha256_file
from usdemo.cli import main
from usdemo.errors import InputError

SKEL = '''#usda 1.0
def SkelRoot "R"
{
    def Skeleton "S" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform token[] joints = ["a", "a/b"]
        uniform matrix4d[] restTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,2,0,1))]
        uniform matrix4d[] bindTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,2,0,1))]
        rel skel:animationSource = </R/S/A>
        def SkelAnimation "A"
        {
            uniform token[] joints = ["a", "a/b"]
            float3[] translations = TRANSLATIONS
            quatf[] rotations.timeSamples = ROTATIONS
            half3[] scales = [(1,1,1), (1,1,1)]
        }
    }
}
'''
GOOD_T = "[(0,0,0), (0,2,0)]"
GOOD_R = "{ 1: [(1,0,0,0), (1,0,0,0)], 2: [(0,1,0,0), (1,0,0,0)] }"


def skel_file(tmp_path, name="s.usda", translations=GOOD_T, rotations=GOOD_R):
    p = tmp_path / name
    p.write_text(SKEL.replace("TRANSLATIONS", translations).replace("ROTATIONS", rotations))
    return p


def broken_usda(tmp_path):
    p = tmp_path / "broken.usda"
    p.write_text('#usda 1.0\ndef Xform "A"\n{\n    float x = \n}\n')
    return p


def usdz_without_layer(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("not a layer")
    p = tmp_path / "empty.usdz"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as z:
        z.write(notes, "notes.txt")
    return p


def unresolved_reference(tmp_path):
    p = tmp_path / "ref.usda"
    p.write_text('#usda 1.0\ndef SkelRoot "Char" (prepend references = @./missing_character.usda@)\n{\n}\n')
    return p


def unresolved_sublayer(tmp_path):
    p = tmp_path / "sub.usda"
    p.write_text('#usda 1.0\n(\n    subLayers = [@./gone.usda@]\n)\n')
    return p


def wrong_length_sample(tmp_path):
    return skel_file(tmp_path, "len.usda", rotations="{ 1: [(1,0,0,0), (1,0,0,0)], 2: [(1,0,0,0)] }")


def wrong_length_default(tmp_path):
    return skel_file(tmp_path, "lend.usda", translations="[(0,0,0), (0,2,0), (0,3,0)]")


def blend_shape_only(tmp_path):
    p = tmp_path / "bs.usda"
    p.write_text('#usda 1.0\ndef SkelRoot "R"\n{\n    def Skeleton "S" (prepend apiSchemas = ["SkelBindingAPI"])\n'
                 '    {\n        rel skel:animationSource = </R/S/A>\n        def SkelAnimation "A"\n        {\n'
                 '            uniform token[] blendShapes = ["smile"]\n'
                 '            float[] blendShapeWeights.timeSamples = { 1: [0], 2: [1] }\n        }\n    }\n}\n')
    return p


def no_skeleton(tmp_path):
    p = tmp_path / "mesh.usda"
    p.write_text('#usda 1.0\ndef Xform "World"\n{\n    def Mesh "Box"\n    {\n    }\n}\n')
    return p


def rate_file(tmp_path, tcps):
    p = skel_file(tmp_path, "rate.usda")
    p.write_text(p.read_text().replace("#usda 1.0\n", f"#usda 1.0\n(\n    timeCodesPerSecond = {tcps}\n)\n", 1))
    return p


def non_finite_value(tmp_path):
    return skel_file(tmp_path, "nan.usda", translations="[(0,0,0), (0,nan,0)]")


CASES = {
    # name: (make file, substrings the message must hold, line)
    "missing file": (lambda tmp: tmp / "nowhere.usda", ["nowhere.usda", "no such file"], None),
    "broken usda": (broken_usda, ["broken.usda", "Expected }"], 4),
    "usdz without a layer": (usdz_without_layer, ["empty.usdz", "holds no USD layer"], None),
    "unresolved reference": (unresolved_reference, ["ref.usda", "</Char>", "missing_character.usda"], None),
    "unresolved sublayer": (unresolved_sublayer, ["sub.usda", "gone.usda"], None),
    "sample of wrong length": (wrong_length_sample, ["len.usda", "</R/S/A.rotations>", "time code 2", "2 joint"], None),
    "default of wrong length": (wrong_length_default, ["lend.usda", "</R/S/A.translations>", "default value"], None),
    "non-finite value": (non_finite_value, ["nan.usda", "</R/S/A.translations>", "non-finite"], None),
    "zero timeCodesPerSecond": (lambda tmp: rate_file(tmp, 0), ["rate.usda", "timeCodesPerSecond is 0"], None),
    "negative timeCodesPerSecond": (lambda tmp: rate_file(tmp, -30), ["rate.usda", "timeCodesPerSecond is -30"],
                                    None),
    "blend shapes only": (blend_shape_only, ["bs.usda", "only blend shapes"], None),
    "no skeleton": (no_skeleton, ["mesh.usda", "no Skeleton"], None),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_read_raises_input_error_naming_file_and_place(tmp_path, case):
    make, needles, line = CASES[case]
    path = make(tmp_path)
    with pytest.raises(InputError) as info:
        usdemo.read_clip(path)
    msg = str(info.value)
    for needle in needles:
        assert needle in msg, msg
    assert info.value.path is not None and path.name in info.value.path
    if line is not None:
        assert info.value.line == line and info.value.column is not None


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_exits_1_with_one_line_and_leaves_nothing(tmp_path, capfd, case):
    make, needles, _ = CASES[case]
    path = make(tmp_path)
    before = sha256_file(path) if path.exists() else None
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    assert main(["convert", str(path), "-o", str(out_dir / "clip.usda")]) == 1
    captured = capfd.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.strip()]
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("usdemo: error: ") and needles[0] in lines[0]
    assert "Traceback" not in captured.err
    assert list(out_dir.iterdir()) == []
    if before is not None:
        assert sha256_file(path) == before


def test_debug_shows_the_traceback(tmp_path, capfd):
    assert main(["--debug", "convert", str(broken_usda(tmp_path)), "-o", str(tmp_path / "o.usda")]) == 1
    assert "Traceback" in capfd.readouterr().err


def test_a_directory_is_refused(tmp_path):
    d = tmp_path / "dir.usda"
    d.mkdir()
    with pytest.raises(InputError, match="directory"):
        usdemo.read_clip(d)


def test_the_good_file_of_these_cases_reads(tmp_path):
    clip = usdemo.read_clip(skel_file(tmp_path))
    assert clip.n_frames == 2 and clip.joints == ("a", "b")


def test_usd_diagnostics_come_back_as_warnings_not_stderr(tmp_path, capfd):
    # a Skeleton whose bindTransforms has the wrong size: UsdSkel prints a warning in C++
    text = SKEL.replace("TRANSLATIONS", GOOD_T).replace("ROTATIONS", GOOD_R)
    text = text.replace("uniform matrix4d[] bindTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1)), ",
                        "uniform matrix4d[] bindTransforms = [")
    p = tmp_path / "bind.usda"
    p.write_text(text)
    seen: list[str] = []
    clip = usdemo.read_clip(p, warn=seen.append)
    assert clip.n_frames == 2 and clip.skeleton.bind_transforms is None
    assert any("bindTransforms" in w and "USD:" in w for w in seen), seen
    assert capfd.readouterr().err == ""


def test_captures_from_threads_leave_stderr_working(tmp_path, capfd):
    from concurrent.futures import ThreadPoolExecutor
    path = skel_file(tmp_path)
    with ThreadPoolExecutor(4) as pool:
        clips = list(pool.map(lambda _: usdemo.read_clip(path), range(8)))
    assert all(c.n_frames == 2 for c in clips)
    import os
    os.write(2, b"still here\n")
    assert "still here" in capfd.readouterr().err


def test_a_file_rewritten_while_its_layer_is_in_memory_is_read_fresh(tmp_path):
    from pxr import Sdf
    path = skel_file(tmp_path)
    held = Sdf.Layer.FindOrOpen(str(path))  # a host application keeping the layer alive
    assert usdemo.read_clip(path).n_frames == 2
    three = "{ 1: [(1,0,0,0), (1,0,0,0)], 2: [(0,1,0,0), (1,0,0,0)], 3: [(0,0,1,0), (1,0,0,0)] }"
    skel_file(tmp_path, rotations=three)  # same path, new content
    assert usdemo.read_clip(path).n_frames == 3
    assert held is not None


def test_reading_an_unchanged_file_does_not_reload_its_layer(tmp_path, monkeypatch):
    """Reloading a layer while another thread's stage reads it crashes USD: only a file changed
    since usdemo opened it is reloaded."""
    from pxr import Sdf
    from usdemo.usd import opening
    path = skel_file(tmp_path)
    held = Sdf.Layer.FindOrOpen(str(path))
    usdemo.read_clip(path)
    reloads = []
    real_find = Sdf.Layer.Find

    class Spy:
        def __init__(self, layer):
            self._layer, self.dirty = layer, layer.dirty

        def Reload(self, force=False):
            reloads.append(1)
            return self._layer.Reload(force)

    monkeypatch.setattr(opening.Sdf.Layer, "Find", lambda p: Spy(real_find(p)))
    for _ in range(3):
        usdemo.read_clip(path)
    assert reloads == []
    skel_file(tmp_path, rotations=GOOD_R.replace("(0,1,0,0)", "(0,0,1,0)"))
    usdemo.read_clip(path)
    assert reloads == [1]
    assert held is not None


def test_a_rewrite_racing_the_open_is_read_at_the_next_one(tmp_path, monkeypatch):
    """A writer landing right after the reload decision must not leave the file stale for good;
    nor may a rewrite whose modification time is put back (cp -p, rsync)."""
    import os

    import numpy as np
    from pxr import Sdf
    from usdemo.usd import opening
    three = "{ 1: [(1,0,0,0), (1,0,0,0)], 2: [(0,1,0,0), (1,0,0,0)], 3: [(0,0,1,0), (1,0,0,0)] }"
    path = skel_file(tmp_path)
    held = Sdf.Layer.FindOrOpen(str(path))
    usdemo.read_clip(path)
    decide = opening._refresh_cached_layer

    def racing(p, signature):
        decide(p, signature)
        skel_file(tmp_path, rotations=three)  # lands between the decision and the read

    monkeypatch.setattr(opening, "_refresh_cached_layer", racing)
    usdemo.read_clip(path)  # may read either version: the race itself
    monkeypatch.setattr(opening, "_refresh_cached_layer", decide)
    assert usdemo.read_clip(path).n_frames == 3
    st = os.stat(path)
    skel_file(tmp_path, rotations=three.replace("(0,0,1,0)", "(0,1,0,0)"))  # same size
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    clip = usdemo.read_clip(path)
    assert np.allclose(np.abs(clip.rotations[2, 0]), [1, 0, 0, 0])  # the new file's half turn about X
    assert held is not None
