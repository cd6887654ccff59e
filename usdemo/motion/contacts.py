"""Foot contacts: when a foot joint is planted on the ground.

A foot joint is in contact at frame t when it is within ``contact_height`` of its own lowest
level in the clip (its 5th height percentile: the ankle of a flat foot sits above the ground,
the toe barely), ``h_t - P5(h) < contact_height``. The foot joints are the ankle and toe of
each leg (:class:`usdemo.motion.landmarks.Body`); heights are metres along the up axis.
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
