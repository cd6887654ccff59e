"""Operations that make a new Clip from a Clip: resampling, the change of up axis, joint subsets.

Each is written once here; :meth:`Clip.resample`, :meth:`Clip.sample_at` and
:meth:`Clip.with_joints` are these functions.

Resampling (:func:`retime`, :func:`resample_at`): output frame k falls between input frames
``i0`` and ``i1`` at fraction ``w`` (:class:`SamplePoints`); rotations are slerped
(:func:`usdemo.rotations._kernels.slerp`, the weights of :func:`usdemo.rotations.slerp_unit`:
a Clip's rotations are unit), translations and scales interpolated linearly. The arrays go
joints 16 at a time, component-major, and what is constant in the input is copied back bit
for bit (every non-root bone of a BVH: bone lengths stay exactly the input's; End Sites and
static roots are not slerped). The estimators' eq. (9) retiming is :func:`duration_ratio` and
:func:`output_frames`.

Up axis (:func:`to_up_axis`, :func:`roots_turned`): the same motion in a world turned by 90 deg
about X; only each root's rotation and translation change.

Subsets (:func:`subset`): the clip restricted to some joints, kept joints whose parent is
dropped re-parented to their nearest kept ancestor (or refused, ``reparent=False``).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import replace

import numpy as np

from . import parallel
from . import rotations as rot
from .clip import Clip, Skeleton, constant_joints
from .errors import UsdemoError
from .rotations import _kernels as qk
from .rotations._kernels import blocks


def duration_ratio(neutral: Clip, emotional: Clip) -> float:
    """(n_E / fps_E) / (n_B / fps_B): eq. (9)'s n_E / n_B over durations."""
    return (emotional.n_frames / emotional.fps) / (neutral.n_frames / neutral.fps)


#: Retiming may make a clip at most this many times longer, or shorter, than the target:
#: ``ratio^s`` past it (an intensity of 100 turned a 68-frame run into 20,232 frames) is refused.
MAX_RETIME_FACTOR = 8.0


def output_frames(n_target: int, ratio: float, intensity: float) -> int:
    """n_O = round(ratio^s n_T), at least 2; a UsdemoError when ``ratio^s`` is more than
    :data:`MAX_RETIME_FACTOR` or less than its inverse (computed in logs: no overflow)."""
    ratio, intensity = float(ratio), float(intensity)
    log_factor = intensity * math.log(ratio)
    if abs(log_factor) > math.log(MAX_RETIME_FACTOR) * (1 + 1e-12):
        factor = f"{math.exp(log_factor):.4g}" if abs(log_factor) < 700 else f"e^{log_factor:.4g}"
        raise UsdemoError(
            f"intensity {intensity:g} with the component's frame ratio {ratio:.4g} would retime the "
            f"target's {n_target} frames by x{factor}; usdemo retimes by at most x{MAX_RETIME_FACTOR:g} "
            f"either way (lower the intensity)")
    return max(2, int(round(math.exp(log_factor) * n_target)))


@dataclass(frozen=True)
class SamplePoints:
    """Where each of N output frames falls among F input frames: between ``i0`` and ``i1``
    (N,) at fraction ``w`` (N,) in [0, 1]."""

    i0: np.ndarray
    i1: np.ndarray
    w: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.w)


def sample_points(f: int, n_frames: int) -> SamplePoints:
    """The points of ``n_frames`` output frames spread evenly over ``f`` input frames."""
    return points_at(f, np.linspace(0.0, f - 1, int(n_frames)))


def points_at(f: int, frames: np.ndarray) -> SamplePoints:
    """The points of fractional frame positions ``frames`` (N,) among ``f`` input frames
    (clipped to [0, f - 1])."""
    src = np.clip(np.asarray(frames, dtype=np.float64), 0.0, f - 1)
    i0 = np.minimum(np.floor(src).astype(np.int64), f - 1)
    return SamplePoints(i0=i0, i1=np.minimum(i0 + 1, f - 1), w=src - i0)


def hold_first(out: np.ndarray, x: np.ndarray, held: np.ndarray) -> None:
    """``out[:, held] = x[0, held]`` for out (N, J, k), x (F, J, k), held (J,) bool.

    Done as one broadcast fill of every joint when any is held (cheaper than the masked
    assignment, which gathers joint by joint); the caller writes the other joints afterwards.
    """
    if held.any():
        out[...] = x[0]


def resample_linear(x: np.ndarray, pts: SamplePoints) -> np.ndarray:
    """(F, J, k) -> (N, J, k) by linear interpolation; joints constant over frames are copied
    bit for bit (a BVH's non-root bones keep exactly the target's length)."""
    const = constant_joints(x)
    out = np.empty((pts.n_frames,) + x.shape[1:])
    hold_first(out, x, const)
    moving = ~const
    if moving.any():
        xm = x[:, moving]
        w = pts.w[:, None, None]
        out[:, moving] = xm[pts.i0] * (1.0 - w) + xm[pts.i1] * w
    return out


