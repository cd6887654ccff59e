"""``usdemo convert`` and ``usdemo inspect``: exit codes, refusals, atomic output, provenance.

The tests use an in-process ``.npz`` reader/writer plugin so that they do not depend on the
BVH or USD readers; real files are converted in tests/test_fidelity.py.
"""
from __future__ import annotations

import json
import types

import numpy as np
import pytest
from pxr import Sdf

import usdemo
from usdemo import rotations as rot
from usdemo.atomic import sha256_file
from usdemo.cli import common, main
from usdemo.cli import inspect as inspect_cmd
from usdemo.clip import Clip, ClipSource, Skeleton
from usdemo.errors import InputError
from usdemo.plugins import PluginHost, reset_host
from usdemo.records import ReaderSpec, WriterSpec
from usdemo.usd.validate import failed, validate_file

SEEN_OPTIONS: list[dict] = []


def save_npz(path, frames=8, seed=0):
    rng = np.random.default_rng(seed)
    t = np.tile([[0, 90, 0], [0, 10, 0], [0, 10, 0]], (frames, 1, 1)).astype(float)
    t[:, 0, 0] = np.linspace(0, 30, frames)
    q = rot.make_continuous(rot.from_euler("ZXY", rng.normal(0, 25, (frames, 3, 3))))
    q[:, 2] = [0, 0, 0, 1]  # the head does not move
    np.savez(path, translations=t, rotations=q)


def read_npz(path, options):
    SEEN_OPTIONS.append(dict(options))
    with np.load(path) as data:
        if "translations" not in data:
            raise InputError("not a clip archive: no 'translations' array", path=path)
        t, q = data["translations"], data["rotations"]
    sk = Skeleton(joints=("Hips", "Spine", "Head"), parents=np.array([-1, 0, 1]),
                  rest_translations=t[0], rest_rotations=np.tile([0, 0, 0, 1.0], (3, 1)))
    return Clip(skeleton=sk, translations=t, rotations=q, fps=24.0,
                meters_per_unit={"m": 1.0}.get(options.get("units"), 0.01),
                source=ClipSource(path=str(path), format="npz"))


def write_npz(clip, path, options):
    if clip.metadata.get("fail"):
        raise OSError("simulated disk failure")
    with open(path, "wb") as f:
        np.savez(f, translations=clip.translations, rotations=clip.rotations)


def write_broken(clip, path, options):
    path.write_bytes(b"half a file")
    raise OSError("simulated disk failure")


plugin = types.SimpleNamespace(
    usdemo_readers=usdemo.hookimpl(lambda: [ReaderSpec("npz", (".npz",), read_npz)]),
    usdemo_writers=usdemo.hookimpl(lambda: [WriterSpec("npz", (".npz",), write_npz),
                                            WriterSpec("broken", (".broken",), write_broken)]))


@pytest.fixture(autouse=True)
def npz_plugin():
    SEEN_OPTIONS.clear()
    reset_host(PluginHost(autoload=False, extra_plugins={"npz-test": plugin}))
    yield
    reset_host(None)


@pytest.fixture
def clip_file(tmp_path):
    path = tmp_path / "walk.npz"
    save_npz(path)
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# -- convert --------------------------------------------------------------------------------

@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usd"])
def test_convert_writes_a_valid_layer(tmp_path, clip_file, capsys, ext):
    out = tmp_path / f"walk{ext}"
    code, stdout, err = run(capsys, "convert", clip_file, "-o", out)
    assert code == 0, err
    assert "8 frames x 3 joints at 24 fps" in stdout
    assert [i.line() for i in validate_file(out) if i.fails] == []
    code, stdout, _ = run(capsys, "check", out)
    assert code == 0 and stdout.strip() == "Success!"


