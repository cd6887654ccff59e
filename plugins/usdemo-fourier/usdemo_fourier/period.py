"""Finding the cycle of a periodic clip: the lag at which the whole pose repeats best.

The signal is the frame-to-frame change of every joint's rotation vector about its mean rotation
(:mod:`.tangent`), each channel detrended, stacked into one (F - 1, 3J) series so that the joints
that move most weigh most. Changes, not poses: a slow excursion (a turn, lifting the arms before
waving them, standing before the first step) is a large, smooth bump in the poses whose own
autocorrelation pulls the peak off the cycle (a turning walk reported two or three strides, a
wave a period 15 % short); in the changes it is small, and frames at rest are zero. Its
normalised autocorrelation

    r(L) = sum_t <x_t, x_{t+L}> / sqrt(sum_t |x_t|^2 * sum_t |x_{t+L}|^2)    (t over the overlap)

is 1 at a lag where the pose repeats exactly. The period is the first local maximum of r whose
height is at least ``PEAK_FRACTION`` of the highest one in the search range (so that a clip
with three strides does not report two strides as its cycle, and a walk reports a full stride,
left and right steps, because the half stride pairs the left leg with the right), refined to a
fraction of a frame by a parabola through the peak and its neighbours, then to the period
whose Fourier series fits the signal best (:func:`refine`). The cycle's stretch then ends where
repetition does (:func:`repeating_stretch`): frames at rest before and after, and one-off moves
(lifting the arms), are not part of it.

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
#: a periodic stretch inside a clip must hold this many cycles (the whole clip: 1.5); more than
#: the whole clip's, because the best of many stretches is taken
SPAN_CYCLES = 2.0
#: stretch boundaries are searched every 1/SPAN_GRID of the clip
SPAN_GRID = 16
#: a window of one period belongs to the stretch when it repeats with this fraction of
#: min_periodicity: one period is a noisy estimate (an exhausted walk dips to 0.4 in places)
LOCAL_FRACTION = 0.5
#: harmonics of the least-squares period refinement
REFINE_HARMONICS = 4


@dataclass(frozen=True)
class Cycle:
    """A detected cycle: ``period`` in frames (fractional), ``score`` = r(period) in [-1, 1].

    ``start``, ``stop``: the frames [start, stop) that repeat with this period; ``stop`` None
    means to the clip's end (the whole clip repeats, or it is one loop).
    """

    period: float
    score: float
    start: int = 0
    stop: int | None = None

    def span(self, n_frames: int) -> tuple[int, int]:
        """(start, stop) frames of the periodic stretch in a clip of ``n_frames``."""
        return self.start, n_frames if self.stop is None else self.stop

    def seconds(self, fps: float) -> float:
        return self.period / fps


def pose_signal(clip: Clip) -> np.ndarray:
    """(F, 3J) rotation vectors of every joint about its mean rotation, radians."""
    q = np.asarray(clip.rotations)
    mean = tangent.karcher_mean(q, iterations=1)
    return tangent.relative(q, mean).reshape(clip.n_frames, -1)


def change_signal(x: np.ndarray) -> np.ndarray:
    """(F - 1, C) frame-to-frame change of the pose signal x (F, C), radians per frame."""
    return np.diff(x, axis=0)


def repeating_stretch(v: np.ndarray, cycle: Cycle, min_cycles: float, min_periodicity: float) -> Cycle:
    """``cycle`` with its stretch cut to the frames that repeat with its period.

    v: the (F - 1, C) change signal. For every window of one period P in the cycle's stretch,
    the correlation of its changes with those one period later (as r(P), on the window alone);
    the stretch becomes the longest run of windows at ``min_periodicity`` or more, from its first
    window's start to its last's end one period later. Frames at rest (no change to correlate)
    and one-off moves (lifting the arms before waving them) drop out. Unchanged if the run holds
    fewer than ``min_cycles`` cycles; else the period is refined again over the new stretch.
    """
    n = v.shape[0] + 1
    a, b = cycle.span(n)
    lag = int(round(cycle.period))
    seg = v[a:b - 1]
    m = len(seg) - lag
    if lag < 1 or m < lag:
        return cycle
    box = np.ones(lag)
    num = np.convolve(np.sum(seg[:m] * seg[lag:], axis=1), box, mode="valid")
    den = np.sqrt(np.convolve(np.sum(seg[:m] ** 2, axis=1), box, mode="valid")
                  * np.convolve(np.sum(seg[lag:] ** 2, axis=1), box, mode="valid"))
    ok = np.divide(num, den, out=np.zeros_like(num), where=den > 1e-300) >= min_periodicity
    if not ok.any():
        return cycle
    # the longest run of True in ok
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    starts, stops = edges[0::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    first = a + int(starts[k])
    stop = min(b, a + int(stops[k]) - 1 + 2 * lag + 1)   # window i covers changes i .. i + 2 lag - 1
    if stop - 1 - first < min_cycles * cycle.period or (first, stop) == (a, b):
        return cycle
    # the period again, from the stretch alone (the rest around it biased the fit)
    return Cycle(period=refine(detrend(v[first:stop - 1]), cycle.period), score=cycle.score, start=first,
                 stop=None if stop >= n else stop)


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
    (under 1.5 cycles) or without a repeat is accepted if it is one loop (:func:`single_loop`),
    else if a stretch of it repeats (:func:`periodic_span`).
    """
    where = clip.source.path
    x = pose_signal(clip)
    if not np.any(np.abs(x) > 1e-9):
        raise InputError("clip is not periodic: no joint rotates (a static pose); the fourier "
                         "estimator needs cyclic motion", path=where)
    v = change_signal(x)
    try:
        whole_cycle = _repeating_cycle(clip, detrend(v), min_period=min_period, max_period=max_period,
                                       min_periodicity=min_periodicity)
        return repeating_stretch(v, whole_cycle, 1.5, LOCAL_FRACTION * min_periodicity)
    except InputError as whole:
        loop = single_loop(x, clip.fps, min_period=min_period, max_period=max_period)
        if loop is not None:
            return loop
        found, best = periodic_span(v, clip.fps, min_period=min_period, max_period=max_period,
                                    min_periodicity=min_periodicity)
        if found is not None:
            return repeating_stretch(v, found, SPAN_CYCLES, LOCAL_FRACTION * min_periodicity)
        fps = clip.fps
        if best is None:
            stretch = (f"no stretch of it holding {SPAN_CYCLES:g} cycles of {min_period:g}-{max_period:g} s "
                       "has an autocorrelation peak")
        else:
            stretch = (f"the best repeat of any stretch holding {SPAN_CYCLES:g} cycles is {best.period:.0f} "
                       f"frames ({best.period / fps:.3g} s) over {best.start / fps:.3g}-{best.stop / fps:.3g} s, "
                       f"with correlation {best.score:.2f}, below min_periodicity {min_periodicity:g}")
        raise InputError(f"clip is not periodic: neither the whole clip nor any stretch of it repeats "
                         f"({clip.n_frames} frames, {clip.duration:.3g} s; whole clip: {_reason(whole)}; "
                         f"{stretch}); the fourier estimator needs a cyclic motion (a gait, a wave), use "
                         "variance-bbox for one-shot motion", path=where) from None


