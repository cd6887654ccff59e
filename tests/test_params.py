"""usdemo.params: one Param mechanism (bool, int, float, choice), layered and typed once."""
from __future__ import annotations

import numpy as np
import pytest

from usdemo import UsdemoError
from usdemo.errors import PluginError
from usdemo.params import Param, resolve

TABLE = {
    "mode": Param("a", "", choices=("a", "b")),
    "flag": Param(True, ""),
    "ratio": Param(0.5, "", minimum=0.0, maximum=1.0),
    "speed": Param(1.0, "", minimum=0.0, above=True),
    "share": Param(0.5, "", minimum=0.0, maximum=1.0, above=True),
    "cap": Param(0.5, "", maximum=1.0),
    "free": Param(0.5, ""),
    "count": Param(4, "", minimum=1),
}


def test_kinds_follow_the_default():
    assert [p.kind for p in TABLE.values()] == ["choice", "bool", "float", "float", "float", "float", "float", "int"]


def test_layers_override_in_order_and_strings_are_typed():
    got = resolve("est", TABLE, {"ratio": 0.2, "mode": "b"}, {"ratio": "0.75", "flag": "off", "count": "7"})
    assert got == {"mode": "b", "flag": False, "ratio": 0.75, "speed": 1.0, "share": 0.5, "cap": 0.5,
                   "free": 0.5, "count": 7}
    assert type(got["count"]) is int and type(got["ratio"]) is float


@pytest.mark.parametrize("raw, want", [("1", True), ("0", False), ("YES", True), (" no ", False),
                                       (True, True), (np.bool_(False), False)])
def test_bool_words_and_digits(raw, want):
    """--param foot_ik=1 means true (the host once refused it while the table accepted it)."""
    assert resolve("est", TABLE, {"flag": raw})["flag"] is want


@pytest.mark.parametrize("raw", ["4", 4, 4.0, " 4 ", np.int64(4), "4e0"])
def test_an_int_parameter_arrives_as_an_int(raw):
    value = resolve("est", TABLE, {"count": raw})["count"]
    assert value == 4 and type(value) is int


def test_stored_values_the_estimator_no_longer_declares_are_ignored():
    got = resolve("est", TABLE, {"count": 2}, stored={"count": 9, "gone": 1, "mode": "b"})
    assert got["count"] == 2 and got["mode"] == "b"


@pytest.mark.parametrize("layer, message", [
    ({"nope": 1}, r"estimator 'est' has no parameter 'nope' \(known: cap, count, flag, free, mode, ratio, share, "
                  r"speed\)"),
    ({"mode": "c"}, "estimator 'est' parameter mode='c': expected one of a, b"),
    ({"mode": 1}, "expected one of a, b"),
    ({"flag": "maybe"}, "expected true or false"),
    ({"flag": 1}, "expected true or false"),
    ({"ratio": "x"}, "expected a number in"),
    ({"ratio": 1.0}, r"expected a number in \[0, 1\)"),
    ({"speed": 0}, "expected a number > 0"),
    ({"speed": float("nan")}, "expected a number > 0"),
    ({"speed": True}, "speed=True: expected a number > 0"),     # not 1.0
    ({"share": 0.0}, r"expected a number in \(0, 1\)"),         # the open bound is shown open
    ({"cap": 2.0}, "expected a number < 1$"),
    ({"free": "inf"}, "expected a finite number$"),
    ({"count": "4.5"}, "parameter count='4.5': expected an integer >= 1"),
    ({"count": 0}, "expected an integer >= 1"),
    ({"count": False}, "expected an integer >= 1"),
])
def test_refusals_name_the_estimator_and_the_key(layer, message):
    with pytest.raises(UsdemoError, match=message):
        resolve("est", TABLE, layer)


@pytest.mark.parametrize("param, message", [
    (Param("x", ""), "a string parameter needs choices"),
    (Param("c", "", choices=("a", "b")), "not one of its choices"),
    (Param(2.0, "", minimum=3.0), "expected a number >= 3"),
    (Param(None, ""), "not a bool, int, float or choice"),
    (Param("a", "", choices="ab"), "choices must be a tuple of strings"),
])
def test_bad_declarations_are_refused(param, message):
    with pytest.raises((PluginError, UsdemoError), match=message):
        param.check("est", "k")
