"""The feet stage (usdemo.feet.plant): its cost beside the estimators', and its choices ablated.

    python benchmarks/bench_feet.py [--frames 1000 5000 20000] [--repeat 3]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_feet.py --ablation [--subset 24]

Speed: the 22-joint humanoid of :mod:`usdemo.samples` (neutral walk B, tired walk E, neutral run
T with as many cycles as give ``--frames`` frames of T). Per estimator: its apply alone (through
the host with ``feet="off"``) and the feet stage on its output, each step of the stage apart
(the root lock, one leg-IK pass) and T's forward kinematics for scale. Wall-clock seconds, best
of ``--repeat``.

--ablation: the shipped case files (``--subset N`` of them, spread over relations, groups and
styles as ``usdemo evaluate --subset`` does). Every estimator's raw output (``feet="off"``) is
made once per case; each row then runs the stage with one choice changed. Columns, per
estimator: median share of the gap closed, median foot skating of O (T's in the last row) and
the number of cases where O skates more than T.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

import numpy as np

from usdemo import api
from usdemo.feet import IK_MAX, plant
from best_time import best

ESTIMATORS = ("variance-bbox", "posture-amplitude", "relation-aware", "fourier")

#: row label -> plant() keyword arguments (one choice changed from the defaults at a time)
ABLATION: dict[str, dict] = {
    "off (the estimator's own feet)": {"mode": "off"},
    "defaults": {},
    "mode=target": {"mode": "target"},
    "ik=false (root lock only)": {"ik": False},
    "ik_until=0 (every pass)": {"ik_until": 0.0},
    "ik_until=0, ik_max=0.15": {"ik_until": 0.0, "ik_max": 0.15},
    "roll=false": {"roll": False},
    "roll=false, ik_passes=1, ik_until=0 (posture-amplitude's own, before)": {"roll": False, "ik_passes": 1,
                                                                              "ik_until": 0.0},
    "ik_passes=1": {"ik_passes": 1},
    "ik_passes=3": {"ik_passes": 3},
    "smoothing=0": {"smoothing": 0.0},
}




def speed(frames: list[int], repeat: int) -> None:
    from usdemo import samples
    from usdemo.clip_ops import retime
    from usdemo.feet.ik import hold_feet
    from usdemo.feet.lock import lock_root

    print("| frames of T | estimator | apply, --feet off (s) | feet stage (s) | root lock (s) | one IK pass (s) "
          "| FK of T (s) | stage / apply |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for n in frames:
        per_cycle = samples.neutral_run(n_cycles=1.0).n_frames
        t = samples.neutral_run(n_cycles=max(1.0, n / per_cycle))
        b, e = samples.neutral_walk(), samples.tired_walk()
        for est in ESTIMATORS:
            try:
                c = api.extract(b, e, estimator=est)
                raw = api.apply(c, t, feet="off")
            except Exception as exc:  # noqa: BLE001 - a refusal is a row, not a crash
                print(f"| {t.n_frames} | {est} | refused: {exc} | | | | | |")
                continue
            tt = retime(t, raw.n_frames)
            ap = best(lambda: api.apply(c, t, feet="off"), repeat)
            st = best(lambda: plant(t, raw), repeat)
            lk = best(lambda: lock_root(tt, raw, "planted", 0.5), repeat)
            tr = lock_root(tt, raw, "planted", 0.5)
            ik = best(lambda: hold_feet(tt, tr, raw.rotations, max_shift=IK_MAX), repeat)
            fk = best(lambda: t.world(), repeat)
            print(f"| {t.n_frames} | {est} | {ap:.3f} | {st:.3f} | {lk:.3f} | {ik:.3f} | {fk:.3f} | {st / ap:.2f} |")


def ablation(subset: int) -> int:
    from usdemo.evaluate import cases as case_mod
    from usdemo.evaluate import runner
    from usdemo.metrics import style

    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "cases")
    cases = [c for f in sorted(os.listdir(here)) if f.startswith("bandai-dataset-") and f.endswith(".toml")
             for c in case_mod.load_cases(os.path.join(here, f))]
    cases = case_mod.subset(cases, subset) if subset else cases
    cache = runner._Cache(None)
    results: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    for case in cases:
        b, e, t = cache.clip(case.B), cache.clip(case.E), cache.clip(case.T)
        ref = runner._reference(case, b, e, t, cache, dtw=False)
        s_t = ref.row["skating_T_mps"]
        for est in ESTIMATORS:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    raw = api.transfer(b, e, t, estimator=est, feet="off", intensity=case.intensity)[0]
            except Exception:  # noqa: BLE001 - the estimator refused the case (fourier: aperiodic)
                continue
            for label, kw in ABLATION.items():
                kw = dict(kw)
                mode = kw.pop("mode", "planted")
                o = plant(t, raw, mode, **kw)
                row = runner._measure(o, style.style_stats(o), t, ref, dtw=False, moves=True)
                results.setdefault((label, est), []).append((row["gap_closed"], row["skating_O_mps"], s_t))
    med = lambda xs: float(np.nanmedian(xs)) if len(xs) else math.nan  # noqa: E731
    print(f"{len(cases)} cases; medians over the cases each estimator accepts")
    print("| feet stage | " + " | ".join(f"{e}: gap | {e}: skating O | {e}: O > T" for e in ESTIMATORS) + " |")
    print("|---|" + "---:|" * (3 * len(ESTIMATORS)))
    for label in ABLATION:
        cells = []
        for est in ESTIMATORS:
            r = np.array(results.get((label, est), []), dtype=float).reshape(-1, 3)
            worse = int(np.sum(r[:, 1] > r[:, 2] + 1e-12)) if len(r) else 0
            cells += [f"{med(r[:, 0]):+.3f}", f"{med(r[:, 1]):.3f}", f"{worse}/{len(r)}"]
        print(f"| {label} | " + " | ".join(cells) + " |")
    t_skating = [s for (label, _), rows in results.items() if label == next(iter(ABLATION)) for _, _, s in rows]
    print(f"| (T: skating) | {med(np.array(t_skating)):.3f} | | |")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ablation", action="store_true")
    ap.add_argument("--subset", type=int, default=24)
    args = ap.parse_args(argv)
    if args.ablation:
        if not os.environ.get("USDEMO_DATA"):
            print("--ablation needs USDEMO_DATA (the shared data folder)", file=sys.stderr)
            return 2
        return ablation(args.subset)
    speed(args.frames, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
