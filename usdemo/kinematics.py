"""Forward kinematics: a loop over joints (parents first), vectorised over frames (and run in
threads over spans of frames for long clips, see :mod:`usdemo.parallel`)."""
from __future__ import annotations

import numpy as np

from . import parallel
from . import rotations as rot
from .clip import constant_joints


def forward_kinematics(parents: np.ndarray, translations: np.ndarray, rotations: np.ndarray,
                       scales: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint at every frame.

    parents: (J,) ancestral order, -1 for roots.
    translations: (F, J, 3) joint-local translations.
    rotations: (F, J, 4) joint-local unit quaternions (x, y, z, w) (not re-normalised here).
    scales: optional (F, J, 3) joint-local scales; a parent's scale scales its children's
      translations (expressed in the parent's rotated frame).
    Returns (positions (F, J, 3), rotations (F, J, 4)) in the clip's space. They are views of
    joint-major arrays, so ``positions[:, j]`` is contiguous.
    """
    # Work joint-major: each joint's column over all frames is then one contiguous array, and
    # the per-joint products run at memory speed instead of gathering a stride per frame.
    # Frames are independent: long clips run as spans of frames in threads. Constant
    # translations (every non-root bone of a BVH) are used as one vector, and a joint whose
    # rotation is always the identity (an End Site) takes its parent's: no copies, no products.
    translations = np.asarray(translations, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    scales = None if scales is None else np.asarray(scales, dtype=np.float64)
    n_frames, n_joints = translations.shape[:2]
    pos = np.empty((n_joints, n_frames, 3))
    wq = np.empty((n_joints, n_frames, 4))
    order = [int(p) for p in parents]
    fixed_t = constant_joints(translations) if scales is None else np.zeros(n_joints, dtype=bool)
    identity = constant_joints(rotations) & np.all(rotations[0] == rot.IDENTITY, axis=-1)
    moving_t = np.flatnonzero(~fixed_t)
    turning = np.flatnonzero(~identity)
    row_t = {int(k): i for i, k in enumerate(moving_t)}
    row_q = {int(k): i for i, k in enumerate(turning)}

    def span(a: int, b: int) -> None:
        tj = np.ascontiguousarray(np.moveaxis(translations[a:b, moving_t], 1, 0))
        qj = np.ascontiguousarray(np.moveaxis(rotations[a:b, turning], 1, 0))
        sj = None if scales is None else np.ascontiguousarray(np.moveaxis(scales[a:b], 1, 0))
        ps, ws = pos[:, a:b], wq[:, a:b]
        for k, p in enumerate(order):
            t = translations[0, k] if fixed_t[k] else tj[row_t[k]]
            q = rot.IDENTITY if identity[k] else qj[row_q[k]]
            if p < 0:
                ps[k] = t
                ws[k] = q
                continue
            ps[k] = ps[p] + rot.rotate(ws[p], t if sj is None else t * sj[p])
            ws[k] = ws[p] if identity[k] else rot.compose_unit(ws[p], q)

    parallel.run(span, parallel.spans(n_frames))
    return np.moveaxis(pos, 0, 1), np.moveaxis(wq, 0, 1)
