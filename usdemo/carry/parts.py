"""The parts of an emotion component that a carry layer maps, measured as vectors.

For a neutral clip B and an emotional clip E of one action (same joints), in the terms of the
relation-aware estimator's component (:mod:`usdemo.estimators.relation_aware.component`):

  offset (J, 4)    the posture offset: rotation vector of P = M_E M_B^-1 (rad, parent frame) and
                   the change of mean twist about the bone (rad); posture on the limbs, lean on
                   the trunk (``trunk`` (J,) 1 from the pelvis up to the head)
  amplitude (J, 3) log of the swing-amplitude gains in B's principal axes, smallest motion first
                   (0 = unchanged); a carry layer maps the gain along the direction B moves most
                   (J, 1): the other axes differ between actions and often hardly move
  timing ()        log of the period ratio P_E / P_B (of motion-energy durations for one-offs)

Every one of them is 0 when E = B. :func:`of_component` reads the same vectors from a
component, so what is learned and what is applied are measured the same way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..component.model import EmotionComponent

PARTS = ("posture", "lean", "amplitude", "timing")


@dataclass(frozen=True)
class Parts:
    """One (B, E) pair's parts over ``joints`` (module docstring)."""

    joints: tuple[str, ...]
    offset: np.ndarray      # (J, 4)
    amplitude: np.ndarray   # (J, 3)
    timing: float
    trunk: np.ndarray       # (J,) bool

    def vector(self, part: str) -> np.ndarray:
        """(J, k) the part's vector per joint (0 outside the part's joints); timing (1, 1)."""
        if part == "timing":
            return np.array([[self.timing]])
        if part == "amplitude":
            return self.amplitude[:, -1:]
        mask = self.trunk if part == "lean" else ~self.trunk
        return np.where(mask[:, None], self.offset, 0.0)


def of_component(component: EmotionComponent) -> Parts:
    """The parts a relation-aware component holds."""
    off = component.value("offset")
    offset = np.concatenate([rot.log(rot.normalize(off)), component.value("twist_offset")[:, None]], axis=1)
    gains = np.maximum(component.value("gains"), 1e-12)
    return Parts(joints=tuple(component.joints), offset=offset, amplitude=np.log(gains),
                 timing=float(np.log(component.frame_ratio)), trunk=component.value("trunk") > 0.5)


def measure(neutral: Clip, emotional: Clip) -> Parts:
    """The parts of (B, E) with the relation-aware estimator's default parameters.

    The profile terms (shape) are measured but not mapped: across actions the phase of one
    action says nothing about another's."""
    from ..emotion_transfer import extract
    return of_component(extract(neutral, emotional, estimator="relation-aware"))
