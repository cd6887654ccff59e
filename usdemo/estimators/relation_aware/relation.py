"""How related the neutral clip B's action is to the target T's, measured from the clips alone.

The measure is the style distance d(B, T) of :mod:`usdemo.metrics.distance` (per-joint RMS
swing speed, rotation-axis box, mean posture, trunk lean; 1 = a clearly visible difference),
turned into a relation in [0, 1]:

    relation = 1 / (1 + (d / d_half)^4)

Two takes of one action differ by d = 0.1-0.35 on the Bandai captures (relation near 1); a walk
and a run, or a walk and a wave, by d = 1.6-2.0 (relation near 0); a walk and a walk turning
left by 0.25-0.3. The fourth power keeps the relation flat near both ends, so take-to-take noise
does not move the weights, and ``d_half`` (where it is 0.5) sits between the two. B's statistics
are stored in the component (they are what the target is compared with) so that ``apply`` needs
no clip but the target.

Labels, for messages only: "same action" (relation >= 0.9), "related action" (>= 0.5),
"loosely related" (>= 0.1), "other action".
"""
from __future__ import annotations

import numpy as np

from ...clip import Clip
from ...metrics.distance import stats_distance
from ...metrics.style import StyleStats, style_stats

#: component value names of B's statistics
VALUES = ("relation_sigma", "relation_box", "relation_posture")
LABELS = ((0.9, "same action"), (0.5, "related action"), (0.1, "loosely related"))


def signature(clip: Clip) -> tuple[dict[str, np.ndarray], float]:
    """B's statistics as component values (J, ...) with no NaN (missing = -1 or a zero
    quaternion), and its mean trunk lean (rad)."""
    s = style_stats(clip)
    return ({"relation_sigma": np.nan_to_num(s.sigma_second, nan=-1.0),
             "relation_box": np.nan_to_num(s.box, nan=-1.0),
             "relation_posture": np.nan_to_num(s.posture, nan=0.0)}, float(s.lean))


def stats_of(joints: tuple[str, ...], values: dict[str, np.ndarray], lean: float) -> StyleStats:
    """The :class:`StyleStats` stored by :func:`signature` (missing entries NaN again)."""
    sig = np.where(values["relation_sigma"] < 0, np.nan, values["relation_sigma"])
    box = np.where(values["relation_box"] < 0, np.nan, values["relation_box"])
    post = np.array(values["relation_posture"], dtype=np.float64)
    post[np.linalg.norm(post, axis=-1) < 0.5] = np.nan
    return StyleStats(joints=tuple(joints), sigma_frame=sig, sigma_second=sig, box=box, posture=post,
                      lean=float(lean))


def relation_of(distance: float, d_half: float) -> float:
    """relation in [0, 1] from the style distance (module docstring)."""
    if not np.isfinite(distance):
        return 0.0
    return float(1.0 / (1.0 + (max(distance, 0.0) / d_half) ** 4))


def measure(neutral: StyleStats, target: Clip, d_half: float) -> tuple[float, float]:
    """(relation, d(B, T)) of the stored neutral statistics against the target clip."""
    d = stats_distance(neutral, style_stats(target)).d
    return relation_of(d, d_half), float(d)


def label(relation: float) -> str:
    """A word for the relation, for messages."""
    return next((name for lo, name in LABELS if relation >= lo), "other action")
