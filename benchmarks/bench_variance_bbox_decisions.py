"""The measurements behind variance-bbox's decisions (docs/method.md, "Decisions, measured").

    USDEMO_DATA=/work/shared/data python benchmarks/bench_variance_bbox_decisions.py [--decision NAME ...]
        [--split tune|held-out|all] [--list]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_variance_bbox_decisions.py --summary

Every decision the paper (Higashi et al.) leaves open is one entry of :data:`DECISIONS`: the
options measured, each a set of variance-bbox parameters changed from the defaults (or, for the
choices that are code rather than a parameter, a documented substitution of one function, see
:data:`STRUCTURAL`). Each option is run over the shipped cases (benchmarks/cases/*.toml) of the
split (default ``tune``: where defaults are chosen) and the table gives, per relation of the
source action to the target action (same, related, gesture, other), the median share of the
style gap closed (``usdemo.metrics.distance.gap_closed``: 0 = no better than T, 1 = matches the
capture G), then the medians of the distance terms over all cases of the split. The timing
decision adds the median |ln(P_O / P_G)| (gait periods, ``usdemo.motion.gait``) per relation.

``--summary``: the paper read literally (``LITERAL_PARAMS``, the defaults before these
measurements) against the defaults, on tune and held-out. ``--why-other``: why the other-action
relation stays below zero (each part of the component alone, the component measured on the
target action itself, lower intensities).

The evaluation is the same as ``usdemo evaluate`` (same cases, same distance, same medians)
without the baselines, plausibility and plots, so a decision's options take seconds each. It
judges the estimator's own output: the host's feet stage, which ``usdemo evaluate`` runs after
every estimator by default, is off unless ``--feet planted``.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usdemo import api
from usdemo.evaluate.cases import Case, load_cases
from usdemo.estimators.variance_bbox import plugin as vb
from usdemo.metrics import distance, style

HERE = Path(__file__).resolve().parent
CASE_FILES = (HERE / "cases" / "bandai-dataset-2.toml", HERE / "cases" / "bandai-dataset-1.toml")
RELATIONS = ("same", "related", "gesture", "other")
ESTIMATOR = "variance-bbox"
#: the host's feet stage after the estimator (``--feet``); "off": the estimator's own output
FEET = {"mode": "off"}


@dataclass(frozen=True)
class Option:
    label: str
    params: Mapping[str, Any] = field(default_factory=dict)
    patch: str = ""  # a key of STRUCTURAL, for choices that are code rather than a parameter


@dataclass(frozen=True)
class Decision:
    what: str
    options: tuple[Option, ...]
    periods: bool = False


DECISIONS: dict[str, Decision] = {
    "pose_offset": Decision("how the posture offset P of O's initial pose is measured from B and E", (
        Option("initial: E_0 B_0^-1 (first frames)", {"pose_offset": "initial"}),
        Option("mean: mean(E) mean(B)^-1 (default)", {"pose_offset": "mean"}),
        Option("none: O starts from T_0", {"pose_offset": "none"}),
    )),
    "offset_on": Decision("which poses of O the offset turns", (
        Option("first-pose: O_0 = P T_0, the features integrate from it (literal)", {"offset_on": "first-pose"}),
        Option("every-pose: O_j = P R_j, R rebuilt from T_0 (default)", {"offset_on": "every-pose"}),
        Option("first-pose, initial offset (the old default)", {"offset_on": "first-pose", "pose_offset": "initial"}),
    )),
    "drift_window": Decision("drift of the frame-by-frame integration", tuple(
        Option(f"drift_window={w:g} s" + (" (default)" if w == 2.0 else " (plain integration)" if w == 0 else ""),
               {"drift_window": w}) for w in (0.0, 0.5, 1.0, 2.0, 4.0))),
    "speed_in_alpha": Decision("speed counted in alpha (eq. 3-4, theta per frame) as well as in eq. 9", (
        Option("kept: alpha from E's own frames (literal: speed twice)", {"speed_in_alpha": "kept"}),
        Option("removed: alpha of E brought to B's speed by eq. 9's ratio (default)", {"speed_in_alpha": "removed"}),
    )),
    "timing": Decision("what n counts in eq. 9, n_O = (n_E / n_B) n_T", (
        Option("eq9: clip durations (literal)", {"timing": "eq9"}),
        Option("period: gait-cycle durations, else clip durations (default)", {"timing": "period"}),
        Option("none: no retiming", {"timing": "none"}),
    ), periods=True),
    "box_trim": Decision("the box of eq. 5: min/max or quantiles", (
        Option("box_trim=0: min/max (the paper's bounding box; default)", {"box_trim": 0.0}),
        Option("box_trim=0.05: 5-95 % quantiles", {"box_trim": 0.05}),
        Option("box_trim=0.1: 10-90 % quantiles", {"box_trim": 0.1}),
        Option("beta = gamma = 1 (what unfolded axes give: boxes ~pi wide)", {"min_width": math.pi}),
    )),
    "twist": Decision("twist about the bone, invisible to eq. 1-2", (
        Option("from the target: T's twist steps (default)"),
        Option("none: O keeps T_0's twist", patch="no-twist"),
    )),
    "joint_vector_child": Decision("which child gives the joint vector when a joint has several", (
        Option("mean of the children's directions, else the largest subtree (default)"),
        Option("the largest subtree's child", patch="child-subtree"),
        Option("the longest bone's child", patch="child-length"),
    )),
    "latlon_pole": Decision("the pole of the latitude/longitude of eq. 5, 7, 8", (
        Option("the clip's mean joint vector (default)"),
        Option("a fixed pole: the parent frame's Y axis", patch="fixed-pole"),
    )),
    "axis_min_ratio": Decision("theta near 0: which steps' axes enter the box", tuple(
        Option(f"axis_min_ratio={r:g}" + (" (default)" if r == 0.1 else ""), {"axis_min_ratio": r})
        for r in (0.0, 0.1, 0.3))),
    "min_width": Decision("zero-width boxes (hinges): the floor of eq. 5's widths", tuple(
        Option(f"min_width={d:g} deg" + (" (default)" if d == 2 else ""), {"min_width": math.radians(d)})
        for d in (0.5, 2.0, 8.0))),
    "max_ratio": Decision("clamp of alpha, beta, gamma", tuple(
        Option(f"max_ratio={r:g}" + (" (default)" if r == 4 else ""), {"max_ratio": r}) for r in (1.5, 2.0, 4.0, 8.0))),
    "static_speed": Decision("static joints: the floor of eq. 4's sigma", tuple(
        Option(f"static_speed={v:g} rad/s" + (" (default)" if v == 0.05 else ""), {"static_speed": v})
        for v in (0.01, 0.05, 0.2))),
}


@contextlib.contextmanager
def _no_patch() -> Iterator[None]:
    yield


@contextlib.contextmanager
def _substituted(pairs: list[tuple[Any, str, Callable[..., Any]]]) -> Iterator[None]:
    """Module attributes replaced for the block (the estimator's own modules only, never the metric's)."""
    saved = [(m, a, getattr(m, a)) for m, a, _ in pairs]
    for m, a, f in pairs:
        setattr(m, a, f)
    try:
        yield
    finally:
        for m, a, f in saved:
            setattr(m, a, f)


def _no_twist() -> contextlib.AbstractContextManager[None]:
    """O keeps T_0's twist about the bone (the twist steps W_f are the identity)."""
    from usdemo.estimators.variance_bbox import synthesis
    return _substituted([(synthesis, "twist_half_angles", lambda t0, t1, d: np.zeros(t0.shape[1:]))])


