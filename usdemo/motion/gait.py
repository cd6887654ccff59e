"""Gait cycle period of a clip, from the autocorrelation of its pose velocities.

Gait period from autocorrelation. The signal x_t (F-1, D) is the frame-to-frame velocity of
the root-relative joint positions in the heading frame
(:func:`usdemo.motion.heading.heading_frame_positions`), each channel with its mean removed.
Velocities, not positions: real takes start and stop (Bandai dataset-2 walks accelerate from
standstill), and the slow trend of the positions would swamp the cycle. The normalised
autocorrelation at lag k (overlap-normalised, so a lag is not penalised for its shorter
overlap) is

    rho(k) = sum_t <x_t, x_t+k> / sqrt( sum_t |x_t|^2 * sum_t |x_t+k|^2 )   t = 0 .. F-1-k

computed for every lag at once (numerator by FFT, denominators by cumulative sums). The
period is the lag of the first local maximum of rho within 10 % of the highest one (multiples
of the period correlate about as well), with rho >= ``min_corr``, between ``min_period`` seconds
and 2/3 of the clip (so at least 1.5 cycles were seen), refined to a fraction of a frame by a
parabola through the peak and its neighbours. A full gait cycle (left and right step)
correlates far better than a half cycle because left and right differ (on Bandai data the
half-cycle lag even correlates negatively), so the period found is the stride.

A clip too short for 1.5 cycles but whose last pose matches its first (an in-place loop, such
as the Bandai dataset-1 ``run_normal_001``) is one cycle: the period is its length,
F / fps. Otherwise the period is NaN.
"""
from __future__ import annotations

import numpy as np

from ..clip import Clip
from .heading import heading_frame_positions

#: a loop closes when the first and last poses differ by less than this share of the motion's spread
LOOP_TOLERANCE = 0.15


def autocorrelation(x: np.ndarray) -> np.ndarray:
    """(F,) overlap-normalised autocorrelation rho(k), k = 0 .. F-1, of signal x (F, D)."""
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    x = x - x.mean(axis=0)
    f = len(x)
    n = 1 << int(np.ceil(np.log2(2 * f)))
    spec = np.fft.rfft(x, n=n, axis=0)
    num = np.fft.irfft(np.sum(np.abs(spec) ** 2, axis=1), n=n)[:f]
    e = np.sum(x ** 2, axis=1)
    c = np.concatenate([[0.0], np.cumsum(e)])
    k = np.arange(f)
    head = c[f - k]            # sum of e[0 : F-k]
    tail = c[f] - c[k]         # sum of e[k : F]
    den = np.sqrt(head * tail)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of x (N,): samples higher than both neighbours, a flat top
    counted once at its middle (rounded down), the two ends never.

    What ``scipy.signal.find_peaks(x)`` without options returns, without importing
    scipy.signal for this one function.
    """
    x = np.asarray(x, dtype=np.float64)
    d = np.diff(x)
    change = np.flatnonzero(d)               # steps that go up or down (plateaus skipped)
    up = d[change] > 0
    k = np.flatnonzero(up[:-1] & ~up[1:])    # an up step followed by a down step
    return (change[k] + 1 + change[k + 1]) // 2


def gait_period(clip: Clip, *, min_period: float = 0.3, min_corr: float = 0.5) -> float:
    """Gait cycle period in seconds (NaN when no cycle is found); see the module docstring."""
    x = heading_frame_positions(clip)
    f = clip.n_frames
    if f >= 5:
        rho = autocorrelation(np.diff(x, axis=0))
        f -= 1
        lo = max(1, int(np.ceil(min_period * clip.fps)))
        hi = int(np.floor(2 * f / 3))
        if hi > lo + 1:
            peaks = local_maxima(rho[:hi + 1])
            peaks = peaks[(peaks >= lo) & (rho[peaks] >= min_corr)]
            if len(peaks):
                # multiples of the period correlate as well as the period itself: take the first
                # peak within 10 % of the best
                p = int(peaks[np.nonzero(rho[peaks] >= 0.9 * rho[peaks].max())[0][0]])
                y0, y1, y2 = rho[p - 1], rho[p], rho[min(p + 1, f - 1)]
                den = y0 - 2 * y1 + y2
                shift = 0.5 * (y0 - y2) / den if den < 0 else 0.0
                return float((p + np.clip(shift, -0.5, 0.5)) / clip.fps)
    if clip.n_frames >= 4 and _is_loop(x):
        return float(clip.n_frames / clip.fps)
    return float("nan")


def _is_loop(x: np.ndarray) -> bool:
    x = x.reshape(len(x), -1)
    spread = np.sqrt(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=1)))
    gap = np.linalg.norm(x[-1] - x[0])
    # compare with a typical frame-to-frame step too: the loop may omit the closing frame
    step = np.median(np.linalg.norm(np.diff(x, axis=0), axis=1))
    return bool(spread > 0 and gap <= max(LOOP_TOLERANCE * spread, 1.5 * step))
