"""Forward kinematics: a loop over joints (parents first), vectorised over frames."""
from __future__ import annotations

import numpy as np

from . import rotations as rot


def forward_kinematics(parents: np.ndarray, translations: np.ndarray, rotations: np.ndarray,
                       scales: np.ndarray | None = None, *, block: int = 2048
                       ) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint at every frame.

    parents: (J,) ancestral order, -1 for roots.
    translations: (F, J, 3) joint-local translations.
    rotations: (F, J, 4) joint-local quaternions (x, y, z, w).
    scales: optional (F, J, 3) joint-local scales; a parent's scale scales its children's
      translations (expressed in the parent's rotated frame).
    block: frames per block of work (a speed knob; the result does not depend on it).
    Returns (positions (F, J, 3), rotations (F, J, 4)) in the clip's space.
    """
    translations = np.asarray(translations, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    f, j = translations.shape[:2]
    pos = np.empty((f, j, 3))
    wq = np.empty((f, j, 4))
    parent_of = [int(p) for p in parents]
    # Blocks of frames: a joint's column of a whole (F, J, k) clip is a strided gather that
    # misses the cache at every frame; within a block of frames it stays in cache.
    for f0 in range(0, f, block):
        f1 = min(f, f0 + block)
        tb, qb, pb, wb = translations[f0:f1], rotations[f0:f1], pos[f0:f1], wq[f0:f1]
        sb = None if scales is None else scales[f0:f1]
        for k, p in enumerate(parent_of):
            if p < 0:
                pb[:, k] = tb[:, k]
                wb[:, k] = qb[:, k]
                continue
            offset = tb[:, k]
            if sb is not None:
                offset = offset * sb[:, p]
            pb[:, k] = pb[:, p] + rot.rotate(wb[:, p], offset)
            wb[:, k] = rot.compose(wb[:, p], qb[:, k])
    return pos, wq
