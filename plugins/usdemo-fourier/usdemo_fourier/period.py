"""Finding the cycle of a periodic clip: the lag at which the whole pose repeats best.

The signal is every joint's rotation vector about its mean rotation (:mod:`.tangent`), each
channel detrended (a slow turn of the root is not a cycle), stacked into one (F, 3J) series
so that the joints that move most weigh most. Its normalised autocorrelation

    r(L) = sum_t <x_t, x_{t+L}> / sqrt(sum_t |x_t|^2 * sum_t |x_{t+L}|^2)    (t over the overlap)

is 1 at a lag where the pose repeats exactly. The period is the first local maximum of r whose
height is at least ``PEAK_FRACTION`` of the highest one in the search range (so that a clip
with three strides does not report two strides as its cycle, and a walk reports a full stride,
left and right steps, because the half stride pairs the left leg with the right), refined to a
fraction of a frame by a parabola through the peak and its neighbours, then to the period
whose Fourier series fits the signal best (:func:`refine`).

A lag is searched only while the overlap holds at least half a cycle more than one cycle
(``L <= 2 (F - 1) / 3``): a clip must hold 1.5 cycles for its period to be measured that way.
A shorter clip is accepted when it is exactly one loop (an in-place game cycle whose last pose
returns to its first, see :func:`single_loop`). Anything else is refused with an InputError
that says the clip is not periodic.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usdemo.clip import Clip
from usdemo.errors import InputError

from . import tangent

PEAK_FRACTION = 0.85
#: harmonics of the least-squares period refinement
REFINE_HARMONICS = 4


@dataclass(frozen=True)
class Cycle:
    """A detected cycle: ``period`` in frames (fractional), ``score`` = r(period) in [-1, 1]."""

    period: float
    score: float

    def seconds(self, fps: float) -> float:
        return self.period / fps


def pose_signal(clip: Clip) -> np.ndarray:
    """(F, 3J) rotation vectors of every joint about its mean rotation, radians."""
    q = np.asarray(clip.rotations)
    mean = tangent.karcher_mean(q, iterations=1)
    return tangent.relative(q, mean).reshape(clip.n_frames, -1)


def detrend(x: np.ndarray) -> np.ndarray:
    """x (F, C) minus each channel's least-squares line."""
    t = np.arange(x.shape[0], dtype=np.float64)
    t -= t.mean()
    tt = float(t @ t)
    slope = (t @ x) / tt if tt > 0 else np.zeros(x.shape[1])
    return x - x.mean(axis=0) - t[:, None] * slope


def autocorrelation(x: np.ndarray) -> np.ndarray:
    """Normalised autocorrelation r(L), L = 0..F-1, of a multichannel series x (F, C)."""
    f = x.shape[0]
    n = 1 << int(np.ceil(np.log2(2 * f)))
    spec = np.fft.rfft(x, n=n, axis=0)
    num = np.fft.irfft(np.sum(np.abs(spec) ** 2, axis=1), n=n)[:f]
    energy = np.concatenate([[0.0], np.cumsum(np.sum(x * x, axis=1))])
    lags = np.arange(f)
    head = energy[f - lags]               # sum of |x_t|^2 for t < F - L
    tail = energy[f] - energy[lags]       # sum of |x_t|^2 for t >= L
    den = np.sqrt(head * tail)
    return np.divide(num, den, out=np.zeros(f), where=den > 1e-300)


def single_loop(x: np.ndarray, fps: float, *, min_period: float, max_period: float) -> Cycle | None:
    """The cycle of a clip that holds exactly one loop (a game-style in-place cycle), or None.

    x: the (F, C) pose signal. A loop ends where it began: the last pose is within one median
    frame-to-frame step of the first, and the motion is moving at both ends (so a bow or a
    kick that starts and ends standing still is not a loop). The period is F - 1 frames plus
    the remaining gap in steps (a file whose last frame repeats its first has period F - 1);
    the score is 1 - gap / step.
    """
    f = x.shape[0]
    if f < 5 or not min_period * fps <= f - 1 <= max_period * fps:
        return None
    steps = np.linalg.norm(np.diff(x, axis=0), axis=1)
    step = float(np.median(steps))
    gap = float(np.linalg.norm(x[-1] - x[0]))
    if step <= 0 or gap > step or min(steps[:2].mean(), steps[-2:].mean()) < 0.5 * step:
        return None
    return Cycle(period=(f - 1) + gap / step, score=1.0 - gap / step)


