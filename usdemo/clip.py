"""The common clip model every reader produces and every estimator and writer consumes.

Conventions, stated once for the whole package:
- Joints are in ancestral order: ``parents[j] < j``; a root has parent ``-1``.
- Lengths are in the clip's own unit; ``meters_per_unit`` says what that unit is
  (0.01 for centimetres). ``up_axis`` is ``"Y"`` or ``"Z"``.
- Rotations are unit quaternions ``(x, y, z, w)`` (see :mod:`usdemo.rotations`), continuous
  over frames (consecutive quaternions of a joint have a non-negative dot product).
- Transforms are joint-local: a joint's world transform is its parent's world transform
  times ``T(translation) R(rotation) S(scale)``; a point p of the joint's space maps to
  ``parent_world(t + R (s * p))``.
- ``fps`` is frames per second. Frame ``f`` is at time code ``start_time_code + f *
  time_codes_per_second / fps`` (one time code per frame unless the source's timeline says
  otherwise), i.e. at ``start_time_code / time_codes_per_second + f / fps`` seconds.
- Placement: joint transforms are in the skeleton's space; ``placement`` (a 4x4 row-vector
  matrix, USD's convention ``p_world = p M[:3, :3] + M[3, :3]``) puts that space in the
  stage's world (a UsdSkel Skeleton's local-to-world transform), ``None`` for the identity.
No Euler angles live here: they never leave the BVH reader.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import UsdemoError

UP_AXES = ("Y", "Z")


def _frozen_array(a: Any, dtype: Any, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    if (isinstance(a, np.ndarray) and a.dtype == dtype and a.flags.owndata
            and not a.flags.writeable):
        arr = a  # already frozen (read-only, owns its data): share it, e.g. across Clip.replace
    else:
        arr = np.array(a, dtype=dtype, copy=True)
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
        want = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise UsdemoError(f"{name} has shape {arr.shape}, expected {want}")
    # the sum is finite when every element is (one fast reduction, no boolean temporary); a
    # non-finite sum (or a finite overflow) is checked element by element
    if arr.dtype.kind == "f" and not _finite_sum(arr) and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise UsdemoError(f"{name} holds a non-finite value at index {tuple(int(i) for i in bad)}")
    arr.setflags(write=False)
    return arr


def _finite_sum(arr: np.ndarray) -> bool:
    with np.errstate(over="ignore", invalid="ignore"):  # a sum of huge finite values overflows: fine
        return bool(np.isfinite(arr.sum()))


def constant_joints(x: np.ndarray, block: int = 1024) -> np.ndarray:
    """(J,) bool: which joints of a per-frame array (F, J, k) hold the same value at every frame.

    Joints that differ between the first two frames (nearly every moving joint) are settled by
    those two frames alone; the rest are compared with frame 0 a block of frames at a time (no
    gathered copy, no full-size boolean temporary), stopping once none is left.
    """
    x = np.asarray(x)
    if len(x) < 2:
        return np.ones(x.shape[1], dtype=bool)
    flat = x.reshape(len(x), -1)  # (F, J*k): the reduction over frames runs along rows
    same = flat[1] == flat[0]
    for s in range(2, len(x), block):
        if not same.any():
            break
        same &= np.logical_and.reduce(flat[s:s + block] == flat[0], axis=0)
    return same.reshape(x.shape[1], -1).all(axis=-1)


def _check_unit(q: np.ndarray, name: str, tol: float = 1e-4, block: int = 2048) -> None:
    """Raise unless every quaternion of q (..., 4) has a norm within ``tol`` of 1."""
    flat = q.reshape(-1, 4) if q.size else q.reshape(0, 4)
    lo, hi = (1.0 - tol) ** 2, (1.0 + tol) ** 2
    rows = block * 64
    # the squared norms' min and max, a cache-sized block at a time: no full-size temporaries;
    # only a block outside [lo, hi] (or NaN) is looked at element by element
    for s in range(0, len(flat), rows):
        part = flat[s:s + rows]
        n2 = np.einsum("ij,ij->i", part, part)
        if n2.min() >= lo and n2.max() <= hi:
            continue
        n = np.sqrt(n2)
        bad = np.abs(n - 1.0) > tol
        if np.any(bad):
            idx = np.unravel_index(s + int(np.argmax(bad)), q.shape[:-1])
            idx = tuple(int(i) for i in idx)
            raise UsdemoError(f"{name} at index {idx} is not a unit quaternion (norm {n[np.argmax(bad)]:.6g})")


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint hierarchy and its rest pose.

    joints: (J,) unique joint names (short names, e.g. ``"LeftUpLeg"``), ancestral order.
    parents: (J,) int, index of each joint's parent, -1 for a root; ``parents[j] < j``.
    rest_translations: (J, 3) joint-local rest offsets, in the clip's unit.
    rest_rotations: (J, 4) joint-local rest rotations, (x, y, z, w).
    bind_transforms: optional (J, 4, 4) world-space bind matrices, USD row-vector convention.
    joint_paths: optional (J,) USD joint paths (``"Hips/Spine"``); derived from names if absent.
    """

    joints: tuple[str, ...]
    parents: np.ndarray
    rest_translations: np.ndarray
    rest_rotations: np.ndarray
    bind_transforms: np.ndarray | None = None
    joint_paths: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        joints = tuple(str(j) for j in self.joints)
        object.__setattr__(self, "joints", joints)
        n = len(joints)
        if n == 0:
            raise UsdemoError("a skeleton needs at least one joint")
        seen: set[str] = set()
        for j in joints:
            if j in seen:
                raise UsdemoError(f"duplicate joint name {j!r}")
            seen.add(j)
        parents = _frozen_array(self.parents, np.int64, (n,), "parents")
        if np.any(parents >= np.arange(n)) or np.any(parents < -1):
            j = int(np.argmax((parents >= np.arange(n)) | (parents < -1)))
            raise UsdemoError(
                f"joint {joints[j]!r} has parent index {parents[j]}; parents must come before "
                "their children (ancestral order)")
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "rest_translations",
                           _frozen_array(self.rest_translations, np.float64, (n, 3), "rest_translations"))
        rr = _frozen_array(self.rest_rotations, np.float64, (n, 4), "rest_rotations")
        _check_unit(rr, "rest_rotations")
        object.__setattr__(self, "rest_rotations", rr)
        if self.bind_transforms is not None:
            object.__setattr__(self, "bind_transforms",
                               _frozen_array(self.bind_transforms, np.float64, (n, 4, 4), "bind_transforms"))
        if self.joint_paths is not None:
            paths = tuple(str(p) for p in self.joint_paths)
            if len(paths) != n:
                raise UsdemoError(f"joint_paths has {len(paths)} entries, expected {n}")
            object.__setattr__(self, "joint_paths", paths)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def index(self, name: str) -> int:
        """Index of joint ``name``; a UsdemoError naming the joints if absent."""
        try:
            return self.joints.index(name)
        except ValueError:
            raise UsdemoError(f"no joint {name!r} in skeleton ({', '.join(self.joints[:8])}"
                              f"{', ...' if self.n_joints > 8 else ''})") from None

    def children(self) -> list[list[int]]:
        """For each joint, the indices of its children in order."""
        out: list[list[int]] = [[] for _ in self.joints]
        for j, p in enumerate(self.parents):
            if p >= 0:
                out[int(p)].append(j)
        return out

    def paths(self) -> tuple[str, ...]:
        """USD joint paths: ``joint_paths`` if set, else names joined along the hierarchy."""
        if self.joint_paths is not None:
            return self.joint_paths
        out: list[str] = []
        for j, p in enumerate(self.parents):
            out.append(self.joints[j] if p < 0 else out[int(p)] + "/" + self.joints[j])
        return tuple(out)

    def rest_world(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (J, 3) and rotations (J, 4) of the rest pose."""
        from .kinematics import forward_kinematics
        pos, q = forward_kinematics(self.parents, self.rest_translations[None], self.rest_rotations[None])
        return pos[0], q[0]

    def height(self) -> float:
        """Extent of the rest pose's joint positions (largest bounding-box side), clip units."""
        pos, _ = self.rest_world()
        ext = float(np.max(np.ptp(pos, axis=0))) if len(pos) > 1 else 0.0
        return ext if ext > 0 else 1.0


@dataclass(frozen=True)
class ClipSource:
    """Where a clip came from: ``path`` (as given), ``format`` (reader name), ``sha256``."""

    path: str | None = None
    format: str | None = None
    sha256: str | None = None
    producer: str | None = None


@dataclass(frozen=True, eq=False)
class Clip:
    """An animation of a skeleton: per-frame joint-local transforms.

    translations: (F, J, 3) joint-local translations, clip units.
    rotations: (F, J, 4) unit quaternions (x, y, z, w), continuous over frames.
    scales: optional (F, J, 3); ``None`` means 1.
    fps: frames per second (> 0).
    meters_per_unit: size of the clip unit in metres (0.01 = cm).
    up_axis: "Y" or "Z".
    source: provenance of the data.
    placement: optional (4, 4) skeleton-to-world matrix (row-vector, clip units), constant
      over the clip; ``None`` is the identity. Writers author it (USD: on the SkelRoot) or
      bake it into the root joints (BVH: :func:`usdemo.placement.bake_placement`).
    start_time_code: the time code of frame 0 (a USD source's first sample, on its frame grid).
    time_codes_per_second: the timeline's time codes per second; ``None`` means ``fps`` (one
      time code per frame). A USD source whose samples are not one time code apart keeps its
      own rate here, so its time codes survive a conversion.
    metadata: reader-specific extras (e.g. ``"bvh_channels"``, ``"original_names"``); plain
      JSON-able values only, so that writers and the component file can record them.
    """

    skeleton: Skeleton
    translations: np.ndarray
    rotations: np.ndarray
    fps: float
    scales: np.ndarray | None = None
    meters_per_unit: float = 0.01
    up_axis: str = "Y"
    source: ClipSource = field(default_factory=ClipSource)
    metadata: Mapping[str, Any] = field(default_factory=dict)
    placement: np.ndarray | None = None
    start_time_code: float = 0.0
    time_codes_per_second: float | None = None

    def __post_init__(self) -> None:
        j = self.skeleton.n_joints
        t = _frozen_array(self.translations, np.float64, (None, j, 3), "translations")
        f = t.shape[0]
        if f < 1:
            raise UsdemoError("a clip needs at least one frame")
        q = np.asarray(self.rotations, dtype=np.float64)
        q = _frozen_array(q, np.float64, (f, j, 4), "rotations")
        _check_unit(q, "rotations")
        object.__setattr__(self, "translations", t)
        object.__setattr__(self, "rotations", q)
        if self.scales is not None:
            object.__setattr__(self, "scales", _frozen_array(self.scales, np.float64, (f, j, 3), "scales"))
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise UsdemoError(f"fps must be a positive finite number, got {self.fps!r}")
        if not (math.isfinite(self.meters_per_unit) and self.meters_per_unit > 0):
            raise UsdemoError(f"meters_per_unit must be positive, got {self.meters_per_unit!r}")
        up = str(self.up_axis).upper()
        if up not in UP_AXES:
            raise UsdemoError(f"up_axis must be one of {UP_AXES}, got {self.up_axis!r}")
        object.__setattr__(self, "up_axis", up)
        object.__setattr__(self, "fps", float(self.fps))
        object.__setattr__(self, "meters_per_unit", float(self.meters_per_unit))
        object.__setattr__(self, "metadata", dict(self.metadata))
        if self.placement is not None:
            m = _frozen_array(self.placement, np.float64, (4, 4), "placement")
            if not np.allclose(m[:, 3], (0.0, 0.0, 0.0, 1.0), rtol=0, atol=1e-9):
                raise UsdemoError("placement must be an affine 4x4 matrix (last column 0, 0, 0, 1)")
            object.__setattr__(self, "placement", None if np.array_equal(m, np.eye(4)) else m)
        start = float(self.start_time_code)
        if not math.isfinite(start):
            raise UsdemoError(f"start_time_code must be finite, got {self.start_time_code!r}")
        object.__setattr__(self, "start_time_code", start)
        if self.time_codes_per_second is not None:
            tcps = float(self.time_codes_per_second)
            if not (math.isfinite(tcps) and tcps > 0):
                raise UsdemoError(f"time_codes_per_second must be positive, got {self.time_codes_per_second!r}")
            object.__setattr__(self, "time_codes_per_second", tcps)

    # -- sizes ---------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return int(self.translations.shape[0])

    @property
    def n_joints(self) -> int:
        return self.skeleton.n_joints

    @property
    def joints(self) -> tuple[str, ...]:
        return self.skeleton.joints

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.n_frames - 1) / self.fps

    @property
    def timeline_rate(self) -> float:
        """Time codes per second of the clip's timeline (``time_codes_per_second`` or ``fps``)."""
        return self.fps if self.time_codes_per_second is None else self.time_codes_per_second

    def time_codes(self) -> np.ndarray:
        """(F,) time code of each frame: ``start_time_code + f * timeline_rate / fps``."""
        return self.start_time_code + np.arange(self.n_frames, dtype=np.float64) * (self.timeline_rate / self.fps)

    # -- derived -------------------------------------------------------------------------
    def scales_or_ones(self) -> np.ndarray:
        """(F, J, 3) scales, ones where none are stored."""
        if self.scales is not None:
            return self.scales
        return np.ones_like(self.translations)

    def world(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of every frame: world positions (F, J, 3) and rotations (F, J, 4).

        Scales are applied to child offsets (non-uniform scale with rotation is approximated
        by scaling the child's translation in the parent's frame, as UsdSkel does for the
        joint origins).
        """
        from .kinematics import forward_kinematics
        return forward_kinematics(self.skeleton.parents, self.translations, self.rotations,
                                  self.scales)

    def placed_world(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (F, J, 3) and rotations (F, J, 4) in the stage's world: :meth:`world`
        put there by ``placement`` (rotations take its rotation part, scale and shear removed)."""
        pos, q = self.world()
        if self.placement is None:
            return pos, q
        from .placement import place
        return place(pos, q, self.placement)

    def replace(self, **changes: Any) -> "Clip":
        """A copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def resample(self, n_frames: int, fps: float | None = None) -> "Clip":
        """The same motion over ``n_frames`` frames spanning the same first-to-last interval.

        Rotations are slerped, translations and scales interpolated linearly
        (:func:`usdemo.clip_ops.retime`). ``fps`` defaults to the current one (so the duration
        changes with the frame count: the motion is retimed); pass ``fps`` to keep the duration
        instead.
        """
        from .clip_ops import retime
        return retime(self, n_frames, fps)

    def sample_at(self, frames: np.ndarray, fps: float | None = None) -> "Clip":
        """A clip whose frames are this clip evaluated at fractional frame positions ``frames`` (N,)."""
        from .clip_ops import points_at, resample_at
        return resample_at(self, points_at(self.n_frames, frames), fps)

    def with_joints(self, names: Sequence[str]) -> "Clip":
        """Only the named joints (which must be closed under ancestry, i.e. keep each parent)."""
        from .clip_ops import subset
        return subset(self, sorted(self.skeleton.index(n) for n in names), reparent=False)
