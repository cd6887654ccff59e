"""The emotion component file: exact round trip, USD layout, refusals, atomic writes."""
from __future__ import annotations

import os

import numpy as np
import pytest
from pxr import Sdf

from usdemo.component.file import (META_KEY, is_component_file, load_component, save_component)
from usdemo.component import FORMAT_VERSION, EmotionComponent
from usdemo.errors import InputError, OutputError


def _component(**changes) -> EmotionComponent:
    rng = np.random.default_rng(7)
    joints = ("Hips", "mixamorig:Spine", "Left Arm", "LeftForeArm")
    kw = dict(
        estimator="variance-bbox", estimator_version="1.2", joints=joints,
        values={
            "alpha": np.array([1 / 3, np.pi, 5e-324, 1e300]),
            "axes": rng.normal(size=(4, 2, 3)),
            "box-width": rng.uniform(size=4) * 1e-9,
            "empty": np.zeros((4, 0)),
        },
        frame_ratio=87 / 68, params={"min_width": 0.1 + 0.2, "n": 3, "big": 2**40, "flag": True,
                                     "mode": "initial", "weights": [0.5, 0.25]},
        sources=[{"role": "neutral", "path": "/data/walk normal.bvh", "sha256": "ab" * 32},
                 {"role": "emotional", "path": "tired:walk.usda", "sha256": "cd" * 32}],
        fallbacks=[{"joint": "Hips", "quantity": "beta", "reason": "zero-width box"},
                   {"joint": "LeftForeArm", "quantity": "gamma", "reason": "hinge", "floor": 0.03}],
        extra={"notes": ["a", None], "nested": {"k": 1.5}})
    kw.update(changes)
    return EmotionComponent(**kw)


def _same(a: EmotionComponent, b: EmotionComponent) -> None:
    assert (a.estimator, a.estimator_version, a.joints, a.format_version) == \
        (b.estimator, b.estimator_version, b.joints, b.format_version)
    assert a.frame_ratio == b.frame_ratio
    assert set(a.values) == set(b.values)
    for k in a.values:
        assert a.values[k].shape == b.values[k].shape, k
        assert a.values[k].dtype == b.values[k].dtype == np.float64
        np.testing.assert_array_equal(a.values[k], b.values[k])  # exact, not close
    assert dict(a.params) == dict(b.params)
    assert [type(v) for v in a.params.values()] == [type(b.params[k]) for k in a.params]
    assert list(a.sources) == list(b.sources)
    assert list(a.fallbacks) == list(b.fallbacks)
    assert dict(a.extra) == dict(b.extra)


def test_round_trip_is_exact(tmp_path):
    c = _component()
    out = save_component(c, tmp_path / "tired.emotion.usda")
    assert out == tmp_path / "tired.emotion.usda"
    _same(c, load_component(out))


def test_round_trip_usdc(tmp_path):
    c = _component()
    _same(c, load_component(save_component(c, tmp_path / "tired.emotion.usdc")))


def test_layout_is_plain_usd(tmp_path):
    c = _component()
    path = save_component(c, tmp_path / "c.emotion.usda", provenance={"version": "x", "command": "usdemo extract"})
    layer = Sdf.Layer.OpenAsAnonymous(os.fspath(path))
    assert layer.defaultPrim == "EmotionComponent"
    data = layer.customLayerData
    assert data[META_KEY]["estimator"] == "variance-bbox"
    assert data[META_KEY]["formatVersion"] == FORMAT_VERSION
    assert data["usdemo"]["command"] == "usdemo extract"
    prim = layer.GetPrimAtPath("/EmotionComponent")
    joints = prim.attributes["joints"]
    assert joints.typeName == Sdf.ValueTypeNames.StringArray
    assert list(joints.default) == list(c.joints)
    alpha = prim.attributes["values:alpha"]
    assert alpha.typeName == Sdf.ValueTypeNames.DoubleArray
    assert "shape" not in alpha.customData
    axes = prim.attributes["values:axes"]
    assert list(axes.customData["shape"]) == [4, 2, 3]
    assert len(axes.default) == 24
    # an invalid identifier is sanitised, the original name kept
    assert prim.attributes["values:box_width"].customData["name"] == "box-width"
    text = path.read_text()
    assert "0.3333333333333333" in text  # full precision in the text


def test_refuses_existing_output_unless_forced(tmp_path):
    out = tmp_path / "c.emotion.usda"
    save_component(_component(), out)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="exists"):
        save_component(_component(frame_ratio=2.0), out)
    assert out.read_bytes() == before
    save_component(_component(frame_ratio=2.0), out, force=True)
    assert load_component(out).frame_ratio == 2.0


def test_refuses_output_equal_to_input(tmp_path):
    inp = tmp_path / "in.usda"
    inp.write_text("#usda 1.0\n")
    with pytest.raises(OutputError, match="also an input"):
        save_component(_component(), inp, force=True, inputs=[inp])
    assert inp.read_text() == "#usda 1.0\n"


def test_refuses_non_usd_suffix(tmp_path):
    # the message lists what is accepted (any .usda, not only .emotion.usda, which it demanded)
    with pytest.raises(OutputError, match=r"is a \.usda, \.usdc or \.usd layer \(NAME\.emotion\.usda by "
                                          r"convention\), not '\.json'") as exc:
        save_component(_component(), tmp_path / "c.json")
    assert exc.value.path == os.fspath(tmp_path / "c.json")
    assert list(tmp_path.iterdir()) == []


def test_unstorable_extra_leaves_nothing(tmp_path):
    c = _component(extra={"bad": object()})
    with pytest.raises(OutputError, match="JSON"):
        save_component(c, tmp_path / "c.emotion.usda")
    assert list(tmp_path.iterdir()) == []


