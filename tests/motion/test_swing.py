"""usdemo.motion.swing: eq. (1)-(2), the joint-vector swings."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usdemo.motion import swing

from clip_support import clip_of_rotvecs


def test_features_of_a_hinge_are_the_angle_steps_about_the_hinge_axis():
    # one joint swinging about Z with angle a(f): v = R d with d = -Y, so theta = |a(f+1)-a(f)|
    a = 0.6 * np.sin(np.linspace(0, 4 * np.pi, 50))
    rv = np.zeros((50, 2, 3))
    rv[:, 1, 2] = a
    clip = clip_of_rotvecs(["root", "leg"], [-1, 0], [[0, 0, 0], [0, -40, 0]], rv)
    f = swing.features(clip)
    np.testing.assert_allclose(f.theta[:, 1], np.abs(np.diff(a)), atol=1e-12)
    ok = f.defined[:, 1]
    # axis = v_f x v_f+1 = sign(da) * Z
    assert f.axis.shape == (3, 49, 2) and f.v.shape == (3, 50, 2)  # component-major
    np.testing.assert_allclose(f.axis[:, ok, 1].T, np.sign(np.diff(a))[ok, None] * np.array([0, 0, 1.0]), atol=1e-9)
    assert not f.defined[:, 0].any() and np.all(f.axis[:, :, 0] == 0)  # the static root: masked, no NaN


def test_small_angles_keep_their_precision():
    v = np.array([[[0.0, 1.0, 0.0]], [[0.0, math.cos(1e-9), math.sin(1e-9)]]])
    theta, axis, defined = swing.features_of_vectors(v)
    assert theta[0, 0] == pytest.approx(1e-9, rel=1e-6)
    assert defined[0, 0]
    np.testing.assert_allclose(axis[0, 0], [1, 0, 0])
