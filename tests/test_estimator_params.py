"""Shared estimator parameter tables: layering, coercion of CLI strings, refusals."""
from __future__ import annotations

import numpy as np
import pytest

from usdemo import Clip, Skeleton, UsdemoError
from usdemo.params import Param, require_frames, require_same_joints, resolve_params

TABLE = {
    "mode": Param("a", "", choices=("a", "b")),
    "flag": Param(True, ""),
    "ratio": Param(0.5, "", minimum=0.0, maximum=1.0),
    "speed": Param(1.0, "", minimum=0.0, above=True),
    "share": Param(0.5, "", minimum=0.0, maximum=1.0, above=True),
    "cap": Param(0.5, "", maximum=1.0),
    "free": Param(0.5, ""),
}


def test_layers_override_in_order_and_strings_are_coerced():
    got = resolve_params("est", TABLE, {"ratio": 0.2, "mode": "b"}, {"ratio": "0.75", "flag": "off"})
    assert got == {"mode": "b", "flag": False, "ratio": 0.75, "speed": 1.0, "share": 0.5, "cap": 0.5,
                   "free": 0.5}


@pytest.mark.parametrize("layer, message", [
    ({"nope": 1}, r"estimator 'est' has no parameter 'nope' \(known: mode, flag, ratio, speed, share, cap, free\)"),
    ({"mode": "c"}, "expected one of a, b"),
    ({"flag": "maybe"}, "expected true or false"),
    ({"ratio": "x"}, "expected a number$"),
    ({"ratio": 1.0}, r"expected a number in \[0, 1\)"),
    ({"speed": 0}, "expected a number > 0"),
    ({"speed": float("nan")}, "expected a number > 0"),
    ({"speed": True}, "speed=True: expected a number$"),     # not 1.0
    ({"share": 0.0}, r"expected a number in \(0, 1\)"),       # the open bound is shown open
    ({"cap": 2.0}, "expected a number < 1$"),                 # a maximum alone was "expected a number finite"
    ({"free": "inf"}, "expected a finite number$"),
])
def test_refusals_name_the_key(layer, message):
    with pytest.raises(UsdemoError, match=message):
        resolve_params("est", TABLE, layer)


def test_frame_and_joint_checks():
    skel = Skeleton(("a",), [-1], np.zeros((1, 3)), [[0, 0, 0, 1.0]])
    clip = Clip(skel, np.zeros((2, 1, 3)), np.tile([0, 0, 0, 1.0], (2, 1, 1)), fps=30)
    with pytest.raises(UsdemoError, match=r"the target clip has 2 frame\(s\); est needs at least 3 \(why\)"):
        require_frames("est", clip, "target", 3, "why")
    require_frames("est", clip, "target", 2)
    other = clip.replace(skeleton=Skeleton(("b",), [-1], np.zeros((1, 3)), [[0, 0, 0, 1.0]]))
    with pytest.raises(UsdemoError, match="same joints"):
        require_same_joints("est", clip, other)


def test_check_component_and_intensity():
    from usdemo.component import EmotionComponent
    from usdemo.errors import PluginError
    from usdemo.params import check_component, check_intensity

    c = EmotionComponent(estimator="est", estimator_version="2", joints=("a",), values={"x": [1.0]})
    check_component("est", c)
    check_component("est", c, "2")
    with pytest.raises(PluginError, match=r"made by estimator 'est'; other cannot apply it \(use --estimator est\)"):
        check_component("other", c)
    with pytest.raises(PluginError, match="version '2'; this is version 1"):
        check_component("est", c, "1")
    assert check_intensity("0.5") == 0.5
    with pytest.raises(UsdemoError, match="finite"):
        check_intensity(float("inf"))
