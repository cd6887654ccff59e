"""Speed of the posture-amplitude estimator beside the default (variance-bbox), same inputs.

    python benchmarks/bench_posture_amplitude.py [--cycles 4 40 400] [--repeat 3]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_posture_amplitude.py --bandai

Synthetic: the 22-joint humanoid of :mod:`usdemo.samples` (neutral walk B, tired walk E, neutral
run T) with ``--cycles`` gait cycles each (400 cycles: about 13,000 frames for B). --bandai adds
the real dataset-2 case walk normal/exhausted 001 -> run normal 001 (273, 289 and 200 frames).
For each estimator: extract (B, E), apply (onto T) and, for posture-amplitude, apply without the
foot lock, which is its costliest step (forward kinematics of O). Wall-clock seconds, best of
``--repeat``; the ratio column is posture-amplitude's extract + apply over variance-bbox's.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

from usdemo import api
from usdemo.testing import humanoid_clips


def best(fn, repeat: int) -> float:
    out = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - start)
    return out


def measure(label: str, b, e, t, repeat: int) -> list[str]:
    rows = []
    times = {}
    for est in ("variance-bbox", "posture-amplitude"):
        c = api.extract(b, e, estimator=est)
        ex = best(lambda: api.extract(b, e, estimator=est), repeat)
        ap = best(lambda: api.apply(c, t), repeat)
        times[est] = ex + ap
        extra = ""
        if est == "posture-amplitude":
            extra = f"{best(lambda: api.apply(c, t, params={'foot_lock': 'off'}), repeat):.3f}"
        rows.append((label, est, ex, ap, extra))
    ratio = times["posture-amplitude"] / times["variance-bbox"]
    return [f"| {lab} | {est} | {ex:.3f} | {ap:.3f} | {extra or '–'} | "
            f"{f'{ratio:.2f}' if est == 'posture-amplitude' else '–'} |" for lab, est, ex, ap, extra in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=float, nargs="+", default=[4, 40, 400])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bandai", action="store_true", help="add the real dataset-2 case (needs USDEMO_DATA)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    print("| clips (frames B/E/T) | estimator | extract (s) | apply (s) | apply, no foot lock (s) | ratio |")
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
