"""A parsed BVH (hierarchy + motion rows) to a :class:`~usdemo.clip.Clip`.

Per joint (a loop over joints, vectorised over frames):
- translation (F, 3) = the OFFSET, with each position channel REPLACING its axis (a joint with
  ``Xposition Yposition Zposition`` is fully driven by them; missing axes keep the OFFSET);
- rotation (F, 4) = the rotation channels, in file order, as intrinsic Euler angles in degrees
  (see :mod:`usdemo.bvh.euler`), made continuous over frames; identity without rotation
  channels. Positions stay in file units.
The skeleton's rest pose is the OFFSETs with identity rotations.
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot
from ..clip import Clip, ClipSource, Skeleton
from .euler import euler_to_quat
from .hierarchy import Hierarchy

_POS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def to_clip(h: Hierarchy, rows: np.ndarray, fps: float, *, meters_per_unit: float,
            drop_end_sites: bool = False, source: ClipSource | None = None) -> Clip:
    """The clip of motion ``rows`` (F, C), C = ``h.n_channels``, at ``fps`` frames per second.

    metadata: ``bvh_channels`` (per clip joint, the channel names as written; End Sites []),
    ``bvh_end_sites`` (names of the joints that were End Sites, [] when dropped) and
    ``original_names`` (the joint names as in the file; End Sites get their generated name).
    """
    keep = [i for i, j in enumerate(h.joints) if not (drop_end_sites and j.end_site)]
    new_index = {old: new for new, old in enumerate(keep)}
    starts = h.column_starts()
    n_frames, n_joints = rows.shape[0], len(keep)
    translations = np.empty((n_frames, n_joints, 3))
    rotations = np.empty((n_frames, n_joints, 4))
    for k, i in enumerate(keep):
        joint = h.joints[i]
        translations[:, k] = joint.offset
        rot_axes, rot_cols = "", []
        for c, name in enumerate(joint.canonical_channels):
            col = starts[i] + c
            if name in _POS:
                translations[:, k, _POS[name]] = rows[:, col]
            else:
                rot_axes += name[0]
                rot_cols.append(col)
        if rot_axes:
            q = euler_to_quat(rot_axes, rows[:, rot_cols])
            rotations[:, k] = rot.make_continuous(q, axis=0)
        else:
            rotations[:, k] = rot.IDENTITY
    kept = [h.joints[i] for i in keep]
    parents = np.array([-1 if j.parent < 0 else new_index[j.parent] for j in kept], dtype=np.int64)
    skeleton = Skeleton(joints=tuple(j.name for j in kept), parents=parents,
                        rest_translations=np.array([j.offset for j in kept]).reshape(n_joints, 3),
                        rest_rotations=np.tile(rot.IDENTITY, (n_joints, 1)))
    metadata = {
        "bvh_channels": [list(j.channels) for j in kept],
        "bvh_end_sites": [j.name for j in kept if j.end_site],
        "original_names": [j.name for j in kept],
    }
    return Clip(skeleton=skeleton, translations=_frozen(translations), rotations=_frozen(rotations),
                fps=fps, meters_per_unit=meters_per_unit, up_axis="Y",
                source=source or ClipSource(format="bvh"), metadata=metadata)

