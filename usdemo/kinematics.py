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
    # A joint's column of an (F, J, k) array is strided; work on contiguous (F, k) copies and
    # keep a parent's only until its last child is done (memory stays ~ one chain).
    last_child = {int(p): k for k, p in enumerate(parents) if p >= 0}
    world: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for k in range(j):
        p = int(parents[k])
        t = np.ascontiguousarray(translations[:, k])
        q = np.ascontiguousarray(rotations[:, k])
        if p >= 0:
            ppos, pq = world[p]
            if scales is not None:
                t = t * scales[:, p]
            t = ppos + rot.rotate(pq, t)
            q = rot.compose(pq, q)
            if last_child[p] == k:
                del world[p]
        pos[:, k] = t
        wq[:, k] = q
        if k in last_child:
            world[k] = (t, q)
    return pos, wq