def test_newer_format_version_is_refused(tmp_path):
    path = save_component(_component(format_version=FORMAT_VERSION + 1), tmp_path / "new.emotion.usda")
    with pytest.raises(InputError, match=r"format version 2 is newer.*upgrade usdemo") as exc:
        load_component(path)
    assert exc.value.path == os.fspath(path)


@pytest.mark.parametrize("text, message", [
    ("#usda 1.0\ndef Xform \"World\" {}\n", "not an emotion component"),
    ("this is not usd at all\n", "not a readable USD layer"),
])
def test_not_a_component(tmp_path, text, message):
    path = tmp_path / "x.usda"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as exc:
        load_component(path)
    assert exc.value.path == os.fspath(path)
    assert not is_component_file(path)


def test_a_truncated_file_gives_the_parsers_line_and_column_without_cpp_names(tmp_path):
    """It gave the line of USD's C++ header that raised (textParserHelpers.h:48) and the text
    parser's namespaces (pxrInternal_..._pegtl::)."""
    from usdemo.usd.stage_util import layer_info

    text = save_component(_component(), tmp_path / "c.emotion.usda").read_text()
    cut = text.index("walk normal.bvh")  # inside a quoted string
    path = tmp_path / "trunc.emotion.usda"
    path.write_text(text[:cut])
    line = text[:cut].count("\n") + 1
    for read in (load_component, layer_info):
        with pytest.raises(InputError, match="not a readable USD layer") as exc:
            read(path)
        assert exc.value.path == os.fspath(path)
        assert exc.value.line == line and exc.value.column is not None
        assert "pxrInternal" not in exc.value.message and ".h " not in exc.value.message


def test_missing_and_wrong_kind_of_file(tmp_path):
    with pytest.raises(InputError, match="no such component file"):
        load_component(tmp_path / "none.emotion.usda")
    bvh = tmp_path / "walk.bvh"
    bvh.write_text("HIERARCHY\n")
    with pytest.raises(InputError, match="expected a .emotion.usda file"):
        load_component(bvh)


def test_value_of_wrong_size_is_refused(tmp_path):
    path = save_component(_component(), tmp_path / "c.emotion.usda")
    layer = Sdf.Layer.FindOrOpen(os.fspath(path))
    from pxr import Vt
    layer.GetAttributeAtPath("/EmotionComponent.values:alpha").default = Vt.DoubleArray([1.0, 2.0])
    layer.Save()
    with pytest.raises(InputError, match=r"'alpha' holds 2 numbers.*4 joints"):
        load_component(path)


def test_malformed_shape_is_refused(tmp_path):
    path = save_component(_component(), tmp_path / "c.emotion.usda")
    layer = Sdf.Layer.FindOrOpen(os.fspath(path))
    layer.GetAttributeAtPath("/EmotionComponent.values:axes").customData = {"shape": "4,2,3"}
    layer.Save()
    with pytest.raises(InputError, match=r"'axes' has customData shape '4,2,3'; expected a list of integers"):
        load_component(path)  # was a bare ValueError from int(',')


def test_is_component_file(tmp_path):
    path = save_component(_component(), tmp_path / "plain_name.usda")
    assert is_component_file(path)
    assert not is_component_file(tmp_path / "missing.usda")


def test_usdemo_inspect_shows_a_table(tmp_path, capsys):
    import json

    from usdemo.cli import main
    path = save_component(_component(), tmp_path / "plain.usda")  # recognised by content, not name
    assert main(["inspect", str(path)]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert "emotion component (format 1)" in lines[0]
    assert "variance-bbox 1.2" in text and "frame ratio  1.27941" in text
    header = next(line for line in lines if line.startswith("joint "))
    assert header.split()[:3] == ["joint", "alpha", "box-width"]
    row = next(line for line in lines if line.startswith("Hips "))
    assert row.split()[1] == "0.3333" and row.rstrip().endswith("beta")
    assert "  Hips: beta: zero-width box" in lines
    assert main(["inspect", "--json", str(path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["kind"] == "emotion-component"
    assert data["joints"][0]["alpha"] == 1 / 3
    assert data["joints"][3]["fallbacks"] == ["gamma: hinge"]
    assert data["values"]["axes"] == [4, 2, 3]


def test_duplicate_or_non_finite_values_are_refused(tmp_path):
    from pxr import Vt
    path = save_component(_component(), tmp_path / "c.emotion.usda")
    layer = Sdf.Layer.FindOrOpen(os.fspath(path))
    layer.GetAttributeAtPath("/EmotionComponent.joints").default = Vt.StringArray(["Hips", "Hips", "A", "B"])
    layer.Save()
    with pytest.raises(InputError, match="'Hips' is listed twice"):
        load_component(path)
    path2 = save_component(_component(), tmp_path / "d.emotion.usda")
    text = path2.read_text().replace("[0.3333333333333333,", "[nan,", 1)
    path2.write_text(text)
    with pytest.raises(InputError, match="invalid component: component value 'alpha' holds non-finite"):
        load_component(path2)


def test_fallback_records_are_listed_in_order(tmp_path):
    from usdemo.component.file import load_component, save_component
    from usdemo.component import EmotionComponent
    import numpy as np
    fallbacks = [{"joint": f"j{i}", "quantity": "alpha", "reason": "static"} for i in range(12)]
    comp = EmotionComponent("tiny", "1", ("a",), {"alpha": np.ones(1)}, fallbacks=fallbacks)
    path = save_component(comp, tmp_path / "c.emotion.usda")
    text = path.read_text()
    assert text.index('"00"') < text.index('"01"') < text.index('"09"') < text.index('"10"') < text.index('"11"')
    assert [f["joint"] for f in load_component(path).fallbacks] == [f"j{i}" for i in range(12)]
