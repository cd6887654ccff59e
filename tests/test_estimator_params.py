"""Shared estimator parameter tables: layering, coercion of CLI strings, refusals."""
from __future__ import annotations

import numpy as np
import pytest

from usdemo import Clip, Skeleton, UsdemoError
from usdemo.estimator_params import Param, require_frames, require_same_joints, resolve_params

TABLE = {
    "mode": Param("a", "", choices=("a", "b")),
    "flag": Param(True, ""),
    "ratio": Param(0.5, "", minimum=0.0, maximum=1.0),
    "speed": Param(1.0, "", minimum=0.0, above=True),
}


def test_layers_override_in_order_and_strings_are_coerced():
    got = resolve_params("est", TABLE, {"ratio": 0.2, "mode": "b"}, {"ratio": "0.75", "flag": "off"})
    assert got == {"mode": "b", "flag": False, "ratio": 0.75, "speed": 1.0}


@pytest.mark.parametrize("layer, message", [
    ({"nope": 1}, r"estimator 'est' has no parameter 'nope' \(known: mode, flag, ratio, speed\)"),
    ({"mode": "c"}, "expected one of a, b"),
    ({"flag": "maybe"}, "expected true or false"),
    ({"ratio": "x"}, "expected a number$"),
    ({"ratio": 1.0}, r"expected a number in \[0, 1\)"),
    ({"speed": 0}, "expected a number > 0"),
    ({"speed": float("nan")}, "expected a number > 0"),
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
