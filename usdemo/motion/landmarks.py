"""Body landmarks of a clip (pelvis, legs, feet, head), world positions in metres, joint matching.

Conventions (the metrics and the estimators that use landmarks follow them):
- Positions are in metres: clip positions times ``clip.meters_per_unit``.
- "Height" is the coordinate along the clip's ``up_axis`` (Y or Z); the ground is the plane
  height 0 unless a metric is given another ground height.
- Joints are matched between clips by name (:func:`common_joints`); a metric on two clips uses
  only the joints both have, so skeletons may differ in bone lengths and in extra joints.
- Landmarks (pelvis, legs, feet, head, left/right) are found by name first (``Left``/``_L``/
  ``L`` prefixes, ``foot``/``ankle``/``toe``, ``head``/``neck``) and by structure otherwise
  (the pelvis is the first joint with two or more children; legs are its child subtrees that
  sit lowest on average over the clip).
"""
from __future__ import annotations

import re
import weakref
from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..errors import UsdemoError
from .directions import up_vector


def side_of(name: str) -> str | None:
    """``"L"``, ``"R"`` or None for a joint name (``UpperLeg_L``, ``LeftFoot``, ``LHipJoint``)."""
    # the single-letter prefix form must be followed by an upper-case letter (LHipJoint, not LowerBack)
    left = re.search(r"left", name, re.IGNORECASE) or re.match(r"^L(?=[A-Z_.\d])", name) \
        or re.search(r"[_.\-][lL]$|^[lL][_.\-]|[_.\-][lL][_.\-]", name)
    right = re.search(r"right", name, re.IGNORECASE) or re.match(r"^R(?=[A-Z_.\d])", name) \
        or re.search(r"[_.\-][rR]$|^[rR][_.\-]|[_.\-][rR][_.\-]", name)
    if left and not right:
        return "L"
    if right and not left:
        return "R"
    return None


def up_index(clip: Clip) -> int:
    """Index of the up coordinate: 1 for Y up, 2 for Z up."""
    return 1 if clip.up_axis == "Y" else 2


class _PerClip:
    """A cache keyed by clip object that forgets a clip when it is garbage collected.

    Clips are immutable and hash by identity, so a value computed from a clip stays valid for
    the clip's lifetime; weak keys keep the cache from holding clips alive.
    """

    def __init__(self, fn):
        self.fn = fn
        self.values: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def __call__(self, clip: Clip):
        try:
            return self.values[clip]
        except KeyError:
            value = self.values[clip] = self.fn(clip)
            return value

    def cache_clear(self) -> None:
        self.values.clear()


