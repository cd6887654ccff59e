"""Forward kinematics: a loop over joints (parents first), vectorised over frames."""
from __future__ import annotations

import numpy as np

from . import rotations as rot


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
    tj = np.ascontiguousarray(np.moveaxis(np.asarray(translations, dtype=np.float64), 1, 0))
    qj = np.ascontiguousarray(np.moveaxis(np.asarray(rotations, dtype=np.float64), 1, 0))
    sj = None if scales is None else np.ascontiguousarray(np.moveaxis(np.asarray(scales, float), 1, 0))
    pos = np.empty_like(tj)
    wq = np.empty_like(qj)
    for k, p in enumerate(int(p) for p in parents):
        if p < 0:
            pos[k] = tj[k]
            wq[k] = qj[k]
            continue
        offset = tj[k] if sj is None else tj[k] * sj[p]
        pos[k] = pos[p] + rot.rotate(wq[p], offset)
        wq[k] = rot.compose_unit(wq[p], qj[k])
    return np.moveaxis(pos, 0, 1), np.moveaxis(wq, 0, 1)
