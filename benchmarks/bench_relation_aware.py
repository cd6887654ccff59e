"""Speed of the relation-aware estimator against reading its clips, and its ablation per relation.

    python benchmarks/bench_relation_aware.py [--frames 20000] [--repeat 3]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_relation_aware.py --ablation [--split tune] [--subset 0]

Speed: the 22-joint humanoid of :mod:`usdemo.samples` (neutral walk B, tired walk E, neutral run
T), each with enough gait cycles for about ``--frames`` frames, is written as BVH (the
usdemo-bvh-writer plugin; .usda without it) to a temporary folder and read back with the
registered reader. Timed, best of ``--repeat``, wall clock, seconds: the three reads, the
relation measure alone (B's signature and T's, their distance), extract (B, E) and apply (onto T)
of relation-aware, and of variance-bbox (the default) for scale. Target: extract + apply of
relation-aware within the three reads.

--ablation: the tables of docs/method.md ("Beyond the paper: relation-aware"). The shipped case
files (benchmarks/cases/bandai-dataset-*.toml), the cases of ``--split`` (``tune``, where the
defaults were chosen, or ``held-out``), ``--subset N`` of them spread over groups and styles as
``usdemo evaluate --subset`` does (0 = all), run through ``usdemo.evaluate.runner`` with
relation-aware at its defaults and with one choice changed per row (:data:`ABLATION`). Columns:
median share of the gap closed per relation and over all, the median distance terms, the median
foot skating of O (T's in the last row), in how many cases O's feet slide more than T's, and the
median relation measured per relation (the defaults' row).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from usdemo import api, samples
from usdemo.errors import UsdemoError
from usdemo.estimators.relation_aware import plugin as ra_plugin, relation

NAME = "relation-aware"
NAME_D_HALF = ra_plugin.PARAMS["d_half"].default
RELATIONS = ("same", "related", "gesture", "other")
FULL = {"posture_base": 1.0, "lean_base": 1.0, "amplitude_base": 1.0, "timing_base": 1.0, "shape_base": 1.0}

#: row label -> params changed from the defaults (one choice at a time)
ABLATION: dict[str, dict] = {
    "defaults": {},
    "relation=1 (full strength everywhere)": {"relation": 1.0},
    "relation=0 (the bases everywhere)": {"relation": 0.0},
    "full strength, no profile": {**FULL, "relation": 0.0, "shape_base": 0.0},
    "full strength, no amplitude map": {**FULL, "relation": 0.0, "amplitude_base": 0.0},
    "full strength, no timing": {**FULL, "relation": 0.0, "timing_base": 0.0},
    "phase=plane": {"phase": "plane"},
    "harmonics=2": {"harmonics": 2},
    "harmonics=6": {"harmonics": 6},
    "d_half=0.4": {"d_half": 0.4},
    "d_half=1.2": {"d_half": 1.2},
}


def ablation(split: str, subset: int) -> int:
    from usdemo.evaluate import cases as case_mod
    from usdemo.evaluate import runner

    here = Path(__file__).resolve().parent / "cases"
    cases = [c for f in sorted(here.glob("bandai-dataset-*.toml")) for c in case_mod.load_cases(f)]
    cases = [c for c in cases if c.split == split]
    cases = case_mod.subset(cases, subset) if subset else cases
    rels = [r for r in RELATIONS if any(c.relation == r for c in cases)]
    cache = runner._Cache(None)
    med = lambda xs: float(np.nanmedian(np.array(xs, dtype=float))) if len(xs) else math.nan  # noqa: E731
    print(f"{len(cases)} cases of split {split!r}; medians over them")
    print("| params | " + " | ".join(rels) + " | all | sigma | box | posture | lean | skating O (m/s) | "
          "O skates more than T | " + " | ".join(f"relation, {r}" for r in rels) + " |")
    print("|---|" + "---:|" * (2 * len(rels) + 7))
    t_rows: list[dict] = []
    for label, params in ABLATION.items():
        rows, measured = [], {r: [] for r in rels}
        for c in cases:
            c = dataclasses.replace(c, params={NAME: params})
            res = runner.run_case(c, [NAME], cache, dtw=False).rows
            rows += [dict(r, relation=c.relation) for r in res if r["method"] == NAME]
            if label == "defaults":
                t_rows += [r for r in res if r["method"] == "identity"]
                b, t = cache.clip(c.B), cache.clip(c.T)
                try:
                    sig_b, sig_t = relation.signature(b), relation.signature(t)
                    measured[c.relation].append(relation.relation_of(relation.distance(sig_b, sig_t), NAME_D_HALF))
                except (UsdemoError, ValueError, IndexError):
                    pass
        cells = [med([r["gap_closed"] for r in rows if r["relation"] == rel]) for rel in rels]
        cells += [med([r["gap_closed"] for r in rows])]
        cells += [med([r[k] for r in rows]) for k in ("sigma_term", "box_term", "posture_term", "lean_term")]
        cells += [med([r["skating_O_mps"] for r in rows])]
        text = [f"{v:+.3f}" for v in cells[:len(rels) + 1]] + [f"{v:.2f}" for v in cells[len(rels) + 1:-1]]
        text += [f"{cells[-1]:.3f}",
                 f"{sum(r['skating_O_mps'] > r['skating_T_mps'] for r in rows)}/{len(rows)}"]
        text += [f"{med(measured[r]):.2f}" if measured[r] else "" for r in rels]
        print(f"| {label} | " + " | ".join(text) + " |", flush=True)
    print("| (identity: O = T) | " + " | ".join("+0.000" for _ in rels) + " | +0.000 | "
          + " | ".join(f"{med([r[k] for r in t_rows]):.2f}" for k in ("sigma_term", "box_term", "posture_term",
                                                                     "lean_term"))
          + f" | {med([r['skating_O_mps'] for r in t_rows]):.3f} | | " + " | ".join("" for _ in rels) + " |")
    return 0


def best(fn, repeat: int) -> tuple[float, object]:
    out, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        out = min(out, time.perf_counter() - start)
    return out, result


def speed(frames: int, repeat: int) -> int:
    one = samples.neutral_walk(n_cycles=1.0).n_frames
    cycles = max(1.0, frames / one)
    clips = {"B": samples.neutral_walk(n_cycles=cycles), "E": samples.tired_walk(n_cycles=cycles),
             "T": samples.neutral_run(n_cycles=cycles * one / samples.neutral_run(n_cycles=1.0).n_frames)}
    tmp = Path(tempfile.mkdtemp(prefix="bench_relation_aware."))
    suffix = ".bvh"
    try:
        api.write_clip(clips["B"], tmp / "probe.bvh")
    except UsdemoError:
        suffix = ".usda"
    paths = {k: api.write_clip(c, tmp / f"{k}{suffix}") for k, c in clips.items()}
    t_read, read = best(lambda: {k: api.read_clip(p) for k, p in paths.items()}, repeat)
    b, e, t = read["B"], read["E"], read["T"]
    rows = [("read B, E, T", f"{b.n_frames}/{e.n_frames}/{t.n_frames} frames x {b.n_joints} joints ({suffix})",
             t_read)]
    t_rel, _ = best(lambda: relation.distance(relation.signature(b), relation.signature(t)), repeat)
    rows.append(("relation measure (B, T)", "signatures and distance", t_rel))
    totals = {}
    for est in (NAME, "variance-bbox"):
        t_ex, comp = best(lambda: api.extract(b, e, estimator=est), repeat)
        t_ap, out = best(lambda: api.apply(comp, t), repeat)
        totals[est] = t_ex + t_ap
        rows += [(f"extract ({est})", "B + E", t_ex), (f"apply ({est})", f"T -> O {out.n_frames} frames", t_ap)]
    print(f"| step | size | seconds |\n|---|---|---:|")
    for step, size, secs in rows:
        print(f"| {step} | {size} | {secs:.3f} |")
    print(f"\nrelation-aware extract + apply: {totals[NAME]:.3f} s = {totals[NAME] / t_read:.2f} x the three reads "
          f"(variance-bbox: {totals['variance-bbox'] / t_read:.2f} x)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ablation", action="store_true", help="the quality ablation instead (needs USDEMO_DATA)")
    ap.add_argument("--split", default="tune", choices=("tune", "held-out"))
    ap.add_argument("--subset", type=int, default=0, help="--ablation: cases to run (0 = all of the split)")
    args = ap.parse_args(argv)
    if args.ablation:
        return ablation(args.split, args.subset)
    return speed(args.frames, args.repeat)


if __name__ == "__main__":
    sys.exit(main())
