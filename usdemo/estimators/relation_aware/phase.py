"""Where each frame of a clip is in its motion, so that B, E and T can be compared phase by phase.

Two kinds of motion:

``cycle``     a periodic motion (a gait, a wave): the phase u_f counts cycles (u = 1.5 is half way
              through the second cycle). B's deviations x_f (F, D) (every joint's rotation vector
              about its mean swing, :mod:`.tangent`, flattened) are
              low-passed (Gaussian, sigma = P / (2 pi) frames for a period of P frames: the
              fundamental keeps 61 % of its amplitude, the second harmonic 14 %) and their two
              principal directions e1, e2 span the plane the cycle turns in. Any clip's phase
              is the angle of its low-passed deviations in that plane,

                  u_f = unwrap(atan2(x_f . e2, x_f . e1)) / 2 pi,   made non-decreasing,

              so E and T, projected on B's plane, have phase 0 where B has it (the same step of
              the same foot): the alignment the paper's per-frame rebuild and Unuma's series need,
              found without a Python loop and without assuming a constant tempo (takes start and
              stop). The radius rho_f of the projection says how much of the cycle is present at
              frame f (0 while standing).
``progress``  a one-off motion (a bow, a raise of both hands; no period): u_f in [0, 1] is the
              share of the clip's total pose change (the summed frame-to-frame deviation change)
              reached by frame f, so a pause does not advance it.

B's plane is stored in the component (per joint, (J, 2, 3)) so that T's phase can be found at
apply time on the joints T shares.
"""
from __future__ import annotations

import math

import numpy as np

from ...clip import Clip
from ...errors import UsdemoError
from ...motion.gait import autocorrelation, gait_period, local_maxima
from ...motion.heading import heading_frame_positions

#: periods are measured on at most this many frames from the middle of a clip (a 20,000-frame
#: take holds hundreds of cycles; the autocorrelation of all of them costs a large FFT for nothing)
PERIOD_WINDOW = 4096

#: a clip holds a cycle when its period is at most this share of its length (1.5 cycles seen)
MAX_PERIOD_SHARE = 2.0 / 3.0


def window(clip: Clip, n: int = PERIOD_WINDOW) -> Clip:
    """The clip's middle ``n`` frames (the clip itself when it is no longer)."""
    if clip.n_frames <= n:
        return clip
    a = (clip.n_frames - n) // 2
    return clip.replace(translations=clip.translations[a:a + n], rotations=clip.rotations[a:a + n],
                        scales=None if clip.scales is None else clip.scales[a:a + n])


def is_cyclic(period_s: float, n_frames: int, fps: float) -> bool:
    """Whether a period (seconds, NaN if none; measured on at most PERIOD_WINDOW frames) makes the
    clip a repeated cycle."""
    seen = min(n_frames, PERIOD_WINDOW)
    return bool(math.isfinite(period_s) and 0 < period_s * fps <= MAX_PERIOD_SHARE * seen)


def bandpass(x: np.ndarray, period_frames: float) -> np.ndarray:
    """(F, D) x with its mean removed, band-passed around the cycle's frequency: smoothed by a
    Gaussian of sigma = P / 2 pi frames minus the same with sigma = P / 2 (the slow part), done
    as one product in the frequency domain (x zero-padded to a power of two at least twice its
    length, so the ends do not wrap onto each other)."""
    x = x - x.mean(axis=0)
    n = 1 << int(np.ceil(np.log2(2 * max(len(x), 1))))
    w = 2 * np.pi * np.fft.rfftfreq(n)                       # rad per frame
    s1 = max(period_frames / (2 * np.pi), 0.5)
    s2 = max(period_frames / 2, 1.0)
    h = np.exp(-0.5 * (w * s1) ** 2) - np.exp(-0.5 * (w * s2) ** 2)
    return np.fft.irfft(np.fft.rfft(x, n=n, axis=0) * h[:, None], n=n, axis=0)[:len(x)]


