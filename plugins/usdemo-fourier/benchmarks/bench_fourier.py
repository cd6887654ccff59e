"""Speed of the fourier estimator: prints a table (no assertions; run it by hand).

    USDEMO_DATA=../shared/data python plugins/usdemo-fourier/benchmarks/bench_fourier.py

Cases: a Bandai dataset-2 walk pair onto a run (when USDEMO_DATA is set), the procedural
humanoid, and a long synthetic chain. Columns: frames of B, E, T, joints, best of 3 for
cycle detection of B, estimate(B, E) and apply(component, T).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import usdemo
from usdemo import testing
from usdemo_fourier import SPEC, estimator, period

P = SPEC.resolve  # every parameter, typed, as the host hands them over

DETECT = {"min_period": 0.25, "max_period": 4.0, "min_periodicity": 0.6}


def _best(fn, repeat=3):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    cases = []
    data = os.environ.get("USDEMO_DATA")
    d2 = Path(data or "") / "bandai/dataset-2"
    if data and d2.is_dir():
        b, e, t = (usdemo.read_clip(d2 / f"dataset-2_{n}.bvh")
                   for n in ("walk_normal_001", "walk_exhausted_001", "run_normal_001"))
        cases.append(("bandai walk/exhausted -> run", b, e, t))
    cases.append(("procedural humanoid", *testing.humanoid_clips(n_cycles=4)))
    long = dict(n_joints=60, amplitude=20.0, speed=100.0)
    cases.append(("chain 60 joints, 10k frames", testing.swinging_chain(n_frames=10000, **long),
                  testing.swinging_chain(n_frames=10000, period=1.2, **long),
                  testing.swinging_chain(n_frames=10000, period=0.7, **long)))
    print(f"{'case':30s} {'F_B':>6s} {'F_E':>6s} {'F_T':>6s} {'J':>4s} {'detect ms':>9s} "
          f"{'estimate ms':>11s} {'apply ms':>8s}")
    for name, b, e, t in cases:
        t_det, _ = _best(lambda: period.detect_cycle(b, **DETECT))
        t_est, comp = _best(lambda: estimator.estimate(b, e, P({})))
        t_app, _ = _best(lambda: estimator.apply(comp, t, 1.0, P({})))
        print(f"{name:30s} {b.n_frames:6d} {e.n_frames:6d} {t.n_frames:6d} {b.n_joints:4d} "
              f"{t_det * 1e3:9.1f} {t_est * 1e3:11.1f} {t_app * 1e3:8.1f}")


if __name__ == "__main__":
    main()
