"""usdemo.motion.footik: two-bone leg IK holds the planted ankles."""
from __future__ import annotations

import numpy as np

from usdemo import api
from usdemo.motion import footik
from usdemo.estimators.posture_amplitude import plugin as pa
from usdemo.metrics import plausibility

from posture_support import max_angle


def test_hold_targets_pivot_and_release():
    """A foot sliding +x at 1 cm/frame: held from landing (ankle pivot, then toe), released over 4 frames."""
    f = 12
    ankle = np.zeros((f, 3))
    ankle[:, 0] = 0.01 * np.arange(f)
    toe = ankle + [0.1, 0.0, 0.0]
    c_ankle = np.zeros(f, bool)
    c_ankle[2:6] = True
    c_toe = np.zeros(f, bool)
    c_toe[4:8] = True
    delta = footik.hold_targets(ankle, toe, c_ankle, c_toe, np.array([0.0, 1.0, 0.0]), release=4)
    held = ankle + delta
    np.testing.assert_allclose(held[2:8, 0], held[2, 0])      # frames 2-7: no horizontal motion
    np.testing.assert_allclose(delta[:2], 0.0)
    np.testing.assert_allclose(delta[8:12, 0], delta[7, 0] * np.array([4, 3, 2, 1]) / 5)
    np.testing.assert_allclose(delta[:, 1:], 0.0)


def test_leg_ik_reaches_and_keeps_bones(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    with_ik = api.apply(c, t)
    without = api.apply(c, t, params={"foot_ik": False})
    assert plausibility.foot_skating(with_ik) <= plausibility.foot_skating(without)
    assert plausibility.bone_length_deviation(with_ik, t)[0] < 1e-9
    legs = footik.legs(t)
    assert [t.joints[j] for j in legs[0]] == ["LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]
    leg_joints = {j for leg in legs for j in leg[:3]}
    others = [j for j in range(t.n_joints) if j not in leg_joints]
    np.testing.assert_array_equal(with_ik.rotations[:, others], without.rotations[:, others])
    # the feet keep their world orientation
    _, wq_a = with_ik.world()
    _, wq_b = without.world()
    ankles = [leg[2] for leg in legs]
    assert max_angle(wq_a[:, ankles], wq_b[:, ankles]) < 1e-6