def analytic(y: np.ndarray) -> np.ndarray:
    """(F,) complex analytic signal of a real signal y (F,) (the Hilbert transform, by FFT)."""
    n = len(y)
    h = np.zeros(n)
    h[0] = 1.0
    if n % 2 == 0:
        h[n // 2] = 1.0
        h[1:n // 2] = 2.0
    else:
        h[1:(n + 1) // 2] = 2.0
    return np.fft.ifft(np.fft.fft(y) * h)


def cycle_plane(x: np.ndarray, period_frames: float) -> np.ndarray:
    """(2, D) the principal plane of B's band-passed deviations x (F, D) (its middle
    PERIOD_WINDOW frames), oriented so that the phase it gives B increases."""
    if len(x) > PERIOD_WINDOW:  # the middle frames hold enough cycles to find the plane
        a = (len(x) - PERIOD_WINDOW) // 2
        x = x[a:a + PERIOD_WINDOW]
    y = bandpass(x, period_frames)
    w, v = np.linalg.eigh(np.einsum("fi,fj->ij", y, y))
    plane = v[:, [-1, -2]].T.copy()
    p = np.einsum("fd,kd->fk", y, plane)
    u = np.unwrap(np.arctan2(p[:, 1], p[:, 0]))
    if u[-1] < u[0]:
        plane[1] = -plane[1]
    return plane


def cycle_phase(x: np.ndarray, plane: np.ndarray, period_frames: float, method: str = "hilbert"
                ) -> tuple[np.ndarray, np.ndarray]:
    """(u (F,) cycles, non-decreasing; rho (F,) the cycle's amplitude) of deviations x (F, D):
    the angle in B's plane (``plane``) or that of the analytic signal of the projection on its
    first axis (``hilbert``)."""
    y = bandpass(np.einsum("fd,kd->fk", x, plane), period_frames)   # linear: project, then filter
    if method == "plane":
        u, rho = np.unwrap(np.arctan2(y[:, 1], y[:, 0])), np.hypot(y[:, 0], y[:, 1])
    else:
        z = analytic(y[:, 0])
        u, rho = np.unwrap(np.angle(z)), np.abs(z)
    return np.maximum.accumulate(u / (2 * np.pi)), rho


def progress(x: np.ndarray) -> np.ndarray:
    """(F,) share of the total pose change reached at each frame of deviations x (F, D), in [0, 1]."""
    step = np.linalg.norm(np.diff(x, axis=0), axis=1)
    c = np.concatenate([[0.0], np.cumsum(step)])
    return c / c[-1] if c[-1] > 0 else np.linspace(0.0, 1.0, len(x))


def period_near(clip: Clip, reference_s: float, *, min_corr: float = 0.3, factor: float = 3.0,
                share: float = 0.8) -> float:
    """The clip's cycle period (seconds) within ``factor`` of ``reference_s``, NaN if none.

    The same autocorrelation as :func:`usdemo.motion.gait.gait_period` (root-relative joint
    velocities in the heading frame): of its peaks between reference / factor and factor x
    reference (at most 2/3 of the clip) with rho >= ``min_corr``, the first (shortest lag) whose
    rho is at least ``share`` of the best one there: multiples of a period correlate about as
    well as the period, and an unconstrained search can take one on a short take (a three-cycle
    turn's emotional take gave 3.46 s against its neutral's 1.12 s), while an emotion can slow a
    gesture a lot (the elderly wave: 1.27 s against 0.48 s).
    """
    if not (math.isfinite(reference_s) and reference_s > 0) or clip.n_frames < 5:
        return math.nan
    clip = window(clip)
    rho = autocorrelation(np.diff(heading_frame_positions(clip), axis=0))
    f = len(rho)
    lo = max(1, int(np.floor(reference_s * clip.fps / factor)))
    hi = min(int(np.ceil(factor * reference_s * clip.fps)), int(np.floor(MAX_PERIOD_SHARE * f)))
    if hi <= lo + 1:
        return math.nan
    peaks = local_maxima(rho[:hi + 1])
    peaks = peaks[(peaks >= lo) & (rho[peaks] >= min_corr)]
    if not len(peaks):
        return math.nan
    p = int(peaks[np.flatnonzero(rho[peaks] >= share * rho[peaks].max())[0]])
    y0, y1, y2 = rho[p - 1], rho[p], rho[min(p + 1, f - 1)]
    den = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / den if den < 0 else 0.0
    return float((p + np.clip(shift, -0.5, 0.5)) / clip.fps)


#: a frame holds a full cycle when its projection's radius is at least this share of the clip's median
GATE_SHARE = 0.5


def gate(rho: np.ndarray) -> np.ndarray:
    """(F,) in [0, 1]: the share of a cycle each frame holds (radius against GATE_SHARE x the median)."""
    ref = GATE_SHARE * float(np.median(rho))
    return np.clip(rho / ref, 0.0, 1.0) if ref > 0 else np.ones_like(rho)


def phase_of(x: np.ndarray, kind: str, plane: np.ndarray, period_frames: float, method: str = "hilbert"
             ) -> tuple[np.ndarray, np.ndarray]:
    """(u (F,), gate (F,)) of flattened deviations x (F, D): a cycle's phase on ``plane`` with
    :func:`gate`, or the progress of a one-off motion (gate 1)."""
    if kind == "cycle":
        u, rho = cycle_phase(x, plane, period_frames, method)
        return u, gate(rho)
    return progress(x), np.ones(len(x))


def period_of(clip: Clip) -> float:
    """The clip's gait period (:func:`usdemo.motion.gait.gait_period`, on its middle
    :data:`PERIOD_WINDOW` frames), seconds; NaN when there is none or the skeleton has no legs to
    find it from."""
    try:
        return gait_period(window(clip))
    except UsdemoError:
        return math.nan
