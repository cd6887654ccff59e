"""The Fourier emotion component of Unuma, Anjyo and Takeuchi (SIGGRAPH 1995), on UsdSkel clips.

estimate(neutral B, emotional E):
  1. find each clip's cycle (:mod:`.period`): the whole clip's, or that of its longest stretch
     that repeats (a wave between raising and lowering the arms); a clip no stretch of which
     repeats (one-shot motion) is refused;
  2. fit per joint a Fourier series of K harmonics over whole cycles (:mod:`.series`) to the
     rotation (as a rotation vector about the joint's mean rotation) and to the translation
     (plus a linear travel term);
  3. bring both to one phase origin (B's: the peak of its largest fundamental; E's: the phase
     at which its fundamentals best match B's, over all joints) and subtract: the emotion component is E's coefficients minus B's, the change
     of mean rotation (posture) and the ratio of the fundamental frequencies (cadence).
apply(component, target T, intensity s):
  T's own series are fitted the same way and the scaled difference added to them; the result
  is resynthesised for T's frame count with T's period divided by ratio**s, and T's residual
  (what its series do not explain: the start and end of a take, a turn) is kept, so that
  s = 0 gives T back to float precision. Where only a stretch of T repeats (a wave between
  raising and lowering the arms, :mod:`.period`), the change (posture, series, travel) is added
  over that stretch and fades out over one cycle on either side (:func:`envelope`), and the
  retiming starts at the stretch.

Component values (first axis J, the component's joints):
  ``delta_posture`` (J, 3)           rotation vector of mean_E * mean_B^-1 (parent frame), rad;
  ``delta_coeffs`` (J, K+1, 2, 3)    rotation series E - B, aligned phase: row 0 (constant, 0),
                                     row k (cos, sin) of harmonic k; rad, joint frame;
  ``delta_translation_coeffs`` (J, K+1, 2, 3)  the same for translations, clip units of B
                                     (row 0 slot 1, the travel velocity, is 0: see speed_ratio);
  ``speed_ratio`` (J,)               |travel velocity of E| / |of B| (1 where either is ~0);
  ``animated_translation`` (J,)      1 where B's or E's translation of the joint varies, else 0;
                                     only those joints get translation changes;
  ``reference_fundamental`` (J, 2, 3)  B's fundamentals (cos, sin) at the phase origin: E and
                                     every target are aligned to them (a least-squares phase over
                                     all joints); a value, so it follows the joints when usdemo
                                     renames and subsets them to the target's.
``frame_ratio`` is the period ratio P_E / P_B (seconds); ``extra`` records the periods, the
periodicity scores, the frequency ratio, the phase reference and the unit.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from usdemo import rotations as rot
from usdemo.clip import Clip
from usdemo.component import EmotionComponent
from usdemo.errors import UsdemoError
from usdemo.params import Param, param_error

from . import series
from .period import Cycle, detect_cycle

NAME = "fourier"
VERSION = "1"

#: the parameters (``--param KEY=VALUE``); the host parses and checks them before estimate/apply
PARAMS: dict[str, Param] = {
    "harmonics": Param(3, "K, harmonics per joint (the constant term is extra; below half the period in "
                          "frames)", minimum=1),
    "cycles": Param(0, "cycles fitted, centred in the clip; 0 = every whole cycle", minimum=0),
    "min_periodicity": Param(0.6, "the lowest autocorrelation peak accepted as a repeating cycle",
                             minimum=-1.0, maximum=1.0),
    "min_period": Param(0.25, "seconds: the shortest cycle searched", minimum=0.0, above=True),
    "max_period": Param(4.0, "seconds: the longest cycle searched (above min_period)", minimum=0.0, above=True),
}

# a translation that moves less than this fraction of the skeleton's height is not animated
_STILL = 1e-6
# a travel speed below this fraction of the skeleton's height per second is standing still
_SLOW = 1e-2


def _check_periods(p: Mapping[str, Any]) -> None:
    """The one check a single parameter's range cannot make: min_period < max_period."""
    if not p["min_period"] < p["max_period"]:
        raise param_error("fourier", "min_period", p["min_period"],
                          f"must be below max_period={p['max_period']!r} (seconds)")


