"""Foot contacts: when a foot joint is planted on the ground.

A foot joint is in contact at frame t when it is within ``contact_height`` of its own lowest
level in the clip (its 5th height percentile: the ankle of a flat foot sits above the ground,
the toe barely), ``h_t - P5(h) < contact_height``. The foot joints are the ankle and toe of
each leg (:class:`usdemo.motion.landmarks.Body`); heights are metres along the up axis.

Skating (:func:`skating`): for each foot joint the median horizontal speed over the pairs of
frames where it is in contact at both, averaged over the joints that have any (m/s; 0 when
none has). The metric (:func:`usdemo.metrics.plausibility.foot_skating`) and the feet stage
(:mod:`usdemo.feet`, which stops once O skates no more than T) use this one definition.
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from .landmarks import body, up_index, world_m

#: metres above a foot's own 5th height percentile within which it counts as planted
CONTACT_HEIGHT = 0.03


def contacts_of_heights(h: np.ndarray, contact_height: float = CONTACT_HEIGHT) -> np.ndarray:
    """(F, K) bool contacts of foot heights ``h`` (F, K), metres."""
    return (h - np.percentile(h, 5, axis=0)) < contact_height


def foot_contacts(clip: Clip, contact_height: float = CONTACT_HEIGHT) -> np.ndarray:
    """(F, K) bool contact of each foot joint (order of ``body(clip).feet``)."""
    pos, _ = world_m(clip)
    return contacts_of_heights(pos[:, list(body(clip).feet), up_index(clip)], contact_height)


def skating(pos: np.ndarray, up: np.ndarray, fps: float, contact_height: float = CONTACT_HEIGHT) -> float:
    """Skating (m/s, module docstring) of foot joints at positions ``pos`` (F, K, 3), metres,
    with unit up axis ``up`` (3,), at ``fps`` frames per second."""
    if len(pos) < 2:
        return 0.0
    both = contacts_of_heights(pos @ up, contact_height)
    both = both[1:] & both[:-1]
    v = np.diff(pos, axis=0)
    speed = np.linalg.norm(v - (v @ up)[..., None] * up, axis=-1) * fps
    per_joint = [np.median(speed[both[:, k], k]) for k in range(pos.shape[1]) if np.any(both[:, k])]
    return float(np.mean(per_joint)) if per_joint else 0.0
