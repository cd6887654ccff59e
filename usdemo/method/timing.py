"""Speed, paper eq. (9): O is resampled to n_O = (n_E / n_B) n_T frames.

The ratio is taken over durations, ``(n_E / fps_E) / (n_B / fps_B)``, which is the paper's
n_E / n_B when both clips share a frame rate. With intensity s the ratio becomes ratio^s
(s = 0: no change, s = 1: the paper). O keeps the target's frame rate, so its duration, and the
speed at which it covers the target's root path, change by that factor.

Resampling samples the same fractional frame positions as :meth:`Clip.resample`, slerping
rotations (:func:`usdemo.component_major.slerp`, the weights of
:func:`usdemo.rotations.slerp_unit`: a Clip's rotations are unit) and interpolating translations
and scales linearly. Unlike :meth:`Clip.resample` it works on bare arrays, joints 16 at a time,
component-major, and copies back bit for
bit what is constant in the target (every non-root bone of a BVH: bone lengths stay exactly the
target's; End Sites and static roots are not slerped).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import component_major as cm
from .. import parallel
from ..clip import Clip, constant_joints
from .features import blocks


def duration_ratio(neutral: Clip, emotional: Clip) -> float:
    """(n_E / fps_E) / (n_B / fps_B): eq. (9)'s n_E / n_B over durations."""
    return (emotional.n_frames / emotional.fps) / (neutral.n_frames / neutral.fps)


def output_frames(n_target: int, ratio: float, intensity: float) -> int:
    """n_O = round(ratio^s n_T), at least 2."""
    return max(2, int(round(float(ratio) ** float(intensity) * n_target)))


@dataclass(frozen=True)
class SamplePoints:
    """Where each of N output frames falls among F input frames: between ``i0`` and ``i1``
    (N,) at fraction ``w`` (N,) in [0, 1] (the positions of :meth:`Clip.resample`)."""

    i0: np.ndarray
    i1: np.ndarray
    w: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.w)


def sample_points(f: int, n_frames: int) -> SamplePoints:
    """The points of ``n_frames`` output frames spread evenly over ``f`` input frames."""
    src = np.linspace(0.0, f - 1, int(n_frames))
    i0 = np.minimum(np.floor(src).astype(np.int64), f - 1)
    return SamplePoints(i0=i0, i1=np.minimum(i0 + 1, f - 1), w=src - i0)


def hold_first(out: np.ndarray, x: np.ndarray, held: np.ndarray) -> None:
    """``out[:, held] = x[0, held]`` for out (N, J, k), x (F, J, k), held (J,) bool.

    Done as one broadcast fill of every joint when any is held (5x faster than the masked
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
        cm.scatter(out, part, slerp_into(np.empty((4, pts.n_frames, len(part))), cm.gather(q, part), pts))

    parallel.map_in_threads(slerp_part, [turning[s:s + chunk] for s in range(0, len(turning), chunk)],
                            threads=threads, n_frames=max(len(q), pts.n_frames), small_ops=True)
    return out


def slerp_into(out: np.ndarray, q: np.ndarray, pts: SamplePoints) -> np.ndarray:
    """Slerp component-major unit rotations q (4, F, K), continuous over frames, at ``pts``
    into ``out`` (4, N, K), a writable float64 array or view; returns it, continuous too. One
    thread, a cache-sized block of output frames at a time."""
    for s, e in blocks(pts.n_frames):
        t = np.broadcast_to(pts.w[s:e, None], (e - s, q.shape[2]))
        out[:, s:e] = cm.slerp(q[:, pts.i0[s:e]], q[:, pts.i1[s:e]], t)
    return cm.make_continuous(out)


def retime_arrays(translations: np.ndarray, rotations: np.ndarray, scales: np.ndarray | None,
                  n_frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Translations (N, J, 3), rotations (N, J, 4), scales of ``n_frames`` = N frames over the same span.

    Inputs are (F, J, ...) arrays; rotations continuous over frames.
    """
    pts = sample_points(rotations.shape[0], n_frames)
    sc = None if scales is None else resample_linear(scales, pts)
    return resample_linear(translations, pts), resample_rotations(rotations, pts), sc


def retime(clip: Clip, n_frames: int) -> Clip:
    """``clip`` resampled to ``n_frames`` frames over the same span, constant translations exact."""
    if n_frames == clip.n_frames:
        return clip
    tr, q, sc = retime_arrays(clip.translations, clip.rotations, clip.scales, n_frames)
    return clip.replace(translations=tr, rotations=q, scales=sc)
