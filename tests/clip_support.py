"""Small clips built from rotation vectors, for the tests of motion/, clip_ops and the estimators."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from usdemo import rotations as rot
from usdemo.clip import Clip, Skeleton


def clip_of_rotvecs(joints, parents, offsets, rotvecs, fps=30.0, root_t=None):
    f, j = rotvecs.shape[:2]
    q = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_quat().reshape(f, j, 4)
    t = np.broadcast_to(np.asarray(offsets, float), (f, j, 3)).copy()
    if root_t is not None:
        t[:, 0] = root_t
    sk = Skeleton(tuple(joints), np.array(parents), np.asarray(offsets, float), np.tile([0, 0, 0, 1.0], (j, 1)))
    return Clip(sk, t, rot.make_continuous(q), fps)


def branchy():
    # hips -> spine -> chest -> (neck -> head -> head_end(0 0 0), shoulder); hips -> leg -> knee
    joints = ["hips", "spine", "chest", "neck", "head", "head_end", "shoulder", "leg", "knee"]
    parents = [-1, 0, 1, 2, 3, 4, 2, 0, 7]
    offsets = [[0, 90, 0], [0, 10, 0], [0, 10, 0], [0, 10, 0], [0, 8, 0], [0, 0, 0], [12, 6, 0],
               [8, -5, 0], [0, -40, 0]]
    return joints, parents, offsets
