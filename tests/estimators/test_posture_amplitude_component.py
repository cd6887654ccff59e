"""usdemo.estimators.posture_amplitude.component and .deviation: the change of mean posture and
the deviation-amplitude map, through the estimator."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usdemo import api
from usdemo import rotations as rot
from usdemo.clip import Clip
from usdemo.motion import deviation
from usdemo.estimators.posture_amplitude import plugin as pa
from usdemo.metrics import style

from posture_support import max_angle


#: the estimator alone: its own timing, full weights (the host's feet stage is turned off with feet="off")
PLAIN = {"timing": "none", "posture_weight": 1.0, "amplitude_weight": 1.0}


def _with_rotations(clip: Clip, q: np.ndarray) -> Clip:
    return clip.replace(rotations=rot.make_continuous(q, axis=0))


def test_same_neutral_and_emotional_gives_the_target_exactly(clips):
    b, _, t = clips
    c = api.extract(b, b, estimator=pa.NAME)
    assert c.frame_ratio == 1.0
    assert np.allclose(c.value("offset"), [0, 0, 0, 1], atol=1e-12)
    o = api.apply(c, t)
    assert o.n_frames == t.n_frames
    np.testing.assert_array_equal(o.rotations, t.rotations)
    np.testing.assert_array_equal(o.translations, t.translations)


def test_posture_offset_is_the_change_of_mean_posture(clips):
    """E = B with one joint turned by R (parent frame): P = R, and O's mean posture there is R M_T."""
    b, _, t = clips
    j = b.skeleton.index("LeftArm")
    r = rot.from_euler("XYZ", [20.0, -10.0, 5.0])
    q = np.array(b.rotations)
    q[:, j] = rot.compose_unit(r, q[:, j])
    e = _with_rotations(b, q)
    c = api.extract(b, e, estimator=pa.NAME)
    assert rot.angle_between(c.value("offset")[j], r) < 1e-6
    others = np.delete(np.arange(b.n_joints), j)
    assert max_angle(c.value("offset")[others], np.array([0, 0, 0, 1.0])) < 1e-9
    o = api.apply(c, t, feet="off", params={**PLAIN, "amplitude": "none"})
    m_t = rot.mean_rotation(t.rotations[:, j])
    assert rot.angle_between(rot.mean_rotation(o.rotations[:, j]), rot.compose_unit(r, m_t)) < 1e-6
    # the deviations about the mean are the target's own: no drift, frame by frame
    d_t = deviation.deviations(t.rotations[:, [j]], m_t[None])
    d_o = deviation.deviations(o.rotations[:, [j]], rot.compose_unit(r, m_t)[None])
    np.testing.assert_allclose(d_o, d_t, atol=1e-9)
    np.testing.assert_array_equal(o.rotations[:, others], t.rotations[:, others])


def test_posture_weight_and_intensity_scale_the_offset_angle(clips):
    b, _, t = clips
    j = b.skeleton.index("Spine1")
    r = rot.from_euler("XYZ", [24.0, 0.0, 0.0])
    q = np.array(b.rotations)
    q[:, j] = rot.compose_unit(r, q[:, j])
    c = api.extract(b, _with_rotations(b, q), estimator=pa.NAME)
    m_t = rot.mean_rotation(t.rotations[:, j])
    for weight, s in ((1.0, 0.5), (0.5, 1.0), (0.5, 2.0)):
        o = api.apply(c, t, intensity=s, feet="off", params={**PLAIN, "amplitude": "none", "posture_weight": weight})
        got = rot.angle_between(rot.mean_rotation(o.rotations[:, j]), m_t)
        assert math.degrees(got) == pytest.approx(24.0 * weight * s, abs=1e-3)


def test_amplitude_gain_along_the_principal_axis(clips):
    """E = B with one joint's deviations doubled: gain 2 along the axis it moves about, E back from B."""
    b, _, _ = clips
    j = b.skeleton.index("LeftUpLeg")
    m = rot.mean_rotation(b.rotations[:, j])
    d = deviation.deviations(b.rotations[:, [j]], m[None])[:, 0]
    q = np.array(b.rotations)
    q[:, j] = rot.compose_unit(m, rot.exp(2.0 * d))
    e = _with_rotations(b, q)
    c = api.extract(b, e, estimator=pa.NAME)
    gains = c.value("gains")[j]
    lam = np.linalg.eigvalsh(deviation.second_moment(d[:, None])[0])
    moving = np.sqrt(lam) >= pa.PARAMS["min_amplitude"].default
    np.testing.assert_allclose(gains[moving], 2.0, rtol=1e-6)
    np.testing.assert_allclose(gains[~moving], 1.0)
    o = api.apply(c, b, feet="off", params={**PLAIN, "posture": False})
    if np.all(moving):
        assert max_angle(o.rotations[:, j], e.rotations[:, j]) < 1e-6
    # the joint's swing speed doubles (the metric's sigma), the others are untouched
    ratio = style.sigma_per_second(o)[j] / style.sigma_per_second(b)[j]
    assert ratio == pytest.approx(2.0, rel=0.05)


def test_gain_is_guarded_where_the_neutral_clip_does_not_move(clips):
    b, _, _ = clips
    c_b = np.zeros((2, 3, 3))
    c_b[:, 0, 0] = 0.04                    # 0.2 rad RMS about x, nothing about y and z
    c_e = c_b.copy()
    c_e[:, 1, 1] = 0.09                    # E moves about y, which B never does
    k, g = deviation.amplitude_map(c_b, c_e, min_amplitude=0.02, max_ratio=3.0, isotropic=False)
    assert np.all(np.isfinite(k))
    np.testing.assert_allclose(np.sort(g, axis=1), [[1.0, 1.0, 1.0]] * 2)
    c_e[:, 0, 0] = 0.04 * 100.0            # a 10x amplitude is clamped to max_ratio
    _, g = deviation.amplitude_map(c_b, c_e, min_amplitude=0.02, max_ratio=3.0, isotropic=False)
    assert g.max() == pytest.approx(3.0)