def _fit(clip: Clip, p: Mapping[str, Any], harmonics: int) -> series.SeriesFit:
    cycle: Cycle = detect_cycle(clip, min_period=p["min_period"], max_period=p["max_period"],
                                min_periodicity=p["min_periodicity"])
    if 2 * harmonics >= cycle.period:
        raise UsdemoError(
            f"fourier parameter harmonics={harmonics} is too many for a cycle of "
            f"{cycle.period:.1f} frames (at most {int(np.ceil(cycle.period / 2)) - 1} fit below "
            "the Nyquist frequency)", path=clip.source.path)
    return series.fit(clip, cycle, harmonics, p["cycles"])


def _animated(clip: Clip) -> np.ndarray:
    """(J,) bool: the joint's translation varies over the clip."""
    return np.ptp(clip.translations, axis=0).max(axis=-1) > _STILL * clip.skeleton.height()


def _posture_delta(mean_from: np.ndarray, mean_to: np.ndarray) -> np.ndarray:
    """(J, 3) rotation vectors of mean_to * mean_from^-1, the short way round."""
    d = rot.compose_unit(mean_to, rot.inverse(mean_from))
    d = np.where(d[..., 3:] < 0, -d, d)
    return rot.log(d, keep_sign=True)


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any]) -> EmotionComponent:
    """The Fourier emotion component of the pair (see the module docstring); ``params``: every
    parameter of :data:`PARAMS`, typed (the host resolves them)."""
    p = dict(params)
    _check_periods(p)
    k = p["harmonics"]
    fb = _fit(neutral, p, k)
    fe = _fit(emotional, p, k)
    ref = series.reference_channel(fb.rot_coeffs)
    phi_b = series.phase_of(fb.rot_coeffs, ref)
    ab = series.aligned(fb.rot_coeffs, phi_b)
    reference = ab[:, 1]                                  # B's fundamentals at phase origin
    phi_e = series.phase_to(fe.rot_coeffs, reference)
    if phi_e is None:
        raise UsdemoError("the emotional clip's cycle shares no motion with the neutral's: no phase "
                          "to compare them at", path=emotional.source.path)
    ae = series.aligned(fe.rot_coeffs, phi_e)

    unit = emotional.meters_per_unit / neutral.meters_per_unit   # E's units -> B's
    tb = series.aligned(fb.trans_coeffs, phi_b)
    te = series.aligned(fe.trans_coeffs, phi_e) * unit
    animated = _animated(neutral) | _animated(emotional)
    dt = np.where(animated[:, None, None, None], te - tb, 0.0)
    dt[:, 0, 1] = 0.0

    # travel speed per second, in B's units
    vb = np.linalg.norm(tb[:, 0, 1], axis=-1) * neutral.fps
    ve = np.linalg.norm(te[:, 0, 1], axis=-1) * emotional.fps
    slow = _SLOW * neutral.skeleton.height()
    moving = animated & (vb > slow) & (ve > slow)
    speed_ratio = np.where(moving, ve / np.where(moving, vb, 1.0), 1.0)
    fallbacks = [{"joint": neutral.joints[j], "quantity": "speed_ratio",
                  "reason": f"travel speed below {slow:.3g} units/s in the neutral or emotional clip "
                            "(an in-place cycle): ratio 1 used"}
                 for j in np.flatnonzero(animated & ~moving)]

    period_b = fb.cycle.seconds(neutral.fps)
    period_e = fe.cycle.seconds(emotional.fps)
    extra = {
        "frequency_ratio": period_b / period_e,
        "period_neutral_s": period_b, "period_emotional_s": period_e,
        "periodicity_neutral": fb.cycle.score, "periodicity_emotional": fe.cycle.score,
        "cycles_neutral": (fb.window[1] - 1 - fb.window[0]) / fb.cycle.period,
        "cycles_emotional": (fe.window[1] - 1 - fe.window[0]) / fe.cycle.period,
        "periodic_span_neutral_s": [x / neutral.fps for x in fb.cycle.span(neutral.n_frames)],
        "periodic_span_emotional_s": [x / emotional.fps for x in fe.cycle.span(emotional.n_frames)],
        "phase_joint": neutral.joints[ref[0]], "phase_axis": ref[1],
        "harmonics": k, "meters_per_unit": neutral.meters_per_unit,
    }
    return EmotionComponent(
        estimator=NAME, estimator_version=VERSION, joints=neutral.joints,
        values={"delta_posture": _posture_delta(fb.mean, fe.mean),
                "delta_coeffs": ae - ab,
                "delta_translation_coeffs": dt,
                "speed_ratio": speed_ratio,
                "animated_translation": animated.astype(np.float64),
                "reference_fundamental": reference},
        frame_ratio=period_e / period_b, params=p, fallbacks=fallbacks, extra=extra)