def world_m(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions in metres (F, J, 3) and world rotations (F, J, 4), read-only.

    Cached per clip object (clips are immutable), so the metrics of one clip run forward
    kinematics once.
    """
    return _world_cached(clip)


@_PerClip
def _world_cached(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    # placed in the stage's world: a USD asset may stand its skeleton up (glTF conversions turn
    # a Z-forward rig by -90 degrees about X) or scale it; metrics must see what the stage shows
    pos, q = clip.placed_world()
    pos = pos * clip.meters_per_unit
    pos.setflags(write=False)
    q.setflags(write=False)
    return pos, q


def common_joints(a: Clip, b: Clip) -> list[str]:
    """Names present in both clips, in ``a``'s order; a UsdemoError if there are none."""
    names_b = set(b.joints)
    out = [n for n in a.joints if n in names_b]
    if not out:
        raise UsdemoError(f"the clips share no joint names ({', '.join(a.joints[:4])}, ... against "
                          f"{', '.join(b.joints[:4])}, ...); pass a joint map")
    return out


def indices(clip: Clip, names: list[str]) -> np.ndarray:
    """(K,) indices of ``names`` in ``clip``."""
    lookup = {n: i for i, n in enumerate(clip.joints)}
    return np.array([lookup[n] for n in names], dtype=np.int64)


def _subtree(children: list[list[int]], j: int) -> list[int]:
    out, stack = [], [j]
    while stack:
        k = stack.pop()
        out.append(k)
        stack.extend(children[k])
    return sorted(out)


@dataclass(frozen=True)
class Body:
    """Landmark joint indices of a clip.

    pelvis: the joint the legs and the trunk branch from.
    head: top of the trunk (a joint named head, else neck, else the highest non-leg joint).
    hip_l, hip_r: the first joint of each leg that is away from the pelvis (for the facing).
    feet: ground-contact joints (ankle and toe of each leg; the two lowest of each leg chain).
    legs: for each leg, the joint indices of its subtree.
    sided: whether left and right were told apart by name; if not, hip_l/hip_r are chosen so
      that the facing agrees with the direction of travel (arbitrary for a clip in place).
    """

    pelvis: int
    head: int
    hip_l: int
    hip_r: int
    feet: tuple[int, ...]
    legs: tuple[tuple[int, ...], ...]
    sided: bool


def body(clip: Clip) -> Body:
    """The landmarks of ``clip`` (cached per clip object)."""
    return _body_cached(clip)


@_PerClip
def _body_cached(clip: Clip) -> Body:
    return _find_body(clip)


def _find_body(clip: Clip) -> Body:
    sk = clip.skeleton
    children = sk.children()
    pos, _ = world_m(clip)
    mean_h = pos[..., up_index(clip)].mean(axis=0)  # (J,) metres
    pelvis = next((j for j in range(sk.n_joints) if len(children[j]) >= 2), None)
    if pelvis is None:
        raise UsdemoError("cannot find a pelvis: no joint has two or more children (a biped is needed)")
    subs = [_subtree(children, c) for c in children[pelvis]]
    if len(subs) < 2:
        raise UsdemoError("cannot find the legs: the pelvis has fewer than two child chains")
    low = [float(np.min(mean_h[s])) for s in subs]
    order = np.argsort(low)
    legs = [subs[int(order[0])], subs[int(order[1])]]
    rest = [j for s in subs if s not in legs for j in s]
    names = sk.joints
    head = None
    for pat in ("head", "neck"):
        cand = [j for j in rest if pat in names[j].lower()]
        if cand:
            head = cand[0]
            break
    if head is None:
        head = max(rest, key=lambda j: mean_h[j]) if rest else pelvis
    # the first joint down each leg that is measurably away from the pelvis
    dist = np.linalg.norm(pos - pos[:, pelvis:pelvis + 1], axis=-1).mean(axis=0)

    def hip_of(leg: list[int]) -> int:
        return next((j for j in leg if dist[j] > 0.02), leg[0])

    h0, h1 = hip_of(legs[0]), hip_of(legs[1])
    sides = [side_of(names[h0]) or _leg_side(names, legs[0]), side_of(names[h1]) or _leg_side(names, legs[1])]
    sided = set(sides) == {"L", "R"}
    if sided and sides[0] == "R":
        h0, h1 = h1, h0
        legs = [legs[1], legs[0]]
    elif not sided and _faces_backwards(clip, pos, pelvis, h0, h1):
        # no side names: take the facing that agrees with the direction of travel
        h0, h1 = h1, h0
        legs = [legs[1], legs[0]]
    feet: list[int] = []
    for leg in legs:
        # the two lowest joints of the leg on average: ankle and toe (ignoring zero-length end joints
        # that sit on top of their parent)
        cand = [j for j in leg if not _zero_bone(clip, j)]
        cand = sorted(cand or leg, key=lambda j: mean_h[j])[:2]
        feet.extend(sorted(cand))
    return Body(pelvis=int(pelvis), head=int(head), hip_l=int(h0), hip_r=int(h1),
                feet=tuple(int(f) for f in feet), legs=tuple(tuple(int(j) for j in leg) for leg in legs),
                sided=sided)


def _faces_backwards(clip: Clip, pos: np.ndarray, pelvis: int, h0: int, h1: int) -> bool:
    """Whether cross(x_h0 - x_h1, up) points against the pelvis's net horizontal travel (> 0.2 m)."""
    up = up_vector(clip)
    travel = pos[-1, pelvis] - pos[0, pelvis]
    travel = travel - (travel @ up) * up
    if np.linalg.norm(travel) < 0.2:
        return False
    fwd = np.cross(pos[:, h0] - pos[:, h1], up).sum(axis=0)
    return bool(fwd @ travel < 0)


def _leg_side(names: tuple[str, ...], leg: list[int]) -> str | None:
    sides = {side_of(names[j]) for j in leg} - {None}
    return sides.pop() if len(sides) == 1 else None


def _zero_bone(clip: Clip, j: int) -> bool:
    """Whether joint j sits on its parent (a zero-length bone, e.g. a BVH End Site)."""
    if clip.skeleton.parents[j] < 0:
        return False
    length = np.linalg.norm(clip.translations[:, j], axis=-1).max() * clip.meters_per_unit
    return bool(length < 1e-4)
