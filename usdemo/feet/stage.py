"""The feet stage: an estimator's output O given feet that do not slide, for any estimator.

    plant(target, output, mode) -> Clip

1. T is brought onto O's frames (resampled, :func:`usdemo.clip_ops.retime`, when the estimator
   retimed it), so every comparison is frame for frame.
2. Nothing to do (O returned itself): ``mode`` is ``"off"``; O's rotations and translations
   equal T's to rounding (:func:`unchanged`: the estimator changed nothing, e.g. E = B);
   the skeleton has no pelvis with two legs (a chain, a prop: no feet to plant).
3. The root's horizontal path is corrected so that planted feet do not slide (:mod:`.lock`;
   ``planted``: feet O puts down stay put; ``target``: feet move as T's do while T plants
   them), then two-bone leg IK holds each planted ankle and toe (:mod:`.ik`, ``ik``), pass
   after pass (at most :data:`IK_PASSES`) until O skates no more than T
   (:data:`IK_UNTIL`; the evaluation's measure, :func:`usdemo.motion.contacts.skating`).

Only the root's translation and the legs' hip, knee and ankle rotations change: every bone
keeps its length exactly, every other joint keeps O's rotation bit for bit, heights are O's.
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from ..clip_ops import retime
from ..errors import UsdemoError
from ..motion import landmarks
from ..motion.contacts import skating
from .ik import hold_feet
from .lock import MODES, lock_root
from .space import pose, space_of

#: the modes of :func:`plant`: ``"off"`` and those of :data:`usdemo.feet.lock.MODES`
PLANT_MODES = (*MODES, "off")
#: frames^2: weight of the root correction's smoothness against its contacts
SMOOTHING = 0.5
#: metres: one pass of the leg IK moves an ankle (or a toe) at most this far
IK_MAX = 0.05
#: radians and metres: an output this close to the target is the target (nothing to plant)
SAME_ANGLE = 1e-6
SAME_METRES = 1e-9
#: passes of the leg IK: each one plants the contacts the previous one left (turning a foot
#: moves its toe's height, so the contacts change a little each time)
IK_PASSES = 6
#: the IK stops once O skates no more than this times T does: every pass re-poses the legs a
#: little (their swing axes and mean posture are terms of the style distance), so the stage
#: does what the feet need and no more
IK_UNTIL = 1.0


def on_frames_of(target: Clip, output: Clip) -> Clip:
    """``target`` on ``output``'s frames: itself when the counts agree, else resampled over the
    same first-to-last span (how estimators retime a target)."""
    return retime(target, output.n_frames)


def unchanged(target: Clip, output: Clip) -> bool:
    """Whether ``output`` poses ``target``'s frames as ``target`` does: the same frame count,
    every rotation within :data:`SAME_ANGLE` of T's (q and -q alike: an estimator that rebuilds
    rotations through logs and exponentials returns T to rounding, not bit for bit) and every
    translation within :data:`SAME_METRES`."""
    if target.n_frames != output.n_frames:
        return False
    if np.array_equal(target.rotations, output.rotations) and np.array_equal(target.translations,
                                                                             output.translations):
        return True
    dot = np.abs(np.einsum("fjc,fjc->fj", target.rotations, output.rotations))
    if np.any(dot < np.cos(SAME_ANGLE / 2)):
        return False
    moved = np.abs(output.translations - target.translations).max(initial=0.0) * target.meters_per_unit
    return bool(moved <= SAME_METRES)


def foot_skating(clip: Clip, translations: np.ndarray, rotations: np.ndarray) -> float:
    """The evaluation's foot skating (m/s, :func:`usdemo.motion.contacts.skating`) of ``clip``'s
    skeleton posed with ``translations`` and ``rotations``, in the stage's world."""
    pos, _ = pose(clip, translations, rotations)
    return skating(pos[:, list(landmarks.body(clip).feet)], space_of(clip).up, clip.fps)


def has_feet(clip: Clip) -> bool:
    """Whether ``clip``'s skeleton has a pelvis with two legs (:func:`usdemo.motion.landmarks.body`)."""
    try:
        landmarks.body(clip)
    except UsdemoError:
        return False
    return True


def plant(target: Clip, output: Clip, mode: str = "planted", *, smoothing: float = SMOOTHING,
          ik: bool = True, ik_max: float | None = IK_MAX, ik_passes: int = IK_PASSES,
          roll: bool = True, ik_until: float = IK_UNTIL) -> Clip:
    """``output`` (O, an estimator's result for ``target`` T) with feet that do not slide.

    mode: ``"planted"`` (feet O puts down stay put), ``"target"`` (feet move as T's while T
    plants them) or ``"off"``; smoothing: frames^2, how smoothly the root's correction turns
    over between contacts (0: exact at contacts, linear between); ik: run the leg IK after the
    root correction; ik_max: metres, the farthest one IK pass moves an ankle or a toe (None:
    uncapped); ik_passes: the most IK passes; roll: hold the toe too, turning the foot about
    the ankle (False: the foot moves whole with its pivot, the toe while it is down); ik_until:
    no further pass once O skates at most ``ik_until`` times T's skating (0: every pass).
    O and T must have the same joints; O's frame count may differ from T's (a retimed output).
    Returns ``output`` itself when there is nothing to do (module docstring), else a new Clip.
    """
    if mode not in PLANT_MODES:
        raise UsdemoError(f"feet mode {mode!r}: expected one of {', '.join(PLANT_MODES)}")
    if output.joints != target.joints:
        raise UsdemoError("the feet stage needs the output and the target on one skeleton (the same joints)")
    if mode == "off":
        return output
    t = on_frames_of(target, output)
    if unchanged(t, output) or not has_feet(t) or output.n_frames < 2:
        return output
    translations = lock_root(t, output, mode, smoothing)
    rotations = output.rotations
    if ik:
        goal = ik_until * foot_skating(target, target.translations, target.rotations)
        for _ in range(ik_passes):
            if foot_skating(t, translations, rotations) <= goal:
                break
            rotations = hold_feet(t, translations, rotations, max_shift=ik_max, roll=roll)
    return output.replace(translations=translations, rotations=rotations)