def _child_rule(key: str) -> Callable[[], contextlib.AbstractContextManager[None]]:
    """A joint with several children takes one child's offset: ``key`` "subtree" or "length"."""
    def patch() -> contextlib.AbstractContextManager[None]:
        from usdemo.estimators.variance_bbox import component, plugin, synthesis
        from usdemo.motion import directions as dmod
        original = dmod.bone_directions

        def rule(clip):
            dirs, how = original(clip)
            offs = dmod.child_offsets(clip)
            length = np.linalg.norm(offs, axis=-1)
            sizes = dmod._subtree_sizes(clip.skeleton.parents)
            for j, kids in enumerate(clip.skeleton.children()):
                kids = [c for c in kids if length[c] > dmod.ZERO_LENGTH]
                if len(kids) > 1:
                    best = max(kids, key=(lambda c: (sizes[c], -c)) if key == "subtree" else (lambda c: (length[c], -c)))
                    dirs[j] = offs[best] / length[best]
            return dirs, how
        return _substituted([(m, "bone_directions", rule) for m in (component, plugin, synthesis)])
    return patch


def _fixed_pole() -> contextlib.AbstractContextManager[None]:
    """Latitude/longitude with a fixed pole (the parent frame's Y axis) instead of the mean joint vector."""
    from usdemo.estimators.variance_bbox import axes, component
    original = axes.axis_frames

    def frames(v, axis, use):
        fr = original(v, axis, use)
        pole = np.tile([0.0, 1.0, 0.0], (fr.shape[0], 1))
        e1 = fr[:, 0] - np.sum(fr[:, 0] * pole, axis=-1, keepdims=True) * pole
        n = np.linalg.norm(e1, axis=-1, keepdims=True)
        e1 = np.where(n > 1e-6, e1 / np.maximum(n, 1e-12), np.array([1.0, 0.0, 0.0]))
        return np.stack([e1, np.cross(pole, e1), pole], axis=1)
    return _substituted([(component, "axis_frames", frames)])


