"""Speed of the transfer pipeline around the estimator: samples, demo, extract/apply, component I/O.

    python benchmarks/bench_transfer.py [--repeat 3]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_transfer.py   # adds a real Bandai row

Each row is the median wall-clock time of ``--repeat`` runs, in-process (interpreter start-up and
imports excluded). Speed goal: ``usdemo demo`` (the README's first command) in well under 5 s.
Estimator: the default (variance-bbox); the extract/apply rows include joint matching.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import tempfile
import time
from pathlib import Path

from usdemo import api, samples
from usdemo.cli import main


def _timed(fn, repeat: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def main_bench() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rows: list[tuple[str, str, float]] = []
    tmp = Path(tempfile.mkdtemp(prefix="bench_transfer."))

    t, clips = _timed(lambda: (samples.neutral_walk(), samples.tired_walk(), samples.neutral_run()), args.repeat)
    rows.append(("samples: 3 clips", f"{sum(c.n_frames for c in clips)} frames x 22 joints", t))

    for cycles in (2, 8, 32):
        walk, tired, run = (f(n_cycles=cycles) for f in (samples.neutral_walk, samples.tired_walk,
                                                         samples.neutral_run))
        t, comp = _timed(lambda: api.extract(walk, tired), args.repeat)
        rows.append((f"extract, {cycles} cycles", f"B {walk.n_frames} + E {tired.n_frames} frames", t))
        t, out = _timed(lambda: api.apply(comp, run), args.repeat)
        rows.append((f"apply, {cycles} cycles", f"T {run.n_frames} -> O {out.n_frames} frames", t))

    comp = api.extract(samples.neutral_walk(), samples.tired_walk())
    path = tmp / "c.emotion.usda"
    t, _ = _timed(lambda: api.save_component(comp, path, force=True), args.repeat)
    rows.append(("save_component", f"{len(comp.joints)} joints, {len(comp.values)} values", t))
    t, _ = _timed(lambda: api.load_component(path), args.repeat)
    rows.append(("load_component", f"{path.stat().st_size} bytes", t))

    def demo():
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["demo", "-o", str(tmp / "demo"), "--force"]) == 0
    t, _ = _timed(demo, args.repeat)
    rows.append(("usdemo demo (5 files)", "in-process", t))

    data = os.environ.get("USDEMO_DATA")
    if data:
        d = Path(data) / "bandai" / "dataset-2"
        files = [d / f"dataset-2_{n}_001.bvh" for n in ("walk_normal", "walk_exhausted", "run_normal")]
        if all(f.exists() for f in files):
            def real():
                with contextlib.redirect_stdout(io.StringIO()):
                    assert main(["transfer", "--neutral", str(files[0]), "--emotional", str(files[1]),
                                 str(files[2]), "-o", str(tmp / "real.usda"), "--force"]) == 0
            clips = [api.read_clip(f) for f in files]
            t, _ = _timed(real, args.repeat)
            rows.append(("usdemo transfer, Bandai BVH", " + ".join(str(c.n_frames) for c in clips) + " frames", t))

    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'case':<{w0}}  {'size':<{w1}}  {'median s':>9}")
    for name, size, t in rows:
        print(f"{name:<{w0}}  {size:<{w1}}  {t:9.4f}")
    print(f"({args.repeat} runs each; os.getloadavg() = {', '.join(f'{x:.2f}' for x in os.getloadavg())})")


if __name__ == "__main__":
    main_bench()
