"""Style statistics of a clip, per joint: the quantities an emotion changes.

Joint vector (the paper's v, one decision made here for every metric): for joint i, the
vector from i to its "bone child" c(i), expressed in i's PARENT frame:

    v_i(t) = R_i(t) o_c / |o_c|     (R_i local rotation of i, o_c the bone offset of c; unit)

so v measures the joint's own swing, not its ancestors'. The bone offset o_c is the median over
frames of c's local translation (it equals the rest offset for BVH joints; a root's travel
does not leak into its parent's vector). The bone child is the child with the longest bone
offset (first on ties). Joints without a child of non-zero length (leaves, BVH
End Sites of length 0) have no vector: their statistics are NaN and every comparison skips them.
Twist about the bone does not move v, as in the paper.

Per-frame rotation of the joint vector (paper eq. 1, 2), frames t = 0 .. F-2:

    theta_t = atan2(|v_t x v_t+1|, v_t . v_t+1)   radians (atan2: accurate near 0)
    r_t     = (v_t x v_t+1) / |v_t x v_t+1|        unit axis

sigma (paper eq. 4):   sigma = sqrt( sum_t theta_t^2 / (F - 1) )   radians per frame;
sigma per second:      sigma * fps                                   radians per second.

Axis box (paper eq. 5): each axis r_t is folded to the hemisphere of the mean axis a (the
principal eigenvector of sum_t r_t r_t^T; r and -r are one oscillation) and written as
latitude phi = asin(r . e3) and longitude psi = atan2(r . e2, r . e1) in the frame
e1 = a, e3 = up made orthogonal to a, e2 = e3 x e1. The mean axis sits at (0, 0), away from the
poles and the longitude seam, so the widths are well conditioned. Widths are the 5-95 %
percentile ranges (robust to the noisy axes of tiny rotations); frames with theta below 5 % of
the joint's sigma are ignored (their axis is noise).

Mean posture: the chordal mean (Markley) of each joint's local rotation over the frames;
the distance between two clips' mean postures is the geodesic angle, per joint, in radians.
For the style posture (:func:`style_posture`) the pelvis's local rotation, which carries the
direction of travel, is replaced by its world rotation with each frame's facing yaw removed,
expressed in the canonical (left, up, forward) axes (:func:`usdemo.motion.heading.canonical_basis`),
and the pelvis's ancestors (static BVH roots) are left out (NaN), so that two clips walking in
different directions are not called different in style.

Trunk lean: the angle of the trunk vector (pelvis -> head landmark, world) from the up axis,
signed positive when the head is ahead of the pelvis along the facing direction:

    lean_t = atan2(trunk_t . fwd_t, trunk_t . up)     radians; reported as the mean over frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..motion import directions, heading, landmarks, swing
from ..motion.heading import heading_yaw

#: theta below this share of a joint's sigma leaves its axis out of the box
AXIS_MIN_SHARE = 0.05
#: percentile range of the box (robust min/max)
BOX_PERCENTILES = (5.0, 95.0)


def bone_offsets(clip: Clip) -> np.ndarray:
    """(J, 3) median local translation of each joint over the frames, clip units."""
    return np.median(clip.translations, axis=0)


def bone_children(clip: Clip) -> np.ndarray:
    """(J,) index of each joint's bone child (longest non-zero bone offset), -1 if none."""
    sk = clip.skeleton
    length = np.linalg.norm(bone_offsets(clip), axis=-1)
    out = np.full(sk.n_joints, -1, dtype=np.int64)
    for j, kids in enumerate(sk.children()):
        kids = [k for k in kids if length[k] * clip.meters_per_unit > 1e-4]
        if kids:
            out[j] = max(kids, key=lambda k: (length[k], -k))
    return out


def joint_vectors(clip: Clip) -> np.ndarray:
    """(F, J, 3) unit joint vectors in the parent frame; NaN for joints without one.

    ``R_i o_c / |o_c|`` (module docstring), by :func:`usdemo.motion.swing.joint_vectors`.
    """
    child = bone_children(clip)
    has = child >= 0
    v = np.full(clip.translations.shape, np.nan)
    if np.any(has):
        j = np.nonzero(has)[0]
        v[:, j] = swing.joint_vectors(clip.rotations[:, j], bone_offsets(clip)[child[j]])
    return v


