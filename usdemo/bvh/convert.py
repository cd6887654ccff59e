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


def joint_motion(h: Hierarchy, rows: np.ndarray, drop_end_sites: bool = False
                 ) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(kept joint indices, translations (F, J, 3), rotations (F, J, 4)) from rows (F, C).

    The arrays are new and read-only, ready to be a Clip's.
    """
    keep = [i for i, j in enumerate(h.joints) if not (drop_end_sites and j.end_site)]
    starts = h.column_starts()
    n_frames, n_joints = rows.shape[0], len(keep)
    translations = np.empty((n_frames, n_joints, 3))
    rotations = np.empty((n_frames, n_joints, 4))
    for k, i in enumerate(keep):
        joint = h.joints[i]
        block = rows[:, starts[i]:starts[i] + len(joint.channels)]
        pos_axes = [(c, _POS[name]) for c, name in enumerate(joint.canonical_channels) if name in _POS]
        rot_cols = [c for c, name in enumerate(joint.canonical_channels) if name not in _POS]
        if len(pos_axes) == 3 and [a for _, a in pos_axes] == [0, 1, 2]:
            translations[:, k] = block[:, [c for c, _ in pos_axes]]
        else:
            translations[:, k] = joint.offset
            for c, axis in pos_axes:
                translations[:, k, axis] = block[:, c]
        if rot_cols:
            order = "".join(joint.canonical_channels[c][0] for c in rot_cols)
            q = euler_to_quat(order, block[:, rot_cols])
            rotations[:, k] = rot.make_continuous(q, axis=0)
        else:
            rotations[:, k] = rot.IDENTITY
    return keep, _frozen(translations), _frozen(rotations)


def make_clip(h: Hierarchy, keep: list[int], translations: np.ndarray, rotations: np.ndarray,
              fps: float, *, meters_per_unit: float, source: ClipSource | None = None) -> Clip:
    """The Clip of :func:`joint_motion`'s result, with the skeleton and metadata of ``h``."""
    kept = [h.joints[i] for i in keep]
    new_index = {old: new for new, old in enumerate(keep)}
    parents = np.array([-1 if j.parent < 0 else new_index[j.parent] for j in kept], dtype=np.int64)
    skeleton = Skeleton(joints=tuple(j.name for j in kept), parents=parents,
                        rest_translations=np.array([j.offset for j in kept]).reshape(len(kept), 3),
                        rest_rotations=np.tile(rot.IDENTITY, (len(kept), 1)))
    metadata = {
        "bvh_channels": [list(j.channels) for j in kept],
        "bvh_end_sites": [j.name for j in kept if j.end_site],
        "original_names": [j.name for j in kept],
    }
    return Clip(skeleton=skeleton, translations=translations, rotations=rotations,
                fps=fps, meters_per_unit=meters_per_unit, up_axis="Y",
                source=source or ClipSource(format="bvh"), metadata=metadata)


def to_clip(h: Hierarchy, rows: np.ndarray, fps: float, *, meters_per_unit: float,
            drop_end_sites: bool = False, source: ClipSource | None = None) -> Clip:
    """The clip of motion ``rows`` (F, C), C = ``h.n_channels``, at ``fps`` frames per second.

    metadata: ``bvh_channels`` (per clip joint, the channel names as written; End Sites []),
    ``bvh_end_sites`` (names of the joints that were End Sites, [] when dropped) and
    ``original_names`` (the joint names as in the file; End Sites get their generated name).
    """
    keep, translations, rotations = joint_motion(h, rows, drop_end_sites)
    return make_clip(h, keep, translations, rotations, fps, meters_per_unit=meters_per_unit,
                     source=source)
