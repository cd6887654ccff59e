"""Hostile UsdSkel files (issue 16, items 5 and 8): wrong property types, degenerate rest
matrices, metadata of the wrong kind, reference cycles and parse errors on huge one-line
files all end in one stable line. Each test is named after the defect it guards against."""
from __future__ import annotations

import subprocess
import sys

import pytest

from usdemo.api import read_clip
from usdemo.errors import InputError

SMALL = """#usda 1.0
(
    defaultPrim = "Character"
    framesPerSecond = 30
    timeCodesPerSecond = 30
    startTimeCode = 0
    endTimeCode = 1
    metersPerUnit = 0.01
    upAxis = "Y"
)

def SkelRoot "Character"
{
    def Skeleton "Skeleton" (
        prepend apiSchemas = ["SkelBindingAPI"]
    )
    {
        uniform matrix4d[] bindTransforms = [( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 95, 0, 1) ), ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 105, 0, 1) )]
        uniform token[] joints = ["Hips", "Hips/Spine"]
        uniform matrix4d[] restTransforms = [( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 95, 0, 1) ), ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 10, 0, 1) )]
        rel skel:animationSource = </Character/Skeleton/Animation>

        def SkelAnimation "Animation"
        {
            uniform token[] joints = ["Hips", "Hips/Spine"]
            quatf[] rotations.timeSamples = {
                0: [(1, 0, 0, 0), (1, 0, 0, 0)],
                1: [(0.9998, 0.02, 0, 0), (1, 0, 0, 0)],
            }
            half3[] scales = [(1, 1, 1), (1, 1, 1)]
            float3[] translations.timeSamples = {
                0: [(0, 95, 0), (0, 10, 0)],
                1: [(1, 95, 0), (0, 10, 0)],
            }
        }
    }
}
"""

ROT_A = "( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 10, 0, 1) )"


def _file(tmp_path, old="", new="", name="s.usda"):
    assert old in SMALL
    p = tmp_path / name
    p.write_text(SMALL.replace(old, new, 1) if old else SMALL)
    return p


