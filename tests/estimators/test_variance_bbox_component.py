"""usdemo.estimators.variance_bbox.component: eq. (3)-(5), their guards, the posture offsets."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usdemo import rotations as rot
from usdemo.estimators.variance_bbox import component
from usdemo.rotations import _kernels as qk

from clip_support import clip_of_rotvecs


def test_guarded_ratio_floors_clamps_and_reports():
    fb: list = []
    r = component.guarded_ratio(np.array([2.0, 0.0, 1.0, 100.0]), np.array([1.0, 0.0, 0.001, 1.0]),
                                0.01, 4.0, ("a", "b", "c", "d"), "alpha", "speed", fb)
    assert r[0] == 2.0 and r[1] == 1.0 and r[3] == 4.0
    assert r[2] == 4.0  # 1 / floor 0.01 = 100, clamped
    assert [f["joint"] for f in fb] == ["b", "c", "c", "d"]
    assert all(set(f) == {"joint", "quantity", "reason"} for f in fb)


def test_remove_heading_keeps_only_the_tilt():
    yaw = Rotation.from_euler("y", 70, degrees=True)
    tilt = Rotation.from_euler("x", 15, degrees=True)
    q = (tilt * yaw).as_quat()
    out = component.remove_heading(q[None], np.array([[0, 1.0, 0]]))
    assert rot.angle_between(out[0], tilt.as_quat()) < 1e-9


@pytest.mark.parametrize("block", [3, 7, 2048])
def test_box_only_measure_equals_the_full_one(monkeypatch, block):
    """The box over sin(lat)/tan(lon) (estimate) is the box over lat/lon (apply), and blocks of
    frames of any size give the same features."""
    rng = np.random.default_rng(2)
    f, j = 120, 4
    rv = np.cumsum(rng.normal(scale=0.05, size=(f, j, 3)), axis=0)
    rv[:, 3] = 0.0  # a joint that never moves: no box
    clip = clip_of_rotvecs(["a", "b", "c", "d"], [-1, 0, 1, 2], [[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]], rv)
    full = component.measure(clip, axis_min_ratio=0.1, box_trim=0.0)
    monkeypatch.setattr(qk, "BLOCK", block)
    monkeypatch.setattr(qk.blocks, "__defaults__", (block,))
    box_only = component.measure(clip, axis_min_ratio=0.1, box_trim=0.0, coordinates=False)
    assert box_only.lat is None and box_only.sign is None
    np.testing.assert_allclose(box_only.box, full.box, atol=1e-12)
    np.testing.assert_array_equal(box_only.count, full.count)
    assert full.count[3] == 0 and np.all(full.box[3] == 0)
    again = component.measure(clip, axis_min_ratio=0.1, box_trim=0.0)
    np.testing.assert_allclose(again.lat, full.lat, atol=1e-14)
    np.testing.assert_allclose(again.feats.axis, full.feats.axis, atol=1e-14)