#: choices that are code, not parameters: name -> (description, context manager substituting them)
STRUCTURAL: dict[str, tuple[str, Callable[[], contextlib.AbstractContextManager[None]]]] = {
    "no-twist": ("O keeps T_0's twist", _no_twist),
    "child-subtree": ("several children: the largest subtree's", _child_rule("subtree")),
    "child-length": ("several children: the longest bone's", _child_rule("length")),
    "fixed-pole": ("lat/lon pole: the parent frame's Y axis", _fixed_pole),
}


class Data:
    """Clips and style statistics read once; d(T, G) per case."""

    def __init__(self) -> None:
        self.clips: dict[Path, Any] = {}
        self.stats: dict[Path, style.StyleStats] = {}
        self.d_tg: dict[str, float] = {}

    def clip(self, p: Path):
        if p not in self.clips:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.clips[p] = api.read_clip(p)
        return self.clips[p]

    def style(self, p: Path) -> style.StyleStats:
        if p not in self.stats:
            self.stats[p] = style.style_stats(self.clip(p))
        return self.stats[p]

    def gap(self, case: Case, o) -> float:
        if case.name not in self.d_tg:
            self.d_tg[case.name] = distance.mean_distance(self.style(case.T), [self.style(g) for g in case.G]).d
        d = distance.mean_distance(style.style_stats(o), [self.style(g) for g in case.G])
        return distance.gap_closed(d.d, self.d_tg[case.name]), d