def apply(component: EmotionComponent, target: Clip, intensity: float,
          params: Mapping[str, Any]) -> Clip:
    """``target`` with ``intensity`` times the component added (see the module docstring).

    Joints of the component missing from the target are ignored; target joints the component
    does not name are left as they are. The output has the target's frame count and fps.
    """
    p = dict(params)
    _check_periods(p)
    s = float(intensity)
    dc = component.value("delta_coeffs")
    k = dc.shape[1] - 1
    comp_idx, tgt_idx = [], []
    for ci, name in enumerate(component.joints):
        if name in target.joints:
            comp_idx.append(ci)
            tgt_idx.append(target.joints.index(name))
    if not tgt_idx:
        raise UsdemoError("the target shares no joint with the fourier component "
                          f"(component joints: {', '.join(component.joints[:6])}, ...)",
                          path=target.source.path)
    ci, ti = np.array(comp_idx), np.array(tgt_idx)
    ft = _fit(target, p, k)
    phi = series.phase_to(ft.rot_coeffs[ti], component.value("reference_fundamental")[ci])
    if phi is None:
        raise UsdemoError("the target's cycle shares no motion with the component's joints: no phase "
                          "to add the component at", path=target.source.path)
    ratio = float(component.extra.get("frequency_ratio", 1.0)) ** s
    frames = np.arange(target.n_frames, dtype=np.float64)
    start, stop = ft.cycle.span(target.n_frames)
    u_t = ft.omega * frames - phi
    # retimed from where T starts to repeat
    u_o = u_t if ratio == 1.0 else ft.omega * ratio * (frames - start) + ft.omega * start - phi
    weight = envelope(target.n_frames, start, stop, ft.cycle.period)

    at = series.aligned(ft.rot_coeffs, phi)[ti]
    ao = at + s * dc[ci]
    change = series.synthesize(ao, u_o) - series.synthesize(at, u_t)
    delta_posture = s * component.value("delta_posture")[ci]
    q = np.array(target.rotations)
    if weight is None:  # the whole target repeats
        tangent_o = ft.rot_tangent[:, ti] + change
        mean_o = rot.compose_unit(rot.exp(delta_posture), ft.mean[ti])[None]
    else:  # only a stretch of it: the change fades out over a cycle on either side
        tangent_o = ft.rot_tangent[:, ti] + weight[:, None, None] * change
        mean_o = rot.compose_unit(rot.exp(weight[:, None, None] * delta_posture[None]), ft.mean[ti][None])
    q[:, ti] = rot.compose_unit(mean_o, rot.exp(tangent_o))
    q = rot.make_continuous(rot.normalize(q), axis=0)

    t = np.array(target.translations)
    moved = component.value("animated_translation")[ci] > 0.5
    if np.any(moved):
        cm, tm = ci[moved], ti[moved]
        unit = float(component.extra.get("meters_per_unit", target.meters_per_unit)) / target.meters_per_unit
        tt = series.aligned(ft.trans_coeffs, phi)[tm]
        to = tt + s * unit * component.value("delta_translation_coeffs")[cm]
        to[:, 0, 1] = tt[:, 0, 1] * component.value("speed_ratio")[cm, None] ** s
        moved_change = series.synthesize(to, u_o, frames) - series.synthesize(tt, u_t, frames)
        t[:, tm] += moved_change if weight is None else weight[:, None, None] * moved_change
    return target.replace(rotations=q, translations=t)


def envelope(n_frames: int, start: int, stop: int, period: float) -> np.ndarray | None:
    """(F,) weight of the periodic change: 1 over the frames [start, stop) that repeat, falling to 0
    by a raised cosine over one period on either side; None when the stretch is the whole clip."""
    if start <= 0 and stop >= n_frames:
        return None
    i = np.arange(n_frames, dtype=np.float64)
    outside = np.maximum(start - i, i - (stop - 1)).clip(min=0.0) / max(period, 1.0)
    return np.where(outside < 1.0, 0.5 * (1.0 + np.cos(np.pi * np.minimum(outside, 1.0))), 0.0)

