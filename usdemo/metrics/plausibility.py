"""Physical plausibility of a clip: foot skating, ground penetration, bone lengths, jerk.

All in metres and seconds (positions times ``meters_per_unit``; derivatives times fps).
Height h is the coordinate along the clip's up axis; the ground is the plane h = ``ground``
(0 by default, the USD convention of a character standing on the origin plane).

Foot skating. The foot joints are the ankle and toe of each leg (:class:`usdemo.motion.landmarks.Body`).
A foot joint is in contact (:func:`usdemo.motion.contacts.foot_contacts`) at frame t when it is
within ``contact_height`` of its own lowest level in the clip (its 5th height percentile: the ankle of a flat foot sits above the ground, the
toe barely):

    contact_t = h_t - P5(h) < contact_height            (default 0.03 m)

Its horizontal speed between frames t and t+1 is |Δp_horizontal| * fps (m/s); a pair of frames
counts when the joint is in contact at both. Skating = for each foot joint the MEDIAN of that
speed over its counted pairs, averaged over the foot joints that have any (0 when none has).
The median keeps the few landing and take-off frames, where a foot within 3 cm of the ground is
still decelerating, from dominating; a foot sliding for most of its contact still shows. A
planted foot gives 0; a foot sliding at v m/s gives v.

Ground penetration (per frame, the lowest foot joint): depth_t = max(0, ground - min_foot h_t);
reported as the mean and the maximum over frames, metres. Its opposite, floating: the median
over frames of min_foot h_t - ground (metres; a few centimetres for a capture).

Bone length (per joint j with parent p, world): L_j,t = |x_j,t - x_p,t|, for every joint below
the pelvis (the pelvis's own "bone" to a static root is the travel). The deviation of a clip
from reference lengths L*_j (its own medians, or another clip's, matched by name):

    bone_dev = mean_j,t |L_j,t - L*_j|          metres;  relative: the same over L*_j > 1 cm, / L*_j

Jerk: the third finite difference of world positions, |Δ³x| * fps³, mean over joints and frames
(m/s³). Mocap noise dominates it; compare clips with the same frame rate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..motion import directions, landmarks
from ..motion.contacts import CONTACT_HEIGHT, skating


def foot_skating(clip: Clip, contact_height: float = CONTACT_HEIGHT) -> float:
    """Median horizontal speed (m/s) of foot joints while in contact, averaged over them (module docstring)."""
    if clip.n_frames < 2:
        return 0.0
    pos, _ = landmarks.world_m(clip)
    return skating(pos[:, list(landmarks.body(clip).feet)], directions.up_vector(clip), clip.fps, contact_height)


def ground_penetration(clip: Clip, ground: float = 0.0) -> tuple[float, float]:
    """(mean, max) depth in metres of the lowest foot joint below the ground plane h = ground."""
    pos, _ = landmarks.world_m(clip)
    h = pos[:, list(landmarks.body(clip).feet), landmarks.up_index(clip)].min(axis=1)
    depth = np.maximum(0.0, ground - h)
    return float(depth.mean()), float(depth.max())


def lowest_foot_height(clip: Clip, ground: float = 0.0) -> float:
    """Median over frames of the lowest foot joint's height above the ground, metres.

    A captured walk keeps a foot near the ground at almost every frame (Bandai: about 0.02-0.05 m,
    the toe joint's height); a much larger value means the figure floats.
    """
    pos, _ = landmarks.world_m(clip)
    h = pos[:, list(landmarks.body(clip).feet), landmarks.up_index(clip)].min(axis=1)
    return float(np.median(h - ground))


def bone_lengths(clip: Clip) -> np.ndarray:
    """(F, J) world distance of each joint to its parent, metres (0 for roots)."""
    pos, _ = landmarks.world_m(clip)
    par = clip.skeleton.parents
    out = np.zeros(pos.shape[:2])
    has = par >= 0
    out[:, has] = np.linalg.norm(pos[:, has] - pos[:, par[has]], axis=-1)
    return out


def _pelvis_and_above(clip: Clip) -> set[str]:
    """Names of the pelvis and its ancestors: their "bones" are travel, not limbs."""
    j = landmarks.body(clip).pelvis
    out = set()
    while j >= 0:
        out.add(clip.joints[j])
        j = int(clip.skeleton.parents[j])
    return out


def bone_length_deviation(clip: Clip, reference: Clip | None = None) -> tuple[float, float]:
    """(metres, relative) mean |L - L*| over bones and frames; L* from ``reference`` (by name) or own medians."""
    names = clip.joints if reference is None else landmarks.common_joints(clip, reference)
    lengths = bone_lengths(clip)[:, landmarks.indices(clip, names)]
    if reference is None:
        ref = np.median(lengths, axis=0)
    else:
        ref = np.median(bone_lengths(reference), axis=0)[landmarks.indices(reference, names)]
    # bones from the pelvis up (a static BVH root to the travelling pelvis) are not body parts
    top = _pelvis_and_above(clip)
    keep = np.array([n not in top for n in names], dtype=bool)
    lengths, ref = lengths[:, keep], ref[keep]
    if lengths.size == 0:
        return 0.0, 0.0
    dev = np.abs(lengths - ref)
    long_ = ref > 0.01
    rel = float((dev[:, long_] / ref[long_]).mean()) if np.any(long_) else 0.0
    return float(dev.mean()), rel


def jerk(clip: Clip) -> float:
    """Mean magnitude of the third time derivative of world joint positions, m/s³ (0 if < 4 frames)."""
    if clip.n_frames < 4:
        return 0.0
    pos, _ = landmarks.world_m(clip)
    return float(np.linalg.norm(np.diff(pos, n=3, axis=0), axis=-1).mean() * clip.fps ** 3)


@dataclass(frozen=True)
class Plausibility:
    """skating m/s; penetration_mean, penetration_max, lowest_foot m; bone_dev m, bone_dev_rel; jerk m/s³."""

    skating: float
    penetration_mean: float
    penetration_max: float
    lowest_foot: float
    bone_dev: float
    bone_dev_rel: float
    jerk: float


def measure(clip: Clip, reference: Clip | None = None, ground: float = 0.0) -> Plausibility:
    """All plausibility measures; bone lengths against ``reference`` (e.g. the target T) when given."""
    pm, px = ground_penetration(clip, ground)
    bd, br = bone_length_deviation(clip, reference)
    return Plausibility(skating=foot_skating(clip), penetration_mean=pm, penetration_max=px,
                        lowest_foot=lowest_foot_height(clip, ground), bone_dev=bd, bone_dev_rel=br,
                        jerk=jerk(clip))