def test_convert_records_provenance(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.usda"
    assert run(capsys, "convert", clip_file, "-o", out)[0] == 0
    prov = Sdf.Layer.FindOrOpen(str(out)).customLayerData["usdemo"]
    assert prov["version"] == usdemo.__version__
    assert prov["command"] == f"usdemo convert {clip_file} -o {out}"
    assert prov["sources"]["0"]["sha256"] == sha256_file(clip_file)
    assert prov["sources"]["0"]["role"] == "source"


def test_convert_twice_is_byte_identical(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.usda"
    assert run(capsys, "convert", clip_file, "-o", out)[0] == 0
    first = out.read_bytes()
    assert run(capsys, "convert", clip_file, "-o", out, "--force")[0] == 0
    # the command line is recorded, and it now has --force: compare with that removed
    second = out.read_bytes().replace(b" --force", b"")
    assert first == second


def test_read_options_reach_the_reader(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.usda"
    code, _, err = run(capsys, "convert", clip_file, "-o", out, "--units", "m", "--drop-end-sites",
                       "--skeleton", "/Root/Skel")
    assert code == 0, err
    opts = SEEN_OPTIONS[-1]
    assert opts["units"] == "m" and opts["drop_end_sites"] is True and opts["skeleton"] == "/Root/Skel"
    assert callable(opts["warn"])
    assert Sdf.Layer.FindOrOpen(str(out)).pseudoRoot.GetInfo("metersPerUnit") == 1.0


def test_existing_output_needs_force(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.usda"
    out.write_text("keep me")
    code, _, err = run(capsys, "convert", clip_file, "-o", out)
    assert code == 1
    assert err.strip() == f"usdemo: error: output {out} exists; pass --force to replace it"
    assert out.read_text() == "keep me"
    assert SEEN_OPTIONS == []  # refused before reading
    assert run(capsys, "convert", clip_file, "-o", out, "--force")[0] == 0
    assert out.read_bytes().startswith(b"#usda 1.0")


def test_a_directory_output_is_refused_as_a_directory(tmp_path, clip_file, capsys):
    out = tmp_path / "shots.usda"
    out.mkdir()
    for extra in ((), ("--force",)):
        code, _, err = run(capsys, "convert", clip_file, "-o", out, *extra)
        assert code == 1 and err.strip() == f"usdemo: error: output {out} is a directory; expected a file path"
    assert out.is_dir() and SEEN_OPTIONS == []


def test_output_equal_to_input_is_refused_even_with_force(tmp_path, clip_file, capsys):
    before = clip_file.read_bytes()
    code, _, err = run(capsys, "convert", clip_file, "-o", clip_file, "--force")
    assert code == 1 and "is also an input" in err
    assert clip_file.read_bytes() == before
    # through another spelling of the same path
    code, _, err = run(capsys, "convert", clip_file, "-o", tmp_path / "." / "walk.npz", "--force")
    assert code == 1 and "is also an input" in err


def test_any_reader_to_any_writer(tmp_path, clip_file, capsys):
    out = tmp_path / "copy.npz"
    assert run(capsys, "convert", clip_file, "-o", out)[0] == 0
    with np.load(out) as a, np.load(clip_file) as b:
        np.testing.assert_allclose(a["translations"], b["translations"])
    # --writer overrides the extension
    out2 = tmp_path / "copy.bin"
    assert run(capsys, "convert", clip_file, "-o", out2, "--writer", "usdskel")[0] == 1  # usdskel needs .usd*
    assert not out2.exists()


def test_failing_writer_leaves_no_partial_file(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.broken"
    code, _, err = run(capsys, "convert", clip_file, "-o", out)
    assert code == 1
    assert err.strip() == f"usdemo: error: {out}: cannot write: simulated disk failure"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.npz"]


def test_bad_input_is_one_line_exit_1_no_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, other=np.zeros(3))
    code, _, err = run(capsys, "convert", bad, "-o", tmp_path / "o.usda")
    assert code == 1
    assert err.strip() == f"usdemo: error: {bad}: not a clip archive: no 'translations' array"
    assert not (tmp_path / "o.usda").exists()
    code, _, err = run(capsys, "--debug", "convert", bad, "-o", tmp_path / "o.usda")
    assert code == 1 and "Traceback" in err


def test_missing_input_and_unknown_formats(tmp_path, capsys):
    code, _, err = run(capsys, "convert", tmp_path / "nope.npz", "-o", tmp_path / "o.usda")
    assert code == 1 and "no such file" in err
    (tmp_path / "a.xyz").write_text("?")
    code, _, err = run(capsys, "convert", tmp_path / "a.xyz", "-o", tmp_path / "o.usda")
    assert code == 1 and "no reader for this file type" in err
    code, _, err = run(capsys, "convert", tmp_path / "a.xyz", "-o", tmp_path / "o.xyz")
    assert code == 1 and "no writer for this file type" in err


def test_usage_errors_exit_2(tmp_path, clip_file, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["convert", str(clip_file), "-o", str(tmp_path / "o.usda"), "--units", "furlong"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["convert", str(clip_file)])
    assert exc.value.code == 2
    capsys.readouterr()


def test_common_helpers_for_other_commands(tmp_path, clip_file):
    import argparse
    p = argparse.ArgumentParser()
    p.add_argument("input")
    common.add_read_options(p)
    common.add_write_options(p)
    args = p.parse_args([str(clip_file), "-o", str(tmp_path / "o.usda"), "--units", "m"])
    args.argv = ["mycmd", str(clip_file)]
    common.check_output(args, inputs=[args.input])
    clip = common.read_input(args, args.input)
    out = common.write_output(args, clip, inputs=[(args.input, "target")],
                              provenance_extra={"estimator": "variance-bbox", "params": {"k": 2}})
    prov = Sdf.Layer.FindOrOpen(str(out)).customLayerData["usdemo"]
    assert prov["command"] == f"usdemo mycmd {clip_file}"
    assert prov["estimator"] == "variance-bbox" and prov["params"]["k"] == 2
    assert prov["sources"]["0"]["role"] == "target"


# -- inspect --------------------------------------------------------------------------------

def test_inspect_json(clip_file, capsys):
    code, out, err = run(capsys, "inspect", clip_file, "--json")
    assert code == 0, err
    s = json.loads(out)
    assert (s["frames"], s["fps"], s["n_joints"], s["up_axis"]) == (8, 24.0, 3, "Y")
    assert s["duration_s"] == pytest.approx(7 / 24)
    assert s["meters_per_unit"] == 0.01
    assert [(j["name"], j["parent"]) for j in s["joints"]] == [("Hips", None), ("Spine", "Hips"),
                                                               ("Head", "Spine")]
    hips, spine, head = s["joints"]
    assert hips["translation_animated"] and not spine["translation_animated"]
    assert hips["translation_range"] == pytest.approx(30.0)
    assert head["rotation_about_rest_deg"] == [0.0, 0.0] and head["rotation_spread_deg"] == 0.0
    assert hips["rotation_about_rest_deg"][1] > 10


def test_inspect_text(clip_file, capsys):
    code, out, _ = run(capsys, "inspect", clip_file)
    assert code == 0
    assert "8 at 24 fps (0.292 s)" in out
    assert "metersPerUnit 0.01, up axis Y" in out
    lines = [line.split() for line in out.splitlines()]
    head = next(line for line in lines if line and line[0] == "Head")
    assert head[1] == "Spine" and head[-1] == "static"


def test_inspect_usd_stage_timing(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.usda"
    assert run(capsys, "convert", clip_file, "-o", out)[0] == 0
    info = inspect_cmd.usd_stage_info(out)
    assert info["timeCodesPerSecond"] == 24.0 and info["framesPerSecond"] == 24.0
    assert (info["startTimeCode"], info["endTimeCode"]) == (0.0, 7.0)
    assert info["defaultPrim"] == "walk" and info["upAxis"] == "Y"
    assert info["usdemo"]["sources"][0]["sha256"] == sha256_file(clip_file)


def test_inspect_dispatches_to_registered_inspectors(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(inspect_cmd, "INSPECTORS", [])
    f = tmp_path / "x.emotion.usda"
    f.write_text("#usda 1.0\n")
    inspect_cmd.register_inspector(inspect_cmd.Inspector(
        "component", lambda p: p.name.endswith(".emotion.usda"),
        lambda p, args: {"kind": "component", "path": str(p)}, lambda s: f"component {s['path']}"))
    code, out, _ = run(capsys, "inspect", f)
    assert code == 0 and out.strip() == f"component {f}"
    code, out, _ = run(capsys, "inspect", f, "--json")
    assert json.loads(out) == {"kind": "component", "path": str(f)}


def test_inspect_errors(tmp_path, capsys):
    code, _, err = run(capsys, "inspect", tmp_path / "none.npz")
    assert code == 1 and "no such file" in err


def test_written_layer_of_a_converted_clip_is_checked_clean(tmp_path, clip_file, capsys):
    out = tmp_path / "walk.usdc"
    assert run(capsys, "convert", clip_file, "-o", out)[0] == 0
    assert not failed(validate_file(out))


# -- with the real readers ------------------------------------------------------------------

def test_convert_real_bvh_reuses_the_readers_hash_and_passes_check(tmp_path, data_file, capsys):
    src = data_file("bvh-quirks/20tab__test_freebvh.bvh")
    out = tmp_path / "mixamo.usda"
    code, stdout, err = run(capsys, "convert", src, "-o", out)
    assert code == 0, err
    prov = Sdf.Layer.FindOrOpen(str(out)).customLayerData["usdemo"]
    assert prov["sources"]["0"]["sha256"] == sha256_file(src)
    assert run(capsys, "check", out)[:2] == (0, "Success!\n")
    # the USD reader gives the original (unsanitised) joint names back
    code, stdout, _ = run(capsys, "inspect", out, "--json")
    names = [j["name"] for j in json.loads(stdout)["joints"]]
    assert names[0] == "mixamorig:Hips"


def test_convert_over_writes_an_override_layer_and_leaves_the_asset(tmp_path, clip_file, capsys):
    asset = tmp_path / "asset.usda"
    assert run(capsys, "convert", clip_file, "-o", asset)[0] == 0
    before = sha256_file(asset)
    anim = tmp_path / "anim.usda"
    code, _, err = run(capsys, "convert", asset, "-o", anim, "--over")
    assert code == 0, err
    assert sha256_file(asset) == before
    layer = Sdf.Layer.FindOrOpen(str(anim))
    assert list(layer.subLayerPaths) == ["asset.usda"]
    assert run(capsys, "check", anim)[:2] == (0, "Success!\n")


def test_over_refuses_another_writer(tmp_path, clip_file, capsys):
    code, _, err = run(capsys, "convert", clip_file, "-o", tmp_path / "o.npz", "--over", "--writer", "npz")
    assert code == 1 and "--over writes a USD override layer" in err
    assert not (tmp_path / "o.npz").exists()


def test_over_is_refused_before_reading_when_the_writer_or_asset_is_not_usd(tmp_path, capsys, monkeypatch):
    """--over with an output whose extension picks a non-USD writer, or over a non-USD asset."""
    reads = []
    host = PluginHost(autoload=False, extra_plugins={"npz": types.SimpleNamespace(
        usdemo_readers=usdemo.hookimpl(lambda: [ReaderSpec("npz", (".npz",), lambda p, o: reads.append(p))]),
        usdemo_writers=usdemo.hookimpl(lambda: [WriterSpec("npz", (".npz",), write_npz)]))})
    reset_host(host)
    src = tmp_path / "in.npz"
    save_npz(src)
    assert main(["convert", str(src), "-o", str(tmp_path / "out.npz"), "--over"]) == 1
    assert "the output's writer is 'npz'" in capsys.readouterr().err
    assert main(["convert", str(src), "-o", str(tmp_path / "out.usda"), "--over"]) == 1
    assert "in.npz: --over sits over a USD asset" in capsys.readouterr().err
    assert reads == [] and sorted(p.name for p in tmp_path.iterdir()) == ["in.npz"]