def _reason(exc: InputError) -> str:
    """The whole-clip refusal's reason, without its file name and advice."""
    text = exc.message.split("; the fourier estimator")[0].split("; give it")[0]
    return text.removeprefix("clip is not periodic enough for the fourier estimator: ") \
        .removeprefix("clip is not periodic: ")


def _first_peak(r: np.ndarray, lo: int, hi: int) -> tuple[int, float] | None:
    """(lag, r(lag)) of the period chosen from r over lags lo..hi (see the module docstring)."""
    seg = r[lo - 1:hi + 2]
    inner = np.arange(1, len(seg) - 1)
    peaks = inner[(seg[inner] >= seg[inner - 1]) & (seg[inner] > seg[inner + 1])]
    if len(peaks) == 0:
        return None
    best = float(seg[peaks].max())
    chosen = int(peaks[np.argmax(seg[peaks] >= PEAK_FRACTION * best)])
    return chosen + lo - 1, float(seg[chosen])


def _sub_frame(r: np.ndarray, lag: int) -> float:
    """The lag refined to a fraction of a frame by a parabola through r's peak and neighbours."""
    a, b, c = r[lag - 1], r[lag], r[lag + 1]
    curve = a - 2 * b + c
    delta = 0.5 * (a - c) / curve if curve < 0 else 0.0
    return float(lag + np.clip(delta, -0.5, 0.5))


