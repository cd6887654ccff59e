"""Speed, paper eq. (9): O is resampled to n_O = (n_E / n_B) n_T frames.

The ratio is taken over durations, ``(n_E / fps_E) / (n_B / fps_B)``, which is the paper's
n_E / n_B when both clips share a frame rate. With intensity s the ratio becomes ratio^s
(s = 0: no change, s = 1: the paper). O keeps the target's frame rate, so its duration, and the
speed at which it covers the target's root path, change by that factor.

Resampling samples the same fractional frame positions as :meth:`Clip.resample`, slerping
rotations (:func:`usdemo.rotations.slerp_unit`: a Clip's are unit) and interpolating translations and scales linearly.
Unlike :meth:`Clip.resample` it works on bare arrays, joints 16 at a time, and copies back bit for
bit what is constant in the target (every non-root bone of a BVH: bone lengths stay exactly the
target's; End Sites and static roots are not slerped).
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot
from ..clip import Clip


def duration_ratio(neutral: Clip, emotional: Clip) -> float:
    """(n_E / fps_E) / (n_B / fps_B): eq. (9)'s n_E / n_B over durations."""
    return (emotional.n_frames / emotional.fps) / (neutral.n_frames / neutral.fps)


def output_frames(n_target: int, ratio: float, intensity: float) -> int:
    """n_O = round(ratio^s n_T), at least 2."""
    return max(2, int(round(float(ratio) ** float(intensity) * n_target)))


def retime_arrays(translations: np.ndarray, rotations: np.ndarray, scales: np.ndarray | None,
                  n_frames: int, chunk: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Translations (N, J, 3), rotations (N, J, 4), scales of ``n_frames`` = N frames over the same span.

    Inputs are (F, J, ...) arrays; rotations continuous over frames. Joints are slerped
    ``chunk`` at a time (arrays that fit in cache).
    """
    f, j = rotations.shape[:2]
    src = np.linspace(0.0, f - 1, int(n_frames))
    i0 = np.minimum(np.floor(src).astype(np.int64), f - 1)
    i1 = np.minimum(i0 + 1, f - 1)
    w = (src - i0)[:, None]
    const = np.all(translations == translations[:1], axis=(0, 2))
    tr = np.empty((len(src), j, 3))
    tr[:, const] = translations[0, const]
    moving = ~const
    tm = translations[:, moving]
    tr[:, moving] = tm[i0] * (1.0 - w[..., None]) + tm[i1] * w[..., None]
    q = np.empty((len(src), j, 4))
    still = np.all(rotations == rotations[:1], axis=(0, 2))  # End Sites, static roots: nothing to slerp
    q[:, still] = rotations[0, still]
    turning = np.flatnonzero(~still)
    for start in range(0, len(turning), chunk):
        part = turning[start:start + chunk]
        qp = rotations[:, part]
        q[:, part] = rot.make_continuous(rot.slerp_unit(qp[i0], qp[i1], np.broadcast_to(w, (len(src), len(part)))),
                                         axis=0)
    sc = None
    if scales is not None:
        sc = scales[i0] * (1.0 - w[..., None]) + scales[i1] * w[..., None]
    return tr, q, sc


def retime(clip: Clip, n_frames: int) -> Clip:
    """``clip`` resampled to ``n_frames`` frames over the same span, constant translations exact."""
    if n_frames == clip.n_frames:
        return clip
    tr, q, sc = retime_arrays(clip.translations, clip.rotations, clip.scales, n_frames)
    return clip.replace(translations=tr, rotations=q, scales=sc)
