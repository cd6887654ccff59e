"""Hostile component files (issue 16, item 5): every malformed field is a one-line InputError
naming the file. Each test is named after the defect it guards against."""
from __future__ import annotations

import re
import warnings

import pytest

from usdemo import samples
from usdemo.api import extract, load_component, save_component
from usdemo.errors import InputError, UsdemoWarning


@pytest.fixture(scope="module")
def seed(tmp_path_factory):
    comp = extract(samples.neutral_walk(n_cycles=1.0), samples.tired_walk(n_cycles=1.0))
    return save_component(comp, tmp_path_factory.mktemp("comp") / "seed.emotion.usda").read_text()


def _load(tmp_path, text):
    p = tmp_path / "x.emotion.usda"
    p.write_text(text)
    with pytest.raises(InputError) as info:
        load_component(p)
    assert info.value.path == str(p) and "\n" not in str(info.value) and len(str(info.value)) < 400
    return str(info.value)


def _extra(seed, value):
    return re.sub(r"string extra = '.*?'\n", lambda m: f"string extra = '{value}'\n", seed, count=1, flags=re.S)


def test_defect_component_extra_as_a_json_list(tmp_path, seed):
    assert "component 'extra' must be a JSON object, got list" in _load(tmp_path, _extra(seed, "[1, 2]"))


def test_defect_component_extra_nested_1e5_deep(tmp_path, seed):
    msg = _load(tmp_path, _extra(seed, "[" * 100_000 + "]" * 100_000))
    assert "nested more than 200 deep" in msg


def test_defect_component_5000_digit_numbers(tmp_path, seed):
    assert "a number with 5000 digits" in _load(tmp_path, _extra(seed, '{"a": ' + "1" * 5000 + "}"))
    text = seed.replace("double frameRatio = ", "double frameRatio = " + "1" * 5000 + "#", 1)
    p = tmp_path / "d.emotion.usda"
    p.write_text(text)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(InputError, match="frame_ratio must be positive and finite"):
            load_component(p)
    # USD's parser warning comes back as one capped UsdemoWarning, not raw C++ stderr
    assert caught and all(issubclass(w.category, UsdemoWarning) and len(str(w.message)) < 400 for w in caught)


def test_defect_component_sources_as_an_int(tmp_path, seed):
    text = re.sub(r"dictionary sources = \{.*?\n            \}\n", "int sources = 3\n", seed, count=1, flags=re.S)
    assert "component sources must be a dictionary of records" in _load(tmp_path, text)


def test_defect_component_params_as_a_string(tmp_path, seed):
    text = re.sub(r"dictionary params = \{.*?\n            \}\n", 'string params = "abc"\n', seed, count=1,
                  flags=re.S)
    assert "component 'params' must be a dictionary, got str" in _load(tmp_path, text)


def test_defect_component_token_array_where_doubles_belong(tmp_path, seed):
    text = re.sub(r"uniform double\[\] values:alpha = \[[^\]]*\]", 'uniform token[] values:alpha = ["a", "b"]',
                  seed, count=1)
    assert "component value 'alpha' is not an array of numbers" in _load(tmp_path, text)


def test_defect_component_unknown_type_name(tmp_path, seed):
    text = seed.replace("uniform double[] values:alpha", "uniform foo[] values:alpha", 1)
    assert "component value 'alpha' is not an array of numbers" in _load(tmp_path, text)


def test_defect_component_negative_shape(tmp_path, seed):
    text = seed.replace("int64[] shape = [22, 4]", "int64[] shape = [22, -1, -4]", 1)
    assert "has a negative size in its shape (22, -1, -4)" in _load(tmp_path, text)


def test_component_shape_product_cannot_wrap(tmp_path, seed):
    # numpy's int64 product of these wraps round; the exact product does not match 88 values
    text = seed.replace("int64[] shape = [22, 4]", "int64[] shape = [22, 4611686018427387904, 4611686018427387904, 4]", 1)
    assert "holds 88 numbers with shape" in _load(tmp_path, text)


def test_defect_component_record_key_of_4963_digits_raises_valueerror(tmp_path, seed):
    # found by benchmarks/fuzz.py (component): a dictionary key of thousands of digits went to int()
    text = seed.replace('dictionary "0" = {', 'dictionary "' + "7" * 4963 + '" = {', 1)
    assert "component sources must be keyed 0, 1, ...; found keys ['1', '7777" in _load(tmp_path, text)
