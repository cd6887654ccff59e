"""usdemo.clip_ops: eq. (9)'s frame count; resampling slerps each output between its frames and
keeps constant joints exact."""
from __future__ import annotations

import math

import numpy as np

from usdemo import clip_ops
from usdemo import rotations as rot

from clip_support import branchy, clip_of_rotvecs
from quat_support import random_quats


def test_output_frames_is_eq9_with_intensity():
    assert clip_ops.output_frames(80, 1.5, 1.0) == 120
    assert clip_ops.output_frames(80, 1.5, 0.0) == 80
    assert clip_ops.output_frames(80, 1.5, 0.5) == round(80 * math.sqrt(1.5))


def test_retime_keeps_constant_translations_bit_for_bit():
    joints, parents, offsets = branchy()
    offsets = np.array(offsets, float) * 1.1234567
    rng = np.random.default_rng(0)
    clip = clip_of_rotvecs(joints, parents, offsets, rng.normal(scale=0.2, size=(40, len(joints), 3)),
                 root_t=np.stack([np.linspace(0, 100, 40), np.full(40, 90.0), np.zeros(40)], 1))
    out = clip_ops.retime(clip, 57)
    assert out.n_frames == 57 and out.fps == clip.fps
    assert np.array_equal(out.translations[:, 1:], np.broadcast_to(clip.translations[0, 1:], (57, 8, 3)))
    np.testing.assert_allclose(out.translations[[0, -1], 0], clip.translations[[0, -1], 0])
    assert np.all(rot.angle_between(out.rotations[[0, -1]], clip.rotations[[0, -1]]) < 1e-7)


def test_resample_rotations_slerps_each_output_between_its_frames():
    q = rot.make_continuous(random_quats(30, 4, 8))
    q[:, 2] = q[0, 2]  # a joint that never turns: copied
    pts = clip_ops.sample_points(30, 47)
    out = clip_ops.resample_rotations(q, pts, chunk=3)
    want = rot.slerp_unit(q[pts.i0], q[pts.i1], np.broadcast_to(pts.w[:, None], (47, 4)))
    np.testing.assert_allclose(out, rot.make_continuous(want), atol=1e-15)
    assert np.array_equal(out[:, 2], np.broadcast_to(q[0, 2], (47, 4)))
