"""Forward kinematics: a loop over joints (parents first), vectorised over frames."""
from __future__ import annotations

import numpy as np

from . import rotations as rot


def forward_kinematics(parents: np.ndarray, translations: np.ndarray, rotations: np.ndarray,
                       scales: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint at every frame.

    parents: (J,) ancestral order, -1 for roots.
    translations: (F, J, 3) joint-local translations.
    rotations: (F, J, 4) joint-local quaternions (x, y, z, w).
    scales: optional (F, J, 3) joint-local scales; a parent's scale scales its children's
      translations (expressed in the parent's rotated frame).
    Returns (positions (F, J, 3), rotations (F, J, 4)) in the clip's space.
    """
    translations = np.asarray(translations, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    f, j = translations.shape[:2]
    pos = np.empty((f, j, 3))
    wq = np.empty((f, j, 4))
    for k in range(j):
        p = int(parents[k])
        if p < 0:
            pos[:, k] = translations[:, k]
            wq[:, k] = rotations[:, k]
            continue
        offset = translations[:, k]
        if scales is not None:
            offset = offset * scales[:, p]
        pos[:, k] = pos[:, p] + rot.rotate(wq[:, p], offset)
        wq[:, k] = rot.compose(wq[:, p], rotations[:, k])
    return pos, wq
