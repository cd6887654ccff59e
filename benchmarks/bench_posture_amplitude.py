"""Speed of the posture-amplitude estimator beside the default (variance-bbox), same inputs.

    python benchmarks/bench_posture_amplitude.py [--cycles 4 40 400] [--repeat 3]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_posture_amplitude.py --bandai
    USDEMO_DATA=/work/shared/data python benchmarks/bench_posture_amplitude.py --ablation [--subset 40]

Synthetic: the 22-joint humanoid of :mod:`usdemo.samples` (neutral walk B, tired walk E, neutral
run T) with ``--cycles`` gait cycles each (400 cycles: about 13,000 frames for B). --bandai adds
the real dataset-2 case walk normal/exhausted 001 -> run normal 001 (273, 289 and 68 frames).
For each estimator: extract (B, E), apply (onto T, through the host: the feet stage included)
and apply with ``feet="off"`` (the estimator alone; benchmarks/bench_feet.py measures the stage).
Wall-clock seconds, best of ``--repeat``; the ratio column is posture-amplitude's extract +
apply over variance-bbox's.

--ablation: the quality table of docs/method.md. The shipped case files
(benchmarks/cases/bandai-dataset-*.toml; ``--subset N`` of them, spread over groups and styles
as ``usdemo evaluate --subset`` does) are run through ``usdemo.evaluate.runner`` with
posture-amplitude at its defaults and with one parameter changed per row (:data:`ABLATION`);
the feet stage's own choices are ablated by benchmarks/bench_feet.py.
Columns: median share of the gap closed (all cases and per group), the median distance terms,
the median foot skating and jerk of O (T's beside) and the median |ln(period_O / period_G)|.
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

from usdemo import api
from usdemo.testing import humanoid_clips
from best_time import best


#: row label -> params changed from the defaults (one choice at a time)
ABLATION: dict[str, dict] = {
    "defaults": {},
    "posture=false": {"posture": False},
    "posture_weight=1": {"posture_weight": 1.0},
    "amplitude=none": {"amplitude": "none"},
    "amplitude=isotropic": {"amplitude": "isotropic"},
    "amplitude_weight=1": {"amplitude_weight": 1.0},
    "posture_weight=1, amplitude_weight=1": {"posture_weight": 1.0, "amplitude_weight": 1.0},
    "timing=period": {"timing": "period"},
    "timing=eq9": {"timing": "eq9"},
}


def ablation(subset: int) -> int:
    import dataclasses
    import math

    import numpy as np

    from usdemo.evaluate import cases as case_mod
    from usdemo.evaluate import runner

    here = Path(__file__).resolve().parent / "cases"
    cases = [c for f in sorted(here.glob("bandai-dataset-*.toml")) for c in case_mod.load_cases(f)]
    cases = case_mod.subset(cases, subset) if subset else cases
    groups = list(dict.fromkeys(c.group for c in cases))
    cache = runner._Cache(None)
    med = lambda xs: float(np.nanmedian(np.array(xs, dtype=float))) if len(xs) else math.nan  # noqa: E731
    print(f"{len(cases)} cases; medians over them")
    print("| params | gap, all | " + " | ".join(groups) + " | sigma | box | posture | lean | skating O (m/s) "
          "| jerk O (m/s³) | abs ln(P_O/P_G) |")
    print("|---|" + "---:|" * (len(groups) + 9))
    t_rows: list[dict] = []
    for label, params in ABLATION.items():
        rows = []
        for c in cases:
            c = dataclasses.replace(c, params={"posture-amplitude": params})
            res = runner.run_case(c, ["posture-amplitude"], cache, dtw=False).rows
            rows += [r for r in res if r["method"] == "posture-amplitude"]
            if label == "defaults":  # the identity baseline, once
                t_rows += [r for r in res if r["method"] == "identity"]
        per = [abs(math.log(r["period_O_s"] / r["period_G_s"])) for r in rows
               if r["period_O_s"] > 0 and r["period_G_s"] > 0]
        cells = [med([r["gap_closed"] for r in rows])]
        cells += [med([r["gap_closed"] for r in rows if r["group"] == g]) for g in groups]
        cells += [med([r[k] for r in rows]) for k in ("sigma_term", "box_term", "posture_term", "lean_term")]
        cells += [med([r["skating_O_mps"] for r in rows]), med([r["jerk_O_mps3"] for r in rows]), med(per)]
        fmt = ["{:+.3f}"] * (1 + len(groups)) + ["{:.2f}"] * 4 + ["{:.3f}", "{:.0f}", "{:.3f}"]
        print(f"| {label} | " + " | ".join(f.format(v) for f, v in zip(fmt, cells)) + " |", flush=True)
    per_t = [abs(math.log(r["period_O_s"] / r["period_G_s"])) for r in t_rows if r["period_O_s"] > 0 and r["period_G_s"] > 0]
    print("| (identity: O = T) | +0.000 | " + " | ".join("+0.000" for _ in groups) + " | "
          + " | ".join(f"{med([r[k] for r in t_rows]):.2f}" for k in ("sigma_term", "box_term", "posture_term", "lean_term"))
          + f" | {med([r['skating_O_mps'] for r in t_rows]):.3f} | {med([r['jerk_O_mps3'] for r in t_rows]):.0f} "
          f"| {med(per_t):.3f} |")
    return 0




def measure(label: str, b, e, t, repeat: int) -> list[str]:
    rows = []
    times = {}
    for est in ("variance-bbox", "posture-amplitude"):
        c = api.extract(b, e, estimator=est)
        ex = best(lambda: api.extract(b, e, estimator=est), repeat)
        ap = best(lambda: api.apply(c, t), repeat)
        times[est] = ex + ap
        extra = f"{best(lambda: api.apply(c, t, feet='off'), repeat):.3f}"
        rows.append((label, est, ex, ap, extra))
    ratio = times["posture-amplitude"] / times["variance-bbox"]
    return [f"| {lab} | {est} | {ex:.3f} | {ap:.3f} | {extra or '–'} | "
            f"{f'{ratio:.2f}' if est == 'posture-amplitude' else '–'} |" for lab, est, ex, ap, extra in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=float, nargs="+", default=[4, 40, 400])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bandai", action="store_true", help="add the real dataset-2 case (needs USDEMO_DATA)")
    ap.add_argument("--ablation", action="store_true", help="the quality ablation table instead (needs USDEMO_DATA)")
    ap.add_argument("--subset", type=int, default=40, help="--ablation: cases to run (0 = all 132)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.ablation:
        if not os.environ.get("USDEMO_DATA"):
            print("--ablation needs USDEMO_DATA", file=sys.stderr)
            return 1
        return ablation(args.subset)
    print("| clips (frames B/E/T) | estimator | extract (s) | apply (s) | apply, --feet off (s) | ratio |")
    print("|---|---|---:|---:|---:|---:|")
    for n in args.cycles:
        b, e, t = humanoid_clips(n_cycles=n)
        label = f"synthetic, {n:g} cycles ({b.n_frames}/{e.n_frames}/{t.n_frames})"
        for line in measure(label, b, e, t, args.repeat):
            print(line, flush=True)
    if args.bandai:
        root = os.environ.get("USDEMO_DATA")
        if not root:
            print("--bandai needs USDEMO_DATA", file=sys.stderr)
            return 1
        d = Path(root) / "bandai" / "dataset-2"
        b, e, t = (api.read_clip(d / f"dataset-2_{n}_001.bvh") for n in ("walk_normal", "walk_exhausted", "run_normal"))
        for line in measure(f"Bandai d2 walk exhausted -> run ({b.n_frames}/{e.n_frames}/{t.n_frames})",
                            b, e, t, args.repeat):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
