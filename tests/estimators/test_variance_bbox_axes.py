"""usdemo.estimators.variance_bbox.axes: the swing axes' latitude/longitude (section 2.3)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usdemo.estimators.variance_bbox import axes as axes_of
from usdemo.rotations import _kernels as qk


def test_folding_puts_a_back_and_forth_swing_in_one_hemisphere():
    axes = np.array([[[0, 0, 1.0]], [[0, 0, -1.0]], [[0.1, 0, 0.995]], [[-0.1, 0, -0.995]]])
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    v = np.tile(np.array([[0.0, 1.0, 0.0]]), (5, 1, 1))
    axes, v = qk.gather(axes), qk.gather(v)  # (3, frames, joints)
    frames = axes_of.axis_frames(v, axes, np.ones((4, 1), bool))
    np.testing.assert_allclose(frames[0, 2], [0, 1, 0])  # pole = the bone
    sign, lat, lon = axes_of.lat_lon(axes, frames)
    assert set(sign[:, 0].tolist()) == {1.0, -1.0}
    assert np.all(np.abs(lon) <= np.pi / 2 + 1e-12)
    # an axis and its negative get the same coordinates once folded
    assert lon[0, 0] == pytest.approx(lon[1, 0]) and lon[2, 0] == pytest.approx(lon[3, 0])
    back = axes_of.from_lat_lon(lat, lon, frames)
    np.testing.assert_allclose(back, sign * axes, atol=1e-12)


def test_axis_frames_stay_precise_when_the_axes_hug_the_pole():
    """Axes within 1e-8 rad of the pole, spread mostly along one direction: e1 is that direction
    (the axes are projected before they are summed; summing first left rounding noise)."""
    from usdemo.estimators.variance_bbox import axes
    rng = np.random.default_rng(0)
    f = 2000
    turn = Rotation.from_euler("xyz", [0.7, 0.4, 1.1]).as_matrix()
    ax = np.zeros((f - 1, 1, 3))
    ax[..., 2] = 1.0
    ax[..., 0] = 1e-8 * (1 + 0.1 * rng.normal(size=(f - 1, 1)))
    ax[..., 1] = 3e-9 * rng.normal(size=(f - 1, 1))
    ax /= np.linalg.norm(ax, axis=-1, keepdims=True)
    v = np.zeros((f, 1, 3))
    v[..., 2] = 1.0
    frames = axes.axis_frames(qk.gather(v @ turn.T), qk.gather(ax @ turn.T), np.ones((f - 1, 1), bool))
    assert abs((frames[0, 0] @ turn)[0]) > 0.999