def detect_cycle(clip: Clip, *, min_period: float, max_period: float,
                 min_periodicity: float) -> Cycle:
    """The clip's cycle, or an InputError saying the clip is not periodic.

    min_period, max_period: the search range in seconds. min_periodicity: the lowest r(L)
    accepted as a repeat (1 = exact repetition). A clip too short for the autocorrelation
    (under 1.5 cycles) or without a repeat is accepted if it is one loop (:func:`single_loop`).
    """
    where = clip.source.path
    x = pose_signal(clip)
    if not np.any(np.abs(x) > 1e-9):
        raise InputError("clip is not periodic: no joint rotates (a static pose); the fourier "
                         "estimator needs cyclic motion", path=where)
    try:
        return _repeating_cycle(clip, detrend(x), min_period=min_period, max_period=max_period,
                                min_periodicity=min_periodicity)
    except InputError:
        loop = single_loop(x, clip.fps, min_period=min_period, max_period=max_period)
        if loop is None:
            raise
        return loop


def _repeating_cycle(clip: Clip, x: np.ndarray, *, min_period: float, max_period: float,
                     min_periodicity: float) -> Cycle:
    fps = clip.fps
    where = clip.source.path
    lo = max(2, int(np.floor(min_period * fps)))
    by_length = int(np.floor(2 * (clip.n_frames - 1) / 3))
    hi = min(int(np.ceil(max_period * fps)), by_length)
    span = f"{min_period:g}-{max_period:g} s"
    if hi == by_length:
        # the clip's length, not max_period, ends the search: say so, a longer cycle may exist
        span = (f"{min_period:g}-{hi / fps:.3g} s (a cycle must repeat 1.5 times within the clip's "
                f"{clip.duration:.3g} s)")
    if hi < lo + 1:
        if by_length < lo + 1:  # too short for even the shortest cycle searched
            span = f"even the shortest period searched (min_period {min_period:g} s)"
        raise InputError(
            f"clip is not periodic enough for the fourier estimator: its {clip.n_frames} frames "
            f"({clip.duration:.3g} s) cannot hold 1.5 cycles of {span} and are not one loop (the "
            "last pose does not return to the first); give it a cyclic motion (walk, run), or use "
            "an estimator for non-periodic motion (variance-bbox)", path=where)
    r = autocorrelation(x)
    seg = r[lo - 1:hi + 2]
    inner = np.arange(1, len(seg) - 1)
    peaks = inner[(seg[inner] >= seg[inner - 1]) & (seg[inner] > seg[inner + 1])]
    if len(peaks) == 0:
        raise InputError(f"clip is not periodic: its pose never repeats (no autocorrelation peak) "
                         f"with a period of {span}; the fourier estimator needs cyclic motion "
                         "(walk, run), use variance-bbox for non-periodic motion", path=where)
    best = float(seg[peaks].max())
    chosen = int(peaks[np.argmax(seg[peaks] >= PEAK_FRACTION * best)])
    score = float(seg[chosen])
    lag = chosen + lo - 1
    if score < min_periodicity:
        raise InputError(
            f"clip is not periodic: the best cycle found in {span} ({lag} frames, {lag / fps:.3g} s) repeats "
            f"with correlation {score:.2f}, below min_periodicity {min_periodicity:g}; the fourier "
            "estimator needs cyclic motion (walk, run), use variance-bbox for non-periodic motion",
            path=where)
    a, b, c = seg[chosen - 1], seg[chosen], seg[chosen + 1]
    curve = a - 2 * b + c
    delta = 0.5 * (a - c) / curve if curve < 0 else 0.0
    return Cycle(period=refine(x, float(lag + np.clip(delta, -0.5, 0.5))), score=score)


def refine(x: np.ndarray, period: float, harmonics: int = REFINE_HARMONICS) -> float:
    """The period near ``period`` (frames) whose Fourier series of ``harmonics`` fits x (F, C) best.

    The autocorrelation peak is good to ~0.1 %; over many cycles that drifts the phase by
    degrees, so the period is refined to the least-squares optimum of the series itself (the
    residual of an [1, t, cos k w t, sin k w t] fit, minimised over w within +-half a frame).
    """
    f = x.shape[0]
    t = np.arange(f, dtype=np.float64)
    t_c = (t - t.mean()) / max(1.0, f)     # a well-scaled trend column
    k = np.arange(1, harmonics + 1)
    from scipy import optimize  # imported on use: it costs start-up time of every command

    total = float(np.sum(x * x))

    def residual(p: float) -> float:
        # |x|^2 minus what the least-squares fit explains, from the normal equations: the
        # design has 2K + 2 columns, so this costs O(F C K), not an SVD of the data
        arg = (2.0 * np.pi / p) * t[:, None] * k[None, :]
        design = np.hstack([np.ones((f, 1)), t_c[:, None], np.cos(arg), np.sin(arg)])
        dtx = design.T @ x
        gram = design.T @ design
        try:
            coef = np.linalg.solve(gram, dtx)
        except np.linalg.LinAlgError:
            coef = np.linalg.lstsq(gram, dtx, rcond=None)[0]
        return total - float(np.sum(coef * dtx))

    lo, hi = period - 0.5, period + 0.5
    res = optimize.minimize_scalar(residual, bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-5 * period})
    return float(res.x) if res.success and res.fun <= residual(period) else period
