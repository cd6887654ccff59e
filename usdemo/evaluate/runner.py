"""Run evaluation cases through the baselines and the estimators; one result row per (case, method).

Methods:
  ``identity``     O = T (the target left unchanged; its gap closed is 0 by definition);
  ``timing-only``  paper eq. 9 alone: T resampled to round(n_E / n_B * n_T) frames at T's fps;
  every estimator name: O = apply(extract(B, E), T) through :func:`usdemo.api.transfer`.

An estimator that raises a UsdemoError (it refuses the input, e.g. a non-periodic clip) gives a
row whose ``error`` starts with "refused:"; any other exception gives "crashed:" (a bug: the
command exits 1). Both rows have NaN metrics and the medians skip them.

Direction agreement (does the emotion move things the same way in both actions?):
  ``sigma_dir_data``: share of joints (moving in B and T, sigma >= 0.1 rad/s) where
    sign(sigma_E / sigma_B - 1) = sign(sigma_G / sigma_T - 1): a property of the data, the
    same for every method of a case; near 0.5 means the walk's change says nothing about the
    run's, and no per-joint transfer can do much better than chance;
  ``sigma_dir_O``: the same with sigma_O / sigma_T in place of sigma_E / sigma_B;
  ``lean_dir_data``, ``lean_dir_O``: 1 if lean_E - lean_B (resp. lean_O - lean_T) has the sign
    of lean_G - lean_T, else 0 (NaN when O's lean moved less than 0.5 deg: identity, and
    timing-only, which does not lean).

For every row (see :data:`COLUMNS`; units in the names): the style distance d(O, G) averaged over
G's takes and its four terms, d(T, G), the share of the gap closed, the take-to-take noise floor
and the ceiling it allows, DTW errors of O against G's first take (and, as their floor, of G's
second take against its first), gait periods and durations,
and the plausibility of O beside T's (foot skating, bone length deviation of O against T's bone
lengths, ground penetration, jerk).

Clips and their statistics are cached by path for the whole run, so a file shared by many cases
is read and measured once.
"""
from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import api
from ..clip import Clip
from ..errors import UsdemoError, UsdemoWarning
from ..metrics import alignment, distance, plausibility, style, timing
from ..postprocess import DEFAULT_FEET, check_feet
from .cases import Case

BASELINES = ("identity", "timing-only")
#: a method "moved" the lean when it changed T's mean lean by at least this much (radians, 0.5 deg)
LEAN_MOVED = math.radians(0.5)

#: CSV / row columns, in order
COLUMNS = (
    "case", "group", "relation", "split", "style", "method", "gap_closed", "d_OG", "d_TG", "floor", "ceiling",
    "sigma_term", "box_term", "posture_term", "lean_term",
    "lean_O_deg", "lean_T_deg", "lean_G_deg",
    "dtw_pos_err_m", "dtw_rot_err_deg", "dtw_pos_err_floor_m", "dtw_rot_err_floor_deg",
    "period_O_s", "period_T_s", "period_G_s", "duration_O_s", "duration_G_s",
    "skating_O_mps", "skating_T_mps", "bone_dev_O_vs_T_m", "bone_dev_O_vs_T_rel",
    "penetration_O_m", "lowest_foot_O_m", "lowest_foot_T_m", "jerk_O_mps3", "jerk_T_mps3",
    "sigma_dir_data", "sigma_dir_O", "lean_dir_data", "lean_dir_O",
    "seconds", "warnings", "error",
)


@dataclass
class CaseResult:
    """All rows of one case plus what the plots need.

    sigma: label ("T", "G", or a method name) -> (J,) sigma per second (rad/s) over ``joints``.
    """

    case: Case
    rows: list[dict[str, Any]]
    joints: tuple[str, ...] = ()
    sigma: dict[str, np.ndarray] = field(default_factory=dict)


