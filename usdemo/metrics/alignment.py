"""Time alignment by dynamic time warping, and the errors measured after it.

Features: root-relative joint positions in the heading frame, metres
(:func:`usdemo.motion.heading.heading_frame_positions`), over the joints both clips share.
Cost of matching frame i of A with frame j of B: the mean joint distance

    C[i, j] = 1/K sum_k | a_i,k - b_j,k |                metres

(the whole (Fa, Fb) matrix at once, with scipy's cdist). Accumulated cost, steps (1,1), (1,0), (0,1):

    D[i, j] = C[i, j] + min(D[i-1, j-1], D[i-1, j], D[i, j-1])

One row at a time: with m_j = C[i, j] + min(D[i-1, j-1], D[i-1, j]) and S_j the running sum of
row i of C, the left-to-right recursion D[i, j] = min(m_j, D[i, j-1] + C[i, j]) has the closed
form D[i, j] = S_j + min_{k<=j} (m_k - S_k), computed with ``np.minimum.accumulate``: a loop
over the rows of A, vectorised over B. The path is traced back
from (Fa-1, Fb-1).

After alignment (mean over the path's pairs):
  position error = mean joint distance, metres (MPJPE on root-relative, heading-free positions);
  rotation error = mean geodesic angle between the joints' local rotations, radians.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..motion import heading, landmarks


def cost_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(Fa, Fb) mean joint distance between frames of a (Fa, K, 3) and b (Fb, K, 3).

    One scipy ``cdist`` per joint (a loop over joints, vectorised over both frame axes), so no
    (Fa, Fb, K, 3) difference tensor is ever built.
    """
    from scipy.spatial.distance import cdist  # imported on use: it costs start-up time of every command
    out = np.zeros((a.shape[0], b.shape[0]))
    for k in range(a.shape[1]):
        out += cdist(a[:, k], b[:, k])
    return out / max(a.shape[1], 1)


def dtw(cost: np.ndarray) -> tuple[np.ndarray, float]:
    """Optimal monotone path through ``cost`` (Fa, Fb): ((L, 2) index pairs, total cost)."""
    cost = np.asarray(cost, dtype=np.float64)
    fa, fb = cost.shape
    acc = np.empty((fa, fb))
    acc[0] = np.cumsum(cost[0])
    for i in range(1, fa):
        prev = acc[i - 1]
        m = cost[i].copy()
        m[0] += prev[0]
        m[1:] += np.minimum(prev[:-1], prev[1:])
        s = np.cumsum(cost[i])
        # D[i, j] = min_k<=j ( m_k + S_j - S_k ): the horizontal run enters the row at k
        acc[i] = s + np.minimum.accumulate(m - s)
    path = _backtrack(acc)
    return path, float(acc[-1, -1])


def _backtrack(acc: np.ndarray) -> np.ndarray:
    i, j = acc.shape[0] - 1, acc.shape[1] - 1
    out = [(i, j)]
    while i > 0 or j > 0:  # a loop over the path (at most Fa + Fb steps)
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            k = int(np.argmin((acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])))
            if k == 0:
                i, j = i - 1, j - 1
            elif k == 1:
                i -= 1
            else:
                j -= 1
        out.append((i, j))
    return np.array(out[::-1], dtype=np.int64)


@dataclass(frozen=True)
class Alignment:
    """A DTW alignment of clip A to clip B and the errors after it.

    path (L, 2) frame pairs; joints the names compared; position_error metres;
    rotation_error radians; per_joint_position (K,) metres; per_joint_rotation (K,) radians.
    """

    path: np.ndarray
    joints: tuple[str, ...]
    position_error: float
    rotation_error: float
    per_joint_position: np.ndarray
    per_joint_rotation: np.ndarray


def align(a: Clip, b: Clip, names: list[str] | None = None) -> Alignment:
    """Align ``a`` to ``b`` by DTW and measure joint position and rotation errors along the path."""
    names = names or landmarks.common_joints(a, b)
    pa = heading.heading_frame_positions(a, names)
    pb = heading.heading_frame_positions(b, names)
    path, _ = dtw(cost_matrix(pa, pb))
    ia, ib = path[:, 0], path[:, 1]
    pos_err = np.linalg.norm(pa[ia] - pb[ib], axis=-1)  # (L, K)
    qa = a.rotations[:, landmarks.indices(a, names)]
    qb = b.rotations[:, landmarks.indices(b, names)]
    rot_err = rot.angle_between(qa[ia], qb[ib])  # (L, K)
    return Alignment(path=path, joints=tuple(names), position_error=float(pos_err.mean()),
                     rotation_error=float(rot_err.mean()), per_joint_position=pos_err.mean(axis=0),
                     per_joint_rotation=rot_err.mean(axis=0))