def joint_rotation_features(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """theta (F-1, J) radians and unit axes r (F-1, J, 3) of paper eq. 1-2 (NaN where undefined).

    Computed by :func:`usdemo.motion.swing.features_of_vectors` (the paper's eq. 1-2, as variance-bbox measures them);
    theta is NaN for joints without a vector, r also where |v_t x v_t+1| is below
    :data:`usdemo.motion.swing.DEFINED` (theta ~ 0 or ~ pi: no axis).
    """
    theta, axis, defined = swing.features_of_vectors(joint_vectors(clip))
    return theta, np.where(defined[..., None], axis, np.nan)


def _sigma(theta: np.ndarray) -> np.ndarray:
    """(J,) RMS over frames of theta (T, J), in theta's unit; NaN where theta is."""
    return np.sqrt(np.sum(theta ** 2, axis=0) / theta.shape[0])


def sigma_per_frame(clip: Clip) -> np.ndarray:
    """(J,) the paper's sigma: RMS of theta, radians per frame (NaN for joints without a vector)."""
    if clip.n_frames < 2:
        return np.full(clip.n_joints, np.nan)
    theta, _ = joint_rotation_features(clip)
    return _sigma(theta)


def sigma_per_second(clip: Clip) -> np.ndarray:
    """(J,) sigma times fps: RMS angular speed of the joint vector, radians per second."""
    return sigma_per_frame(clip) * clip.fps


def axis_box_widths(clip: Clip) -> np.ndarray:
    """(J, 2) latitude and longitude widths of the rotation-axis distribution, radians (NaN if none)."""
    theta, r = joint_rotation_features(clip)
    return _box_widths(theta, r, directions.up_vector(clip))


def _box_widths(theta: np.ndarray, r: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(J, 2) axis-box widths from theta (T, J) radians, axes r (T, J, 3) and the (3,) up axis."""
    J = theta.shape[1]
    out = np.full((J, 2), np.nan)
    if theta.shape[0] < 2:
        return out
    sig = _sigma(np.nan_to_num(theta))
    for j in range(J):  # a loop over joints, vectorised over frames
        ok = np.isfinite(theta[:, j]) & (theta[:, j] > AXIS_MIN_SHARE * sig[j]) & np.all(np.isfinite(r[:, j]), axis=-1)
        if np.count_nonzero(ok) < 2:
            continue
        rj = r[ok, j]
        _, vecs = np.linalg.eigh(rj.T @ rj)
        a = vecs[:, -1]
        rj = rj * np.where(rj @ a < 0, -1.0, 1.0)[:, None]
        e3 = up - (up @ a) * a
        if np.linalg.norm(e3) < 1e-6:  # mean axis along up: any perpendicular serves
            e3 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        e3 /= np.linalg.norm(e3)
        e2 = np.cross(e3, a)
        lat = np.arcsin(np.clip(rj @ e3, -1.0, 1.0))
        lon = np.arctan2(rj @ e2, rj @ a)
        lo, hi = BOX_PERCENTILES
        out[j, 0] = np.subtract(*np.percentile(lat, [hi, lo]))
        out[j, 1] = np.subtract(*np.percentile(lon, [hi, lo]))
    return out


def mean_posture(clip: Clip) -> np.ndarray:
    """(J, 4) mean local rotation of each joint over the clip (x, y, z, w)."""
    return rot.mean_rotation(clip.rotations, axis=0)


def style_posture(clip: Clip) -> np.ndarray:
    """(J, 4) mean posture with the pelvis heading-free and its ancestors NaN (module docstring)."""
    b = landmarks.body(clip)
    _, wq = landmarks.world_m(clip)
    q = np.array(clip.rotations)
    # canonical (left, up, forward) coordinates, so that Y-up and Z-up clips compare
    to_canon = rot.from_matrix(heading.canonical_basis(clip))
    rel = rot.compose(to_canon, rot.compose(rot.inverse(heading_yaw(clip)), wq[:, b.pelvis]))
    q[:, b.pelvis] = rot.make_continuous(rel, axis=0)
    out = rot.mean_rotation(q, axis=0)
    anc = clip.skeleton.parents[b.pelvis]
    while anc >= 0:
        out[anc] = np.nan
        anc = clip.skeleton.parents[anc]
    return out


def posture_distance(a: Clip, b: Clip, names: list[str] | None = None) -> np.ndarray:
    """(K,) geodesic angle (radians) between the style postures of the joints both clips share (NaN: skipped)."""
    names = names or landmarks.common_joints(a, b)
    qa = style_posture(a)[landmarks.indices(a, names)]
    qb = style_posture(b)[landmarks.indices(b, names)]
    return _angle_nan(qa, qb)


def _angle_nan(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    ok = np.all(np.isfinite(qa), axis=-1) & np.all(np.isfinite(qb), axis=-1)
    out = np.full(qa.shape[:-1], np.nan)
    out[ok] = rot.angle_between(qa[ok], qb[ok])
    return out


def trunk_lean(clip: Clip) -> np.ndarray:
    """(F,) signed forward lean of the trunk per frame, radians (positive: head ahead of pelvis)."""
    pos, _ = landmarks.world_m(clip)
    b = landmarks.body(clip)
    trunk = pos[:, b.head] - pos[:, b.pelvis]
    fwd = heading.facing(clip, pos)
    up = directions.up_vector(clip)
    return np.arctan2(np.sum(trunk * fwd, axis=-1), trunk @ up)


def mean_trunk_lean(clip: Clip) -> float:
    """Mean of :func:`trunk_lean` over the frames, radians."""
    return float(np.mean(trunk_lean(clip)))


@dataclass(frozen=True)
class StyleStats:
    """The style statistics of one clip (arrays indexed like ``joints``).

    sigma_frame (J,) rad/frame; sigma_second (J,) rad/s; box (J, 2) rad (latitude, longitude
    widths); posture (J, 4) style posture (:func:`style_posture`); lean rad (mean signed trunk lean).
    """

    joints: tuple[str, ...]
    sigma_frame: np.ndarray
    sigma_second: np.ndarray
    box: np.ndarray
    posture: np.ndarray
    lean: float

    def select(self, names: list[str]) -> "StyleStats":
        idx = [self.joints.index(n) for n in names]
        return StyleStats(tuple(names), self.sigma_frame[idx], self.sigma_second[idx], self.box[idx],
                          self.posture[idx], self.lean)


def style_stats(clip: Clip) -> StyleStats:
    """All style statistics of ``clip``."""
    if clip.n_frames < 2:
        sf, box = np.full(clip.n_joints, np.nan), np.full((clip.n_joints, 2), np.nan)
    else:  # eq. 1-2 once for sigma and the box
        theta, r = joint_rotation_features(clip)
        sf, box = _sigma(theta), _box_widths(theta, r, directions.up_vector(clip))
    return StyleStats(joints=clip.joints, sigma_frame=sf, sigma_second=sf * clip.fps,
                      box=box, posture=style_posture(clip), lean=mean_trunk_lean(clip))