def _usdemo(*args, cwd):
    return subprocess.run([sys.executable, "-m", "usdemo", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


def test_the_small_file_reads(tmp_path):
    assert read_clip(_file(tmp_path)).n_joints == 2


@pytest.mark.parametrize("old, new, message", [
    ('uniform token[] joints = ["Hips", "Hips/Spine"]\n        uniform matrix4d[] rest',
     'uniform string[] joints = ["Hips", "Hips/Spine"]\n        uniform matrix4d[] rest',
     r"joints attribute </Character/Skeleton.joints> is string\[\], expected uniform token\[\]"),
    ("            uniform token[] joints", "            uniform string[] joints",
     r"SkelAnimation joints </Character/Skeleton/Animation.joints> is string\[\], expected uniform token\[\]"),
    (ROT_A, "( (0, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0), (0, 10, 0, 1) )",
     r"restTransforms of </Character/Skeleton> element 1 has a zero \(or degenerate\) scale"),
    (ROT_A, "( (nan, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 10, 0, 1) )",
     r"restTransforms of </Character/Skeleton> element 1 holds a non-finite value"),
    ('upAxis = "Y"', "upAxis = </Y>", r"the stage's upAxis is Sdf.Path\('/Y'\); expected a token"),
    ("rel skel:animationSource = </Character/Skeleton/Animation>", 'string skel:animationSource = "x"',
     r"UsdSkel cannot bind it: .*skel:animationSource> is not a relationship"),
    ("half3[] scales", "foo3[] scales",
     r"attribute </Character/Skeleton/Animation.scales> is authored as foo3\[\], which USD cannot read"),
])
def test_defect_usdskel_wrong_types_raise_tracebacks(tmp_path, old, new, message):
    p = _file(tmp_path, old, new)
    with pytest.raises(InputError, match=message):
        read_clip(p)
    r = _usdemo("convert", p.name, "-o", "o.bvh", cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and lines[0].startswith("usdemo: error: s.usda: "), r.stderr


def test_defect_usd_reference_cycle_prints_7_lines_with_an_anonymous_address(tmp_path):
    (tmp_path / "a.usda").write_text('#usda 1.0\n(defaultPrim="A")\ndef "A" (prepend references = @./b.usda@) {}\n')
    (tmp_path / "b.usda").write_text('#usda 1.0\n(defaultPrim="B")\ndef "B" (prepend references = @./a.usda@) {}\n')
    runs = [_usdemo("convert", "a.usda", "-o", "o.bvh", cwd=tmp_path) for _ in range(2)]
    assert runs[0].stderr == runs[1].stderr, "the message changes from run to run"
    lines = runs[0].stderr.strip().splitlines()
    assert len(lines) == 1 and "Cycle detected" in lines[0] and "0x" not in lines[0], runs[0].stderr
    check = [_usdemo("check", "a.usda", cwd=tmp_path) for _ in range(2)]
    assert check[0].stdout == check[1].stdout and check[0].stderr == check[1].stderr
    assert "0x" not in check[0].stdout + check[0].stderr
    cycle = [ln for ln in check[0].stdout.splitlines() if "Cycle" in ln]
    assert len(cycle) == 1 and cycle[0].startswith("Error: Cycle detected: ") and "which references" in cycle[0]


def test_defect_usd_parse_error_on_a_cr_only_file_echoes_the_whole_file(tmp_path):
    p = tmp_path / "cr.usda"
    p.write_bytes(b"#usda 1.0\r" + b'def X "a" {}\r' * 30000 + b"def [[[\r")
    r = _usdemo("convert", "cr.usda", "-o", "o.bvh", cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and len(lines[0]) < 400, r.stderr[:500]


def test_defect_usd_typed_array_error_spills_onto_a_second_line(tmp_path):
    p = _file(tmp_path, "[(0, 95, 0), (0, 10, 0)]", '[(0, 95, 0), (0, 10, "x")]')
    r = _usdemo("convert", p.name, "-o", "o.bvh", cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and "cannot open as USD" in lines[0], r.stderr


def test_defect_usd_parse_error_quoting_non_utf8_bytes_raises_unicodedecodeerror(tmp_path):
    # found by the fuzzer (tests/test_fuzz.py, component files): USD's message quotes the bad
    # bytes and str() of its exception fails to decode them
    p = tmp_path / "bad.usda"
    p.write_bytes(b'#usda\x801.0\ndef X "a" {}\n')
    with pytest.raises(InputError, match=r"cannot open as USD: Invalid layer header '#usda\ufffd1.0'") as info:
        read_clip(p)
    assert (info.value.line, info.value.column) == (1, 1)
    from usdemo.api import load_component
    with pytest.raises(InputError, match="Invalid layer header"):
        load_component(p)


def test_defect_usd_joints_of_an_unregistered_type_raise_typeerror(tmp_path):
    # found by benchmarks/fuzz.py (usd): the problem was reported, then describing it iterated
    # the unreadable value
    p = _file(tmp_path, 'uniform token[] joints = ["Hips", "Hips/Spine"]\n        uniform matrix4d[] rest',
              'uniform unifoken[] joints = ["Hips", "Hips/Spine"]\n        uniform matrix4d[] rest')
    with pytest.raises(InputError, match=r"0 joints; its joints attribute </Character/Skeleton.joints> is "
                                         r"unifoken\[\], expected uniform token\[\]"):
        read_clip(p)


def test_defect_usd_skel_binding_authored_as_an_attribute_raises_tf_error(tmp_path):
    # found by benchmarks/fuzz.py (usd): UsdSkel.Cache.Populate raised Tf.ErrorException
    p = _file(tmp_path, 'def SkelRoot "Character"\n{\n', 'def SkelRoot "Character" (prepend apiSchemas = '
              '["SkelBindingAPI"])\n{\n    float skel:skeleton = 1\n')
    with pytest.raises(InputError, match=r"UsdSkel cannot bind it: .*Character.skel:skeleton> is not a relationship"):
        read_clip(p)


def test_defect_usd_bind_transforms_of_an_unregistered_type_raise_typeerror(tmp_path):
    # found by benchmarks/fuzz.py (usd): len() of the unreadable value; now treated as missing
    p = _file(tmp_path, "uniform matrix4d[] bindTransforms", "uniform unifo bindTransforms")
    with pytest.warns(UserWarning):
        clip = read_clip(p)
    assert clip.n_joints == 2


def test_defect_usd_non_finite_world_transform_raises_linalgerror(tmp_path):
    # found by benchmarks/fuzz.py (usd): an animated xformOp:transform holding nan reached the
    # placement's SVD ("SVD did not converge")
    p = _file(tmp_path, 'def SkelRoot "Character"\n{\n',
              'def SkelRoot "Character"\n{\n    matrix4d xformOp:transform.timeSamples = {\n'
              '        0: ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) ),\n'
              '        1: ( (nan, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) ),\n    }\n'
              '    uniform token[] xformOpOrder = ["xformOp:transform"]\n')
    with pytest.raises(InputError, match=r"the world transform of the Skeleton </Character/Skeleton> \(its "
                                         r"xformOps and its ancestors'\) is not finite at time code 1"):
        read_clip(p)
