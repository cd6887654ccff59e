"""The frame grid a SkelAnimation is read on, and the timing facts reported with it.

USD times are *time codes*; ``timeCodesPerSecond`` (tcps) says how many make a second and
``framesPerSecond`` (fps) is only the playback rate a viewer uses. The two can disagree
(BrainStem.usdz: tcps 37, fps 24), sample times can be fractional, and exporters that
accumulate float steps leave time codes that drift away from integers (the Unity Elephant:
``1.00000005 * k``). A :class:`~usdemo.clip.Clip` has one uniform frame rate, so the reader
decides a grid:

``authored``
    The union of the authored sample times of translations/rotations/scales, when it is
    *regular* (every time within :data:`JITTER_TOLERANCE` of a frame step of the fitted
    uniform grid) and *dense* (the step is at most one stage frame, ``tcps / fps`` time codes).
    The clip keeps exactly the authored samples; its ``fps`` is ``tcps / step``, snapped when
    within 1e-5 relative to ``tcps`` itself (one sample per time code reads back at exactly the
    rate the layer declares), else to a "nice" rate (NTSC ``k * 1000 / 1001``, or 3 decimals).
``regular``
    Otherwise (sparse keys, different key times per attribute, irregular times): one frame per
    stage frame, ``tcps / fps`` time codes apart, from the first authored time until the last
    one is covered; values are what USD interpolates there. The clip's ``fps`` is the stage's.
``static``
    No time samples (defaults only) or a single one: one frame.

All times are time codes (float64); frame ``f`` of the clip is at ``times[f]``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError

#: Largest distance, in frame steps, of an authored time from the fitted uniform grid for the
#: grid to count as regular (BrainStem's float-rounded times are off by up to 0.2%).
JITTER_TOLERANCE = 0.05
#: Relative distance within which a frame rate is snapped to a nice value.
SNAP_TOLERANCE = 1e-5
#: Refuse to expand sparse keys into more frames than this (a key at 0 and one at 1e9).
MAX_FRAMES = 10_000_000


@dataclass(frozen=True)
class FrameGrid:
    """times: (F,) time codes of the clip's frames; fps: clip frames per second;
    kind: ``"authored"``, ``"regular"`` or ``"static"``; facts: JSON-able timing report."""

    times: np.ndarray
    fps: float
    kind: str
    facts: dict[str, Any] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(len(self.times))


def snap_rate(rate: float, declared: float | None = None) -> float:
    """``rate`` snapped, when within :data:`SNAP_TOLERANCE` relative, to the ``declared`` rate
    (the stage's timeCodesPerSecond: a layer that says 30.00003 or 23.976 is read at exactly
    that), else to an NTSC rate (``k*1000/1001``), else to 3 decimals; unchanged otherwise."""
    candidates = [round(rate, 3)]
    k = round(rate * 1001 / 1000)
    if k > 0:
        candidates.insert(0, k * 1000 / 1001)
    if declared is not None:
        candidates.insert(0, float(declared))
    for c in candidates:
        if c > 0 and abs(c - rate) <= SNAP_TOLERANCE * rate:
            return float(c)
    return float(rate)


def check_rates(time_codes_per_second: float, frames_per_second: float) -> tuple[float, float]:
    """(tcps, fps) as floats; InputError unless both are finite and positive (USD refuses a
    zero framesPerSecond when it parses a layer, but not a zero or negative timeCodesPerSecond)."""
    out = []
    for name, value in (("timeCodesPerSecond", time_codes_per_second),
                        ("framesPerSecond", frames_per_second)):
        value = float(value)
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"the stage's {name} is {value:g}; expected a positive number "
                             "(time codes or frames per second)")
        out.append(value)
    return out[0], out[1]


def _regular_step(times: np.ndarray) -> tuple[float, float] | None:
    """(step, max deviation in steps) of the least-squares uniform grid through ``times``,
    or None when some time is further than JITTER_TOLERANCE steps from it."""
    n = len(times)
    k = np.arange(n, dtype=np.float64)
    step, t0 = np.polyfit(k, times, 1)
    if step <= 0:
        return None
    dev = float(np.max(np.abs(times - (t0 + k * step)))) / step
    if dev > JITTER_TOLERANCE:
        return None
    # steps between neighbours must also be near-uniform (rules out a missing sample whose
    # neighbours happen to fit the line)
    d = np.diff(times)
    if np.max(np.abs(d - step)) > 2 * JITTER_TOLERANCE * step:
        return None
    return float(step), dev


def decide_grid(sample_times: Sequence[np.ndarray], *, time_codes_per_second: float,
                frames_per_second: float, start_time_code: float | None = None,
                end_time_code: float | None = None) -> FrameGrid:
    """The frame grid for attributes whose authored sample times are ``sample_times``.

    sample_times: one (n_i,) array of time codes per attribute that has time samples (empty
    sequence when all are defaults). Stage start/end time codes are only reported. InputError
    when a rate is not positive (:func:`check_rates`) or sparse keys would make more than
    :data:`MAX_FRAMES` frames.
    """
    tcps, stage_fps = check_rates(time_codes_per_second, frames_per_second)
    frame_codes = tcps / stage_fps  # time codes in one stage frame
    facts: dict[str, Any] = {
        "time_codes_per_second": tcps,
        "frames_per_second": stage_fps,
        "rates_disagree": not math.isclose(tcps, stage_fps, rel_tol=1e-9),
        "stage_start_time_code": start_time_code,
        "stage_end_time_code": end_time_code,
    }
    arrays = [np.asarray(t, dtype=np.float64) for t in sample_times if len(t)]
    union = np.unique(np.concatenate(arrays)) if arrays else np.zeros(0)
    facts["authored_times"] = int(len(union))
    facts["per_attribute_times_differ"] = any(
        len(a) != len(union) or not np.array_equal(a, union) for a in arrays)
    if len(union):
        frac = np.abs(union - np.round(union))
        facts["fractional_time_codes"] = bool(np.any(frac > 1e-9))
        facts["max_time_code_drift"] = float(np.max(frac))
        facts["first_time_code"] = float(union[0])
        facts["last_time_code"] = float(union[-1])

    if len(union) <= 1:
        t = union if len(union) else np.array([start_time_code if start_time_code is not None
                                               else 0.0])
        facts.update(grid="static", frames=1, frame_step_time_codes=None, clip_fps=stage_fps,
                     sampled_at="default" if not len(union) else "single sample")
        return FrameGrid(times=t.astype(np.float64), fps=stage_fps, kind="static", facts=facts)

    reg = _regular_step(union)
    if reg is not None and reg[0] <= frame_codes * (1 + 1e-6):
        step, dev = reg
        fps = snap_rate(tcps / step, declared=tcps)
        facts.update(grid="authored", frames=int(len(union)), frame_step_time_codes=step,
                     max_time_jitter_frames=dev, clip_fps=fps, sampled_at="authored sample times")
        return FrameGrid(times=union, fps=fps, kind="authored", facts=facts)

    span = float(union[-1] - union[0])
    n = int(math.ceil(span / frame_codes - 1e-6)) + 1
    if n > MAX_FRAMES:
        raise InputError(f"keys from time code {union[0]:g} to {union[-1]:g} would make {n} frames at "
                         f"{stage_fps:g} fps; refusing more than {MAX_FRAMES}")
    times = union[0] + np.arange(n, dtype=np.float64) * frame_codes
    on_grid = np.abs((union - union[0]) / frame_codes - np.round((union - union[0]) / frame_codes)) < 1e-6
    facts.update(grid="regular", frames=n, frame_step_time_codes=frame_codes, clip_fps=stage_fps,
                 keys_between_frames=int(np.count_nonzero(~on_grid)),
                 sampled_at="USD interpolation at each stage frame")
    return FrameGrid(times=times, fps=stage_fps, kind="regular", facts=facts)