class _Cache:
    def __init__(self, read: Callable[[Path], Clip] | None):
        self.read = read or self._read
        self.read_warnings: list[str] = []
        self.clips: dict[Path, Clip] = {}
        self.stats: dict[Path, style.StyleStats] = {}
        self.floor: dict[tuple[Path, ...], float] = {}

    def _read(self, p: Path) -> Clip:
        def warn(msg: str) -> None:
            self.read_warnings.append(f"{p}: {msg}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            clip = api.read_clip(p, warn=warn)
        self.read_warnings += [f"{p}: {w.message}" for w in caught]
        return clip

    def clip(self, p: Path) -> Clip:
        if p not in self.clips:
            self.clips[p] = self.read(p)
        return self.clips[p]

    def style(self, p: Path) -> style.StyleStats:
        if p not in self.stats:
            self.stats[p] = style.style_stats(self.clip(p))
        return self.stats[p]

    def noise_floor(self, takes: tuple[Path, ...]) -> float:
        if takes not in self.floor:
            self.floor[takes] = distance.noise_floor([self.style(t) for t in takes])
        return self.floor[takes]


def timing_only(b: Clip, e: Clip, t: Clip) -> Clip:
    """Paper eq. 9 alone: T resampled to round(n_E / n_B * n_T) frames, same fps (retimed)."""
    n = max(2, int(round(e.n_frames / b.n_frames * t.n_frames)))
    return t.resample(n)


def _estimator_method(name: str, case: Case, feet: str = DEFAULT_FEET) -> Callable[[Clip, Clip, Clip], Clip]:
    params = dict(case.params.get(name, {}))

    def run(b: Clip, e: Clip, t: Clip) -> Clip:
        out, _ = api.transfer(b, e, t, estimator=name, params=params, intensity=case.intensity, feet=feet)
        return out
    return run


#: more methods for a case (e.g. an estimator through a carry layer): case -> [(name, O = f(B, E, T))]
ExtraMethods = Callable[[Case], list[tuple[str, Callable[[Clip, Clip, Clip], Clip]]]]


def methods_for(case: Case, estimators: Sequence[str], feet: str = DEFAULT_FEET,
                extra: ExtraMethods | None = None) -> list[tuple[str, Callable[[Clip, Clip, Clip], Clip]]]:
    """The baselines, then each estimator through the host (its post-processes: ``feet``), then
    ``extra``'s methods for the case."""
    out: list[tuple[str, Callable[[Clip, Clip, Clip], Clip]]] = [
        ("identity", lambda b, e, t: t), ("timing-only", timing_only)]
    out += [(name, _estimator_method(name, case, feet)) for name in estimators]
    return out + (extra(case) if extra else [])


def _same_sign_share(a: np.ndarray, b: np.ndarray, ok: np.ndarray) -> float:
    """Share of ``ok`` entries where log a and log b (ratios) have the same sign; NaN if none."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = ok & np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
        if not np.any(ok):
            return float("nan")
        return float(np.mean(np.sign(np.log(a[ok])) == np.sign(np.log(b[ok]))))


def _deg(x: float) -> float:
    return math.degrees(x) if math.isfinite(x) else float("nan")


@dataclass
class _Reference:
    """What every method of one case is compared with: T's and G's statistics, floors, directions."""

    t_stats: style.StyleStats
    g_stats: list[style.StyleStats]
    takes: list[Clip]
    row: dict[str, Any]            # the columns that do not depend on the method
    names: list[str]               # joints of B, E, T and every G, in T's order
    moving: np.ndarray             # (K,) joints that move in B and T
    sigma_t: np.ndarray            # (K,) rad/s
    g_over_t: np.ndarray           # (K,) sigma_G / sigma_T
    lean_g: float


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a / np.where(b > 0, b, np.nan)


def _reference(case: Case, b: Clip, e: Clip, t: Clip, cache: _Cache, dtw: bool) -> _Reference:
    takes = [cache.clip(g) for g in case.G]
    g_stats = [cache.style(g) for g in case.G]
    t_stats = cache.style(case.T)
    d_tg = distance.mean_distance(t_stats, g_stats).d
    floor = cache.noise_floor(case.G)
    t_plaus = plausibility.measure(t)
    periods = [x for x in (timing.gait_period(g) for g in takes) if math.isfinite(x)]
    lean_g = float(np.mean([s.lean for s in g_stats]))
    dtw_floor = (float("nan"), float("nan"))
    if dtw and len(takes) >= 2:  # the same errors between two real takes of G
        al = alignment.align(takes[1], takes[0])
        dtw_floor = (al.position_error, _deg(al.rotation_error))
    names = [n for n in t.joints if n in b.joints and n in e.joints and all(n in s.joints for s in g_stats)]
    sig = {k: cache.style(p).select(names).sigma_second for k, p in (("B", case.B), ("E", case.E), ("T", case.T))}
    sig_g = np.array([s.select(names).sigma_second for s in g_stats]).reshape(len(g_stats), -1)
    sig_g = np.where(np.all(np.isfinite(sig_g), axis=0), sig_g.mean(axis=0), np.nan)
    moving = (np.nan_to_num(sig["B"]) >= distance.SIGMA_FLOOR) & (np.nan_to_num(sig["T"]) >= distance.SIGMA_FLOOR)
    g_over_t = _ratio(sig_g, sig["T"])
    lean_b, lean_e = cache.style(case.B).lean, cache.style(case.E).lean
    row = dict(case=case.name, group=case.group, relation=case.relation, split=case.split, style=case.style, d_TG=d_tg, floor=floor,
               ceiling=distance.gap_closed(floor, d_tg) if math.isfinite(floor) else float("nan"),
               lean_T_deg=_deg(t_stats.lean), lean_G_deg=_deg(lean_g), period_T_s=timing.gait_period(t),
               period_G_s=float(np.mean(periods)) if periods else float("nan"),
               duration_G_s=float(np.mean([g.duration for g in takes])), skating_T_mps=t_plaus.skating,
               lowest_foot_T_m=t_plaus.lowest_foot, jerk_T_mps3=t_plaus.jerk,
               sigma_dir_data=_same_sign_share(_ratio(sig["E"], sig["B"]), g_over_t, moving),
               lean_dir_data=float(np.sign(lean_e - lean_b) == np.sign(lean_g - t_stats.lean)),
               dtw_pos_err_floor_m=dtw_floor[0], dtw_rot_err_floor_deg=dtw_floor[1])
    return _Reference(t_stats=t_stats, g_stats=g_stats, takes=takes, row=row, names=names, moving=moving,
                      sigma_t=sig["T"], g_over_t=g_over_t, lean_g=lean_g)


def _measure(o: Clip, o_stats: style.StyleStats, t: Clip, ref: _Reference, *, dtw: bool,
             moves: bool) -> dict[str, Any]:
    """The method-dependent columns for output O (``moves``: False for identity)."""
    dist = distance.mean_distance(o_stats, ref.g_stats)
    p = plausibility.measure(o, reference=t)
    out: dict[str, Any] = dict(
        gap_closed=distance.gap_closed(dist.d, ref.row["d_TG"]) if moves else 0.0,  # identity: 0 exactly
        d_OG=dist.d, sigma_term=dist.sigma, box_term=dist.box, posture_term=dist.posture, lean_term=dist.lean,
        lean_O_deg=_deg(o_stats.lean), period_O_s=timing.gait_period(o), duration_O_s=o.duration,
        skating_O_mps=p.skating, bone_dev_O_vs_T_m=p.bone_dev, bone_dev_O_vs_T_rel=p.bone_dev_rel,
        penetration_O_m=p.penetration_mean, lowest_foot_O_m=p.lowest_foot, jerk_O_mps3=p.jerk)
    if moves:
        if all(n in o_stats.joints for n in ref.names):
            out["sigma_dir_O"] = _same_sign_share(_ratio(o_stats.select(ref.names).sigma_second, ref.sigma_t),
                                                  ref.g_over_t, ref.moving)
        lean_t = ref.t_stats.lean
        if abs(o_stats.lean - lean_t) >= LEAN_MOVED:
            out["lean_dir_O"] = float(np.sign(o_stats.lean - lean_t) == np.sign(ref.lean_g - lean_t))
    if dtw:
        al = alignment.align(o, ref.takes[0])
        out.update(dtw_pos_err_m=al.position_error, dtw_rot_err_deg=_deg(al.rotation_error))
    return out


def run_case(case: Case, estimators: Sequence[str], cache: _Cache, *, dtw: bool = True,
             feet: str = DEFAULT_FEET, extra: ExtraMethods | None = None) -> CaseResult:
    """Every method on one case."""
    b, e, t = cache.clip(case.B), cache.clip(case.E), cache.clip(case.T)
    ref = _reference(case, b, e, t, cache, dtw)
    joints = tuple(n for n in t.joints if all(n in s.joints for s in ref.g_stats))
    result = CaseResult(case=case, rows=[], joints=joints)
    result.sigma["T"] = ref.t_stats.select(list(joints)).sigma_second
    g_sigma = np.array([s.select(list(joints)).sigma_second for s in ref.g_stats]).reshape(len(ref.g_stats), -1)
    n_ok = np.sum(np.isfinite(g_sigma), axis=0)
    result.sigma["G"] = np.where(n_ok > 0, np.nansum(g_sigma, axis=0) / np.maximum(n_ok, 1), np.nan)
    for name, method in methods_for(case, estimators, feet, extra):
        start = time.perf_counter()
        row: dict[str, Any] = {k: float("nan") for k in COLUMNS}
        row.update(ref.row, method=name, warnings="", error="")
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                o = method(b, e, t)
            row["warnings"] = " | ".join(sorted({str(w.message) for w in caught}))
        except UsdemoError as exc:  # the estimator refused this input (e.g. not periodic): a result
            row["error"] = f"refused: {exc}"
        except Exception as exc:  # a crash is reported too, and the command exits 1
            row["error"] = f"crashed: {type(exc).__name__}: {exc}"
        else:
            o_stats = style.style_stats(o)
            row.update(_measure(o, o_stats, t, ref, dtw=dtw, moves=name != "identity"))
            if joints:
                result.sigma[name] = o_stats.select([n for n in joints if n in o_stats.joints]).sigma_second
        row["seconds"] = time.perf_counter() - start
        result.rows.append(row)
    return result


def default_estimators() -> list[str]:
    """Every registered estimator (the plugin host's names)."""
    from ..plugins import get_host
    return get_host().names("estimator")


@dataclass
class Run:
    """The outcome of :func:`run_cases`: per-case results, the methods, read warnings, wall time (s)."""

    results: list[CaseResult]
    estimators: list[str]
    read_warnings: list[str]
    seconds: float
    estimator_info: dict[str, str] = field(default_factory=dict)  # name -> "distribution version, vN"
    clip: Callable[[Path], Clip] | None = field(default=None, repr=False)  # the run's cached reader
    feet: str = DEFAULT_FEET  # the feet stage's mode every estimator ran with
    extra: ExtraMethods | None = field(default=None, repr=False)  # the run's extra methods
    extra_names: list[str] = field(default_factory=list)

    def outputs(self, case: Case) -> list[tuple[str, Clip]]:
        """T, each estimator's O (those that accept the case) and G's first take, for pictures.

        O is made again (one transfer per estimator) from the run's cached clips."""
        read = self.clip or api.read_clip
        b, e, t = read(case.B), read(case.E), read(case.T)
        out = [("T", t)]
        for name, method in methods_for(case, self.estimators, self.feet, self.extra)[len(BASELINES):]:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    out.append((name, method(b, e, t)))
            except UsdemoError:
                continue  # a refusal is in the report already
        return out + [("G", read(case.G[0]))]

    @property
    def methods(self) -> list[str]:
        return [*BASELINES, *self.estimators, *self.extra_names]

    @property
    def rows(self) -> list[dict[str, Any]]:
        return [row for r in self.results for row in r.rows]


def run_cases(cases: Iterable[Case], estimators: Sequence[str] | None = None, *,
              read: Callable[[Path], Clip] | None = None, dtw: bool = True,
              progress: Callable[[int, int, Case], None] | None = None, feet: str = DEFAULT_FEET,
              extra: ExtraMethods | None = None, extra_names: Sequence[str] = ()) -> Run:
    """Run every case; ``estimators`` default to all registered; ``read`` defaults to api.read_clip;
    ``feet``: the feet stage's mode for every estimator (:mod:`usdemo.postprocess`); ``extra`` adds
    methods per case (named ``extra_names`` in the report's tables)."""
    check_feet(feet)
    start = time.perf_counter()
    cases = list(cases)
    names = list(dict.fromkeys(default_estimators() if estimators is None else estimators))  # no repeats
    for n in names:
        if n in BASELINES:
            raise UsdemoError(f"estimator name {n!r} collides with a baseline ({', '.join(BASELINES)})")
    if estimators is not None:
        from ..plugins import get_host
        for n in names:
            get_host().by_name("estimator", n)  # unknown names fail before any work
    _check_params(cases, names)
    cache = _Cache(read)
    out = []
    for i, case in enumerate(cases):
        if progress:
            progress(i, len(cases), case)
        try:
            out.append(run_case(case, names, cache, dtw=dtw, feet=feet, extra=extra))
        except UsdemoError as exc:
            if exc.path is None:
                exc.message = f"case {case.name!r} ({case.source}): {exc.message}"
            raise
    return Run(results=out, estimators=names, read_warnings=list(dict.fromkeys(cache.read_warnings)),
               seconds=time.perf_counter() - start, estimator_info=_estimator_info(names), clip=cache.clip,
               feet=feet, extra=extra, extra_names=list(extra_names))


def _check_params(cases: Sequence[Case], names: Sequence[str]) -> None:
    """Unknown parameter names and bad values in the cases' ``params`` fail before any work.

    (Inside the run they would only show as "refused" rows.) Params of an estimator that is not
    run are not checked; params of a name that is no registered estimator (a typo, or a plugin
    not installed here) are ignored with one UsdemoWarning per name.
    """
    from ..emotion_transfer import resolve_params
    from ..plugins import get_host
    known = get_host().names("estimator")
    unknown: dict[str, str] = {}
    for case in cases:
        for n in case.params:
            if n not in known:
                unknown.setdefault(n, f"{case.source}: case {case.name!r}")
        for n in names:
            if n in case.params:
                try:
                    resolve_params(get_host().by_name("estimator", n), case.params[n])
                except UsdemoError as exc:
                    raise UsdemoError(f"{case.source}: case {case.name!r}: params.{n}: {exc.message}") from None
    for n, where in unknown.items():
        warnings.warn(UsdemoWarning(f"{where}: params for {n!r}, which is no registered estimator (known: "
                                    f"{', '.join(known)}), are ignored"), stacklevel=2)


def _estimator_info(names: Sequence[str]) -> dict[str, str]:
    """For the report: who provides each estimator, and its version."""
    from ..plugins import get_host
    out = {}
    for reg in get_host().records["estimator"]:
        if reg.name in names:
            out[reg.name] = f"{reg.distribution} {reg.version}, estimator version {reg.record.version}"
    return out
