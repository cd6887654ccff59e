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

from .. import parallel
from .. import rotations as rot
from ..clip import Clip, ClipSource, Skeleton
from .euler import euler_to_quat
from .hierarchy import Hierarchy

_POS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _continue_signs(q: np.ndarray, before: np.ndarray | None) -> None:
    """Flip, in place, the signs of a block of quaternions q (n, J, 4) so that each frame has a
    non-negative dot with the previous one, starting from ``before`` (J, 4), the previous
    block's last frame (None: the block's first frame keeps its sign)."""
    dots = np.einsum("fji,fji->fj", q[1:], q[:-1])
    flips = np.empty(q.shape[:2], dtype=bool)
    flips[0] = False if before is None else np.einsum("ji,ji->j", q[0], before) < 0
    np.less(dots, 0, out=flips[1:])
    if flips.any():
        q *= np.where(np.logical_xor.accumulate(flips, axis=0), -1.0, 1.0)[..., None]


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as a slice when it is a run of consecutive integers, else unchanged."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


def joint_motion(h: Hierarchy, rows: np.ndarray, drop_end_sites: bool = False, *,
                 block: int = 256) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(kept joint indices, translations (F, J, 3), rotations (F, J, 4)) from rows (F, C).

    Works through blocks of ``block`` frames, all joints at once per block (joints that share
    an Euler order are converted together), so every array touched is a cache-sized block
    rather than a strided column of the whole clip. Long clips are cut into spans of frames
    converted in threads at once (:mod:`usdemo.parallel`); rotations are made continuous
    within each span and then across the seams between spans.
    The arrays returned are new and read-only, ready to be a Clip's.
    """
    keep = [i for i, j in enumerate(h.joints) if not (drop_end_sites and j.end_site)]
    starts = h.column_starts()
    n_frames, n_joints = rows.shape[0], len(keep)
    offsets = np.array([h.joints[i].offset for i in keep]).reshape(n_joints, 3)
    pos_joint, pos_axis, pos_col = [], [], []
    groups: dict[str, tuple[list[int], list[list[int]]]] = {}  # Euler order -> joints, columns
    still = []  # joints without rotation channels
    for k, i in enumerate(keep):
        order, cols = "", []
        for c, name in enumerate(h.joints[i].canonical_channels):
            if name in _POS:
                pos_joint.append(k)
                pos_axis.append(_POS[name])
                pos_col.append(starts[i] + c)
            else:
                order += name[0]
                cols.append(starts[i] + c)
        if order:
            joints, columns = groups.setdefault(order, ([], []))
            joints.append(k)
            columns.append(cols)
        else:
            still.append(k)
    translations = np.empty((n_frames, n_joints, 3))
    rotations = np.empty((n_frames, n_joints, 4))
    # a group whose channels are one run of columns is read as a view, not gathered
    group_columns = {order: _as_slice(np.ravel(columns)) for order, (_, columns) in groups.items()}
    group_joints = {order: _as_slice(np.asarray(joints)) for order, (joints, _) in groups.items()}

    def convert_span(start: int, stop: int) -> None:
        last: dict[str, np.ndarray] = {}
        for f0 in range(start, stop, block):
            f1 = min(stop, f0 + block)
            rb = rows[f0:f1]
            tb = translations[f0:f1]
            tb[...] = offsets
            if pos_joint:  # position channels replace their axis of the OFFSET
                tb[:, pos_joint, pos_axis] = rb[:, pos_col]
            if still:
                rotations[f0:f1, still] = rot.IDENTITY
            for order, (joints, _) in groups.items():
                q = euler_to_quat(order, rb[:, group_columns[order]].reshape(-1, len(order)))
                q = q.reshape(f1 - f0, len(joints), 4)
                _continue_signs(q, last.get(order))
                last[order] = q[-1]
                rotations[f0:f1, group_joints[order]] = q

    spans = parallel.spans(n_frames)
    parallel.run(convert_span, spans)
    for a, _ in spans[1:]:  # each span began with its own sign: continue the previous one
        flip = np.einsum("jk,jk->j", rotations[a - 1], rotations[a]) < 0
        if flip.any():
            rotations[a:, flip] *= -1.0
    return keep, _frozen(translations), _frozen(rotations)


def make_clip(h: Hierarchy, keep: list[int], translations: np.ndarray, rotations: np.ndarray,
              fps: float, *, meters_per_unit: float, source: ClipSource | None = None) -> Clip:
    """The Clip of :func:`joint_motion`'s result, at ``fps`` frames per second, with the
    skeleton and metadata of ``h``.

    metadata: ``bvh_channels`` (per clip joint, the channel names as written; End Sites []),
    ``bvh_end_sites`` (names of the joints that were End Sites, [] when dropped) and
    ``original_names`` (the joint names as in the file; End Sites get their generated name).
    """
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
