"""How far each estimator moves a target as the intensity grows: the evidence behind the
intensity range each estimator declares on its record (``EstimatorSpec.intensity_range``).


    USDEMO_DATA=/work/shared/data python benchmarks/bench_intensity.py [--intensities -1,0.5,1,2,3,4,6]

Component: Bandai dataset-2 walk_normal_001 -> walk_exhausted_001; target: run_normal_001. For
each estimator and intensity s the table gives the joint rotation change from the target (degrees;
a retimed output is resampled to the target's frame count first, so timing adds to it), its 95th
percentile and maximum, the foot skating (m/s) and the largest ground penetration (m). An
intensity outside the estimator's declared range is applied anyway here (the range is what the
host enforces; this is what it is based on).
"""
from __future__ import annotations

import argparse
import os
import warnings
from pathlib import Path

import numpy as np

from usdemo import api
from usdemo import rotations as rot
from usdemo.metrics import plausibility
from usdemo.plugins import get_host
from usdemo.records import EstimatorSpec

PAIR = ("walk_normal_001", "walk_exhausted_001", "run_normal_001")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intensities", default="-1,0.5,1,2,3,4,6")
    args = ap.parse_args()
    root = os.environ.get("USDEMO_DATA")
    if not root:
        raise SystemExit("set USDEMO_DATA to the shared data folder")
    files = [Path(root) / "bandai" / "dataset-2" / f"dataset-2_{n}.bvh" for n in PAIR]
    warnings.simplefilter("ignore")
    b, e, t = (api.read_clip(f) for f in files)
    host = get_host()
    # the sweep goes past each declared range on purpose: the range is what it measures
    EstimatorSpec.check_intensity = lambda self, intensity: intensity
    print(f"{'estimator':<18} {'declared':<9} {'s':>5} {'p95 deg':>8} {'max deg':>8} {'skate':>6} {'pen m':>6}")
    for name in host.names("estimator"):
        spec = host.by_name("estimator", name)
        lo, hi = spec.intensity_range
        comp = api.extract(b, e, estimator=name)
        for s in (float(x) for x in args.intensities.split(",")):
            out = api.apply(comp, t, intensity=s, min_match=0)
            same = out if out.n_frames == t.n_frames else out.resample(t.n_frames)
            ang = np.degrees(rot.angle_between(same.rotations, t.rotations))
            p = plausibility.measure(out, reference=t)
            print(f"{name:<18} {f'{lo:g} to {hi:g}':<9} {s:>5g} {np.percentile(ang, 95):>8.0f} "
                  f"{ang.max():>8.0f} {p.skating:>6.2f} {p.penetration_max:>6.2f}")

if __name__ == "__main__":
    main()