def _median(xs: list[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.median(xs)) if xs else float("nan")


def run_option(option: Option, cases: list[Case], data: Data, periods: bool,
               intensity: float = 1.0) -> dict[str, Any]:
    """Per-relation medians of the gap (and of |ln P_O/P_G| with ``periods``), term medians."""
    from usdemo.motion.gait import gait_period
    rows = []
    patch = STRUCTURAL[option.patch][1] if option.patch else _no_patch
    with patch():
        for case in cases:
            b, e, t = data.clip(case.B), data.clip(case.E), data.clip(case.T)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                o, _ = api.transfer(b, e, t, estimator=ESTIMATOR, params=dict(option.params), intensity=intensity,
                                   feet=FEET["mode"])
            gap, d = data.gap(case, o)
            row = {"relation": case.relation, "gap": gap, **d.as_dict()}
            if periods:
                pg = [x for x in (gait_period(data.clip(g)) for g in case.G) if math.isfinite(x)]
                po = gait_period(o)
                row["period"] = abs(math.log(po / np.mean(pg))) if pg and math.isfinite(po) else float("nan")
            rows.append(row)
    out: dict[str, Any] = {r: _median([x["gap"] for x in rows if x["relation"] == r]) for r in RELATIONS}
    out["n"] = {r: sum(x["relation"] == r for x in rows) for r in RELATIONS}
    for k in distance.TERMS:
        out[k] = _median([x[k] for x in rows])
    if periods:
        out["period"] = {r: _median([x["period"] for x in rows if x["relation"] == r]) for r in RELATIONS}
    return out


def print_decision(name: str, dec: Decision, cases: list[Case], data: Data, split: str) -> None:
    print(f"\n### {name}: {dec.what} ({split}, {len(cases)} cases)\n")
    head = ["option"] + [f"{r}" for r in RELATIONS] + list(distance.TERMS)
    if dec.periods:
        head += [f"{r} abs ln(P_O/P_G)" for r in RELATIONS]
    print("| " + " | ".join(head) + " |")
    print("|---|" + "---:|" * (len(head) - 1))
    for opt in dec.options:
        start = time.perf_counter()
        res = run_option(opt, cases, data, dec.periods)
        cells = [f"{res[r]:+.2f}" for r in RELATIONS] + [f"{res[k]:.2f}" for k in distance.TERMS]
        if dec.periods:
            cells += [f"{res['period'][r]:.3f}" for r in RELATIONS]
        print(f"| {opt.label} | " + " | ".join(cells) + f" |  <!-- {time.perf_counter() - start:.0f} s -->",
              flush=True)


def summary(data: Data, all_cases: list[Case]) -> None:
    rows = (("identity (O = T)", None), ("the paper read literally (old defaults)", vb.LITERAL_PARAMS), ("defaults", {}))
    print("\n### variance-bbox before and after (median share of the gap closed)\n")
    head = [f"{sp} {r}" for sp in ("tune", "held-out") for r in RELATIONS]
    print("| | " + " | ".join(head) + " |")
    print("|---|" + "---:|" * len(head))
    for label, params in rows:
        cells = []
        for sp in ("tune", "held-out"):
            cases = [c for c in all_cases if c.split == sp]
            if params is None:
                cells += ["+0.00"] * len(RELATIONS)
                continue
            res = run_option(Option(label, params), cases, data, False)
            cells += [f"{res[r]:+.2f}" for r in RELATIONS]
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


#: one part of the component at a time (the others neutralised: alpha 1 by a static floor above every
#: joint's speed, beta = gamma = 1 by a width floor of pi, no offset)
PARTS = (("defaults (all parts)", {}),
         ("posture offset only", {"static_speed": 1e6, "min_width": math.pi}),
         ("alpha only", {"pose_offset": "none", "min_width": math.pi}),
         ("beta, gamma only", {"pose_offset": "none", "static_speed": 1e6}),
         ("eq. 9 retiming only", {"pose_offset": "none", "static_speed": 1e6, "min_width": math.pi,
                                  "speed_in_alpha": "kept"}))


def why_other(data: Data, all_cases: list[Case], split: str) -> None:
    """Why the other-action relation stays below 0: each part alone, the component measured on the
    target action itself, and lower intensities."""
    cases = [c for c in all_cases if c.relation == "other" and (split == "all" or c.split == split)]
    print(f"\n### other action, one part of the component at a time ({split}, {len(cases)} cases)\n")
    print("| part | other | " + " | ".join(distance.TERMS) + " |")
    print("|---|---:|" + "---:|" * len(distance.TERMS))
    for label, params in PARTS:
        res = run_option(Option(label, params), cases, data, False)
        print(f"| {label} | {res['other']:+.2f} | " + " | ".join(f"{res[k]:.2f}" for k in distance.TERMS) + " |",
              flush=True)
    multi = [c for c in cases if len(c.G) > 1]
    src, own = [], []
    for c in multi:  # judged on G's other takes, so that the target action's own pair is not its own ruler
        rest = [data.style(g) for g in c.G[1:]]
        d_tg = distance.mean_distance(data.style(c.T), rest).d
        t = data.clip(c.T)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            o_src, _ = api.transfer(data.clip(c.B), data.clip(c.E), t, estimator=ESTIMATOR, feet=FEET["mode"])
            o_own, _ = api.transfer(t, data.clip(c.G[0]), t, estimator=ESTIMATOR, feet=FEET["mode"])
        for out, o in ((src, o_src), (own, o_own)):
            out.append(distance.gap_closed(distance.mean_distance(style.style_stats(o), rest).d, d_tg))
    print(f"\n### other action: the same equations, the component from the source action or from the target "
          f"action itself ({split}, {len(multi)} cases with several takes of G; judged on G's takes 2-4)\n")
    print("| component from | other |\n|---|---:|")
    print(f"| B, E: the source action (the case) | {_median(src):+.2f} |")
    print(f"| T, G's first take: the target action | {_median(own):+.2f} |")
    sub = [c for c in all_cases if split == "all" or c.split == split]
    print(f"\n### intensity ({split}, {len(sub)} cases)\n")
    print("| intensity | " + " | ".join(RELATIONS) + " |\n|---|" + "---:|" * len(RELATIONS))
    for s in (1.0, 0.75, 0.5):
        res = run_option(Option(f"intensity {s:g}", {}), sub, data, False, intensity=s)
        print(f"| {s:g} | " + " | ".join(f"{res[r]:+.2f}" for r in RELATIONS) + " |", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decision", action="append", choices=sorted(DECISIONS), help="repeatable; default: all")
    ap.add_argument("--split", choices=("tune", "held-out", "all"), default="tune")
    ap.add_argument("--summary", action="store_true", help="the before/after table on tune and held-out")
    ap.add_argument("--why-other", action="store_true", help="why the other-action relation stays below 0")
    ap.add_argument("--list", action="store_true", help="list the decisions and exit")
    ap.add_argument("--feet", choices=("off", "planted", "target"), default="off",
                    help="the host's feet stage after the estimator (default off: the estimator's own output)")
    args = ap.parse_args(argv)
    if args.list:
        for name, dec in DECISIONS.items():
            print(f"{name}: {dec.what}")
        return 0
    FEET["mode"] = args.feet
    if not os.environ.get("USDEMO_DATA"):
        print("set USDEMO_DATA to the shared data directory (the case paths are relative to it)", file=sys.stderr)
        return 2
    all_cases = [c for f in CASE_FILES for c in load_cases(f)]
    data = Data()
    if args.summary:
        summary(data, all_cases)
        return 0
    if args.why_other:
        why_other(data, all_cases, args.split)
        return 0
    cases = [c for c in all_cases if args.split == "all" or c.split == args.split]
    for name in args.decision or list(DECISIONS):
        print_decision(name, DECISIONS[name], cases, data, args.split)
    return 0


if __name__ == "__main__":
    sys.exit(main())
