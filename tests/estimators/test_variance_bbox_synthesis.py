"""usdemo.estimators.variance_bbox.synthesis: eq. (6)-(8) and the frame-by-frame rebuild."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from usdemo import clip_ops
from usdemo import rotations as rot
from usdemo.estimators.variance_bbox import axes as axes_of
from usdemo.motion import swing
from usdemo.rotations import _kernels as qk


def test_twist_half_angles_are_those_of_the_composed_twist():
    """atan2(vec(R) . d, w(R)) of R = T_f^-1 T_f+1 is the half angle of W_f = T_f^-1 S_f^-1 T_f+1
    (S_f the shortest swing from v_f to v_f+1), including zero-angle and half-turn swings."""
    from usdemo.estimators.variance_bbox import synthesis
    rng = np.random.default_rng(8)
    n, k = 400, 3
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    t = rot.make_continuous(Rotation.random(n * k, random_state=9).as_quat().reshape(n, k, 4))
    t[10:20] = t[9]  # no motion: no swing, no twist
    half_turn = Rotation.from_rotvec(np.pi * axes_of._perpendicular(d)).as_quat()
    t[31] = rot.compose_unit(t[30], half_turn)  # a half-turn swing between frames 30 and 31
    v = swing.joint_vectors(t, d)
    theta, axis, defined = swing.features_of_vectors(v)
    s_inv = rot.from_axis_angle(axis, -np.where(defined, theta, 0.0))
    w = rot.compose_unit(rot.inverse(t[:-1]), rot.compose_unit(s_inv, t[1:]))
    want = np.arctan2(np.einsum("...i,...i->...", w[..., :3], d), w[..., 3])
    tc = qk.gather(t)
    got = synthesis.twist_half_angles(tc[:, :-1], tc[:, 1:], d.T[:, None])
    np.testing.assert_allclose(got[defined], want[defined], atol=1e-9)
    np.testing.assert_allclose(got[10:19], 0.0, atol=1e-12)
    assert not defined[30].all()  # the half turn: no axis, the step is left as it is
    # where the swing is defined, W_f keeps d fixed: it is a twist
    kept = rot.rotate(w, d[None])
    np.testing.assert_allclose(kept[defined], np.broadcast_to(d, kept.shape)[defined], atol=1e-9)


def test_each_joint_is_rebuilt_alone_whatever_its_group_holds():
    """A group mixing joints whose axes are scaled (beta, gamma != 1) with joints whose are not
    gives each joint what it gets when rebuilt alone (per joint, eq. 6-8 and the rebuild)."""
    from usdemo import samples
    from usdemo.estimators.variance_bbox import synthesis
    run = samples.neutral_run()
    idx = np.arange(1, 9)
    a = np.linspace(0.8, 1.3, len(idx))
    b = np.where(idx % 2 == 0, 1.0, 1.25)  # odd joints: axes scaled; even: not
    c = np.where(idx % 2 == 0, 1.0, 0.8)
    offset = np.tile(rot.IDENTITY, (len(idx), 1))
    kw = dict(axis_min_ratio=0.1, box_trim=0.0, drift_window=0.0, n_out=run.n_frames + 7)
    together = synthesis.modified_rotations(run, idx, a, b, c, offset, **kw)
    for k, j in enumerate(idx):
        alone = synthesis.modified_rotations(run, idx[k:k + 1], a[k:k + 1], b[k:k + 1], c[k:k + 1],
                                             offset[k:k + 1], **kw)
        np.testing.assert_allclose(together[:, j], alone[:, j], atol=1e-14)
    assert not np.allclose(together[:, 1:9], clip_ops.resample_rotations(
        run.rotations, clip_ops.sample_points(run.n_frames, run.n_frames + 7))[:, 1:9], atol=1e-3)
