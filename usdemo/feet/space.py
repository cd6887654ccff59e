"""The space the feet stage works in: the clip's own (skeleton) space, measured in world metres.

Corrections are made where the clip's numbers live (joint-local rotations, the root's
translation), so positions are forward kinematics of the clip as it is, not the stage's world.
A USD asset may place its skeleton in the stage with a transform (the clip's ``placement``: a
glTF conversion stands a rig up by -90 degrees about X, or scales it; an animated one the reader
has already baked into the roots);
heights and "horizontal" must be the stage's, as the metrics see them. For a placement that is a
rotation and a uniform scale s (the usual case), the stage's up axis seen in skeleton space is
``u = M up / |M up|`` (row-vector convention, ``p_world = p M + t``) and world lengths are s
times skeleton lengths, so heights ``p . u`` and horizontal parts ``v - (v . u) u`` in skeleton
space, scaled by s, are the world's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..kinematics import forward_kinematics
from ..motion import directions


@dataclass(frozen=True)
class Space:
    """up: (3,) unit up axis in skeleton space; metres: world metres per skeleton unit."""

    up: np.ndarray
    metres: float

    def horizontal(self, v: np.ndarray) -> np.ndarray:
        """``v`` (..., 3) without its component along ``up``."""
        return v - (v @ self.up)[..., None] * self.up

    def heights(self, pos: np.ndarray) -> np.ndarray:
        """Heights (...) of positions ``pos`` (..., 3) in metres, along ``up``."""
        return pos @ self.up


def space_of(clip: Clip) -> Space:
    """The feet's :class:`Space` of ``clip`` (module docstring)."""
    up = directions.up_vector(clip)
    placement = clip.placement
    if placement is None:
        return Space(up, float(clip.meters_per_unit))
    lifted = np.asarray(placement, dtype=np.float64)[:3, :3] @ up
    scale = float(np.linalg.norm(lifted))
    if not np.isfinite(scale) or scale <= 0.0:
        return Space(up, float(clip.meters_per_unit))
    return Space(lifted / scale, float(clip.meters_per_unit) * scale)


def pose(clip: Clip, translations: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, J, 3) positions in metres of skeleton space and (F, J, 4) world rotations of
    ``clip``'s skeleton posed with ``translations`` (F, J, 3, clip units) and ``rotations``."""
    pos, wq = forward_kinematics(clip.skeleton.parents, translations, rotations, clip.scales)
    return pos * space_of(clip).metres, wq
