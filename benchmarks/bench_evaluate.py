"""Speed of the evaluation: the metrics of one case, then the whole shipped case set.

    USDEMO_DATA=/work/shared/data python benchmarks/bench_evaluate.py [--estimator NAME ...] [--quick]

Table 1 times each metric on one dataset-2 case (B, E, T and one G of 200-470 frames each, read
once beforehand), best of 5. Table 2 runs every shipped case file through the baselines and the
estimators (reading included, no plots) and prints cases, methods, seconds and seconds per case.
Targets (issue 5): one case, all metrics with DTW, well under a second.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from best_time import best

REPO = Path(__file__).resolve().parents[1]
CASE_FILES = sorted((REPO / "benchmarks" / "cases").glob("*.toml"))




def table(headers, rows) -> str:
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(headers)]
    out = ["  ".join(h.ljust(w) for h, w in zip(headers, widths)),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))) for r in cells]
    return "\n".join(out)


def one_case(estimator: str) -> None:
    from usdemo import api
    from usdemo.evaluate.cases import load_cases
    from usdemo.metrics import alignment, distance, plausibility, style, timing
    from usdemo.motion import landmarks as common

    case = next(c for c in load_cases(REPO / "benchmarks" / "cases" / "bandai-dataset-2.toml")
                if c.name == "d2-walk-run-exhausted-1")
    t0 = time.perf_counter()
    b, e, t, g = (api.read_clip(p) for p in (case.B, case.E, case.T, case.G[0]))
    read = time.perf_counter() - t0
    o, _ = api.transfer(b, e, t, estimator=estimator)
    clips = {"B": b, "E": e, "T": t, "G": g, "O": o}

    def fresh(fn):
        # the metrics cache forward kinematics per clip object: time from a cold cache
        def run():
            common._world_cached.cache_clear()
            common._body_cached.cache_clear()
            fn()
        return run

    rows = [["read B, E, T, G (bvh)", "4 clips", f"{read * 1000:.0f}"]]
    rows.append([f"transfer ({estimator})", f"{b.n_frames}/{e.n_frames}/{t.n_frames} frames",
                 f"{best(lambda: api.transfer(b, e, t, estimator=estimator)) * 1000:.0f}"])
    for name, fn in [
        ("style stats (sigma, box, posture, lean)", lambda: [style.style_stats(c) for c in clips.values()]),
        ("gait period", lambda: [timing.gait_period(c) for c in clips.values()]),
        ("plausibility (skating, bones, jerk)", lambda: [plausibility.measure(c, reference=t) for c in clips.values()]),
        (f"DTW O ({o.n_frames}) vs G ({g.n_frames})", lambda: alignment.align(o, g)),
        ("style distance d(O,G), d(T,G)", lambda: (distance.style_distance(o, g), distance.style_distance(t, g))),
    ]:
        rows.append([name, "5 clips" if "DTW" not in name and "distance" not in name else "",
                     f"{best(fresh(fn)) * 1000:.0f}"])

    def all_metrics():
        common._world_cached.cache_clear()
        common._body_cached.cache_clear()
        st = {k: style.style_stats(c) for k, c in clips.items()}
        distance.mean_distance(st["O"], [st["G"]])
        distance.mean_distance(st["T"], [st["G"]])
        for c in clips.values():
            timing.gait_period(c)
            plausibility.measure(c, reference=t)
        alignment.align(o, g)
    rows.append(["ALL metrics of one case (cold caches)", "", f"{best(all_metrics) * 1000:.0f}"])
    print(f"Table 1: one case ({case.name}), best of 5\n")
    print(table(["step", "size", "ms"], rows))


def shipped(estimators: list[str] | None, quick: bool) -> None:
    from usdemo.evaluate import load_cases, run_cases, subset
    from usdemo.evaluate.cases import relations_of

    rows = []
    total_cases = total_s = 0.0
    for f in CASE_FILES:
        if f.suffix != ".toml":
            continue
        cases = load_cases(f)
        if quick:
            cases = subset(cases, 4)
        for rel in relations_of(cases):  # one run per relation: each reads its own clips
            run = run_cases([c for c in cases if c.relation == rel], estimators)
            n = len(run.results)
            rows.append([f.name, rel, n, len(run.methods), f"{run.seconds:.1f}", f"{run.seconds / max(n, 1):.2f}"])
            total_cases += n
            total_s += run.seconds
    rows.append(["TOTAL", "", int(total_cases), "", f"{total_s:.1f}", f"{total_s / max(total_cases, 1):.2f}"])
    print(f"\nTable 2: the shipped case files per relation{' (--quick: 4 cases each)' if quick else ''}, methods = "
          "identity, timing-only and the estimators; reading included, no plots\n")
    print(table(["case file", "relation", "cases", "methods", "seconds", "s/case"], rows))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--estimator", action="append", help="estimators (default: all registered)")
    ap.add_argument("--quick", action="store_true", help="4 cases per case file")
    args = ap.parse_args()
    if not os.environ.get("USDEMO_DATA"):
        print("bench_evaluate: set USDEMO_DATA to the shared motion data", file=sys.stderr)
        return 1
    print(f"cpus: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}\n")
    one_case((args.estimator or ["variance-bbox"])[0])
    shipped(args.estimator, args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