def periodic_span(x: np.ndarray, fps: float, *, min_period: float, max_period: float,
                  min_periodicity: float) -> tuple[Cycle | None, Cycle | None]:
    """The longest stretch of the signal x (F, C) that repeats, and the best stretch tried.

    Stretches [a, b) with a, b on a grid of ``SPAN_GRID`` steps over the clip, longest first,
    each detrended on its own; a stretch repeats when its autocorrelation's chosen peak (lag at
    most (b - a - 1) / ``SPAN_CYCLES``) reaches ``min_periodicity``. Of equally long ones the
    best score wins. Returns (the cycle with its stretch, or None; the highest-scoring stretch
    tried, for the refusal's numbers, or None if no stretch had a peak). O(SPAN_GRID^2) FFTs of
    at most F frames, and only for clips whose whole does not repeat.
    """
    f = x.shape[0]
    lo = max(2, int(np.floor(min_period * fps)))
    step = max(1, int(np.ceil(f / SPAN_GRID)))
    edges = sorted({*range(0, f, step), f})
    pairs = sorted(((a, b) for a in edges for b in edges if b > a), key=lambda ab: ab[0] - ab[1])
    best: Cycle | None = None
    found: Cycle | None = None
    found_r: np.ndarray | None = None
    for a, b in pairs:
        n = b - a
        if found is not None and n < found.stop - found.start:
            break  # every longer stretch has been tried
        hi = min(int(np.ceil(max_period * fps)), int(np.floor((n - 1) / SPAN_CYCLES)))
        if hi < lo + 1:
            continue
        seg = detrend(x[a:b])
        r = autocorrelation(seg)
        peak = _first_peak(r, lo, hi)
        if peak is None:
            continue
        lag, score = peak
        if best is None or score > best.score:
            best = Cycle(period=float(lag), score=score, start=a, stop=b)
        if score >= min_periodicity and (found is None or score > found.score):
            found, found_r = Cycle(period=float(lag), score=score, start=a, stop=b), r
    if found is None:
        return None, best
    seg = detrend(x[found.start:found.stop])
    # x has one row per frame or per change between frames: a stretch to its end is "to the end"
    return Cycle(period=refine(seg, _sub_frame(found_r, int(found.period))), score=found.score,
                 start=found.start, stop=None if found.stop >= f else found.stop), best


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
    peak = _first_peak(r, lo, hi)
    if peak is None:
        raise InputError(f"clip is not periodic: its pose never repeats (no autocorrelation peak) "
                         f"with a period of {span}; the fourier estimator needs cyclic motion "
                         "(walk, run), use variance-bbox for non-periodic motion", path=where)
    lag, score = peak
    if score < min_periodicity:
        raise InputError(
            f"clip is not periodic: the best cycle found in {span} ({lag} frames, {lag / fps:.3g} s) repeats "
            f"with correlation {score:.2f}, below min_periodicity {min_periodicity:g}; the fourier "
            "estimator needs cyclic motion (walk, run), use variance-bbox for non-periodic motion",
            path=where)
    return Cycle(period=refine(x, _sub_frame(r, lag)), score=score)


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