def resample_rotations(q: np.ndarray, pts: SamplePoints, *, chunk: int = 16,
                       threads: int | None = None) -> np.ndarray:
    """(F, J, 4) unit rotations, continuous over frames -> (N, J, 4), slerped and continuous.

    Joints whose rotation never changes (End Sites, static roots) are copied, not slerped;
    the others go ``chunk`` at a time (arrays that fit in cache), the groups in threads when
    ``USDEMO_THREADS`` is set (:mod:`usdemo.parallel`; ``threads=1`` when already inside one).
    """
    out = np.empty((pts.n_frames,) + q.shape[1:])
    still = constant_joints(q)
    hold_first(out, q, still)
    turning = np.flatnonzero(~still)

    def slerp_part(part: np.ndarray) -> None:  # groups write disjoint joints of out: thread-safe
        qk.scatter(out, part, slerp_into(np.empty((4, pts.n_frames, len(part))), qk.gather(q, part), pts))

    parallel.map_in_threads(slerp_part, [turning[s:s + chunk] for s in range(0, len(turning), chunk)],
                            threads=threads, n_frames=max(len(q), pts.n_frames), small_ops=True)
    return out


def slerp_into(out: np.ndarray, q: np.ndarray, pts: SamplePoints) -> np.ndarray:
    """Slerp component-major unit rotations q (4, F, K), continuous over frames, at ``pts``
    into ``out`` (4, N, K), a writable float64 array or view; returns it, continuous too. One
    thread, a cache-sized block of output frames at a time."""
    for s, e in blocks(pts.n_frames):
        t = np.broadcast_to(pts.w[s:e, None], (e - s, q.shape[2]))
        out[:, s:e] = qk.slerp(q[:, pts.i0[s:e]], q[:, pts.i1[s:e]], t)
    return qk.make_continuous(out)


def resample_arrays(translations: np.ndarray, rotations: np.ndarray, scales: np.ndarray | None,
                    pts: SamplePoints) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Translations (N, J, 3), rotations (N, J, 4) and scales at the points ``pts``.

    Inputs are (F, J, ...) arrays; rotations continuous over frames.
    """
    sc = None if scales is None else resample_linear(scales, pts)
    return resample_linear(translations, pts), resample_rotations(rotations, pts), sc


def resample_at(clip: Clip, pts: SamplePoints, fps: float | None = None) -> Clip:
    """``clip`` evaluated at the points ``pts`` (at ``fps``, default the clip's)."""
    tr, q, sc = resample_arrays(clip.translations, clip.rotations, clip.scales, pts)
    return clip.replace(translations=tr, rotations=q, scales=sc, fps=clip.fps if fps is None else fps)


def retime(clip: Clip, n_frames: int, fps: float | None = None) -> Clip:
    """``clip`` resampled to ``n_frames`` frames over the same first-to-last span (the clip
    itself when it already has them and ``fps`` is unchanged)."""
    n_frames = int(n_frames)
    if n_frames < 1:
        raise UsdemoError(f"cannot resample to {n_frames} frames")
    if n_frames == clip.n_frames and (fps is None or fps == clip.fps):
        return clip
    return resample_at(clip, sample_points(clip.n_frames, n_frames), fps)


# -- up axis ----------------------------------------------------------------------------------
#: the rotation (x, y, z, w) that re-expresses a Y-up world as Z-up (+90 deg about X: +Y -> +Z,
#: +Z -> -Y) and back
UP_CHANGE = {("Y", "Z"): np.array([np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)]),
             ("Z", "Y"): np.array([-np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])}


