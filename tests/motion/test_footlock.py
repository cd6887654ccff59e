"""usdemo.motion.footlock: planted feet stay planted."""
from __future__ import annotations

import numpy as np

from usdemo import api
from usdemo.motion import footlock
from usdemo.estimators.posture_amplitude import plugin as pa
from usdemo.metrics import plausibility


def test_planted_feet_stay_planted(clips):
    b, e, t = clips
    c = api.extract(b, e, estimator=pa.NAME)
    o_off = api.apply(c, t, params={"foot_lock": "off"})
    o = api.apply(c, t)
    exact = api.apply(c, t, params={"foot_smoothing": 0.0})
    # the synthetic run skates (0.41 m/s); planted feet stay nearly put (double support averages two feet)
    assert plausibility.foot_skating(exact) < 0.25 * plausibility.foot_skating(t)
    # (<= up to rounding: on this clip smoothing moves no planted frame, so the two can tie)
    assert plausibility.foot_skating(exact) <= plausibility.foot_skating(o) + 1e-12
    assert plausibility.foot_skating(o) < plausibility.foot_skating(o_off)
    assert plausibility.foot_skating(o) <= plausibility.foot_skating(t)
    # smoothing trades a little sliding for a smoother root: less jerk than the exact lock
    assert plausibility.jerk(o) < plausibility.jerk(exact)
    # only the root's horizontal travel changes
    r = footlock.root_joint(t)
    others = np.delete(np.arange(t.n_joints), r)
    np.testing.assert_array_equal(o.translations[:, others], o_off.translations[:, others])
    np.testing.assert_allclose(o.translations[:, r, 1], o_off.translations[:, r, 1])