def roots_turned(clip: Clip, up_axis: str, translations: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(translations (F, J, 3), rotations (F, J, 4), change) of ``clip`` with each root's
    rotation and translation re-expressed in a world of up axis ``up_axis`` ("Y" or "Z");
    ``change`` is the quaternion applied, None when the axes agree (the arrays are then
    copies). ``translations``: use these (e.g. in another unit) instead of the clip's."""
    up = str(up_axis).upper()
    if up not in ("Y", "Z"):
        raise UsdemoError(f"up axis must be Y or Z, got {up_axis!r}")
    t = np.array(clip.translations if translations is None else translations)
    q = np.array(clip.rotations)
    change = UP_CHANGE.get((clip.up_axis, up))
    if change is not None:
        roots = np.flatnonzero(clip.skeleton.parents < 0)
        q[:, roots] = rot.compose(change, q[:, roots])
        t[:, roots] = rot.rotate(change, t[:, roots])
    return t, q, change


def to_up_axis(clip: Clip, up_axis: str) -> Clip:
    """``clip`` with up axis ``up_axis`` ("Y" or "Z"): the same motion in a world turned by 90 deg
    about X (Y-up -> Z-up: +Y becomes +Z, +Z becomes -Y), or the clip itself if it already is.

    Only what is expressed in the world changes: each root's rotation and translation (every
    frame and the rest pose) and the world-space bind transforms. Joint-local values below the
    roots are untouched, so the features of every non-root joint are exactly the same.
    """
    up = str(up_axis).upper()
    if up not in ("Y", "Z"):
        raise UsdemoError(f"up axis must be Y or Z, got {up_axis!r}")
    if UP_CHANGE.get((clip.up_axis, up)) is None:
        return clip
    t, q, change = roots_turned(clip, up)
    sk = clip.skeleton
    roots = np.flatnonzero(sk.parents < 0)
    rest_t, rest_q = np.array(sk.rest_translations), np.array(sk.rest_rotations)
    rest_q[roots] = rot.compose(change, rest_q[roots])
    rest_t[roots] = rot.rotate(change, rest_t[roots])
    bind = None
    if sk.bind_transforms is not None:  # world matrices, row vectors: p' = p M, then turned
        turn = np.eye(4)
        turn[:3, :3] = rot.to_matrix(change).T
        bind = sk.bind_transforms @ turn
    skel = replace(sk, rest_translations=rest_t, rest_rotations=rest_q, bind_transforms=bind)
    return clip.replace(skeleton=skel, translations=t, rotations=rot.make_continuous(q, axis=0), up_axis=up)


# -- joint subsets ----------------------------------------------------------------------------
def reduced_skeleton_parents(parents: np.ndarray, keep: Sequence[int]) -> np.ndarray:
    """Parents within ``keep`` (indices, ancestral order): each kept joint's nearest kept ancestor.

    Returns (K,) indices into ``keep``, -1 where no ancestor is kept.
    """
    pos = {j: i for i, j in enumerate(keep)}
    out = np.full(len(keep), -1, dtype=np.int64)
    for i, j in enumerate(keep):
        p = int(parents[j])
        while p >= 0 and p not in pos:
            p = int(parents[p])
        out[i] = pos[p] if p >= 0 else -1
    return out


def subset(clip: Clip, indices: Sequence[int], names: Sequence[str] | None = None, *,
           reparent: bool = True) -> Clip:
    """The clip restricted to joints ``indices`` (ancestral order kept), renamed to ``names``.

    A kept joint whose parent is dropped is re-parented to its nearest kept ancestor, its local
    transform recomputed from the world pose (rest pose and every frame), so the kept joints
    move exactly as before in world space; ``reparent=False`` refuses such a joint instead.
    Without dropped ancestors the arrays are copied as they are (scales included).
    """
    indices = [int(i) for i in indices]
    if sorted(indices) != indices or len(set(indices)) != len(indices):
        raise UsdemoError("a joint subset needs increasing joint indices (ancestral order)")
    sk = clip.skeleton
    names = tuple(names) if names is not None else tuple(sk.joints[i] for i in indices)
    new_parents = reduced_skeleton_parents(sk.parents, indices)
    folded = [k for k, j in enumerate(indices)
              if int(sk.parents[j]) >= 0 and (new_parents[k] < 0 or indices[new_parents[k]] != int(sk.parents[j]))]
    if folded and not reparent:
        k = folded[0]
        raise UsdemoError(f"joint {sk.joints[indices[k]]!r} kept without its parent "
                          f"{sk.joints[int(sk.parents[indices[k]])]!r}")
    t = clip.translations[:, indices]
    q = clip.rotations[:, indices]
    s = None if clip.scales is None else clip.scales[:, indices]
    rest_t = sk.rest_translations[indices]
    rest_q = sk.rest_rotations[indices]
    if folded:
        t, q, s = np.array(t), np.array(q), None if s is None else np.array(s)
        rest_t, rest_q = np.array(rest_t), np.array(rest_q)
        wpos, wq = clip.world()
        rpos, rq = sk.rest_world()
        world_s = clip.scales_or_ones()
        for k in folded:
            j = indices[k]
            a = new_parents[k]
            if a < 0:  # the new root carries its world transform
                t[:, k], q[:, k] = wpos[:, j], wq[:, j]
                rest_t[k], rest_q[k] = rpos[j], rq[j]
                continue
            ja = indices[a]
            inv = rot.inverse(wq[:, ja])
            t[:, k] = rot.rotate(inv, wpos[:, j] - wpos[:, ja]) / world_s[:, ja]
            q[:, k] = rot.compose(inv, wq[:, j])
            rest_t[k] = rot.rotate(rot.inverse(rq[ja]), rpos[j] - rpos[ja])
            rest_q[k] = rot.compose(rot.inverse(rq[ja]), rq[j])
        q = rot.make_continuous(q, axis=0)
    skel = Skeleton(joints=names, parents=new_parents, rest_translations=rest_t, rest_rotations=rest_q,
                    bind_transforms=None if sk.bind_transforms is None else sk.bind_transforms[indices],
                    joint_paths=None if sk.joint_paths is None else tuple(sk.joint_paths[i] for i in indices))
    meta = dict(clip.metadata)
    if any(a != b for a, b in zip(names, (sk.joints[i] for i in indices))):
        meta["renamed_joints"] = {n: sk.joints[i] for n, i in zip(names, indices) if n != sk.joints[i]}
    return clip.replace(skeleton=skel, translations=t, rotations=q, scales=s, metadata=meta)
