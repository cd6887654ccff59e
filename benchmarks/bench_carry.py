"""Speed of ``usdemo learn`` on the shared library and what ``--carry`` adds to apply.

    USDEMO_DATA=/work/shared/data python benchmarks/bench_carry.py [--frames 20000] [--repeat 3] [--no-learn]

learn: ``usdemo learn benchmarks/library/bandai.toml`` (every clip read, measured, every pair of
actions fitted, the held-out quality of each, the layer written), wall clock and CPU seconds, once.
Target: under a minute on 2 cores.

apply: the 22-joint humanoid of :mod:`usdemo.samples`; a neutral walk B and an emotional walk E
(amplitude x1.9) give a relation-aware component, applied to a neutral run T of about
``--frames`` frames, plain and through a carry layer learned from the samples (walk and run in
four styles; :mod:`tests.test_carry`'s library), best of ``--repeat``. The carry path recognises
T's action (its signature: one pass over its frames), predicts the parts and applies them.
Target: under 10 % more than plain apply.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from usdemo import api, samples
from usdemo.carry import layer, learn, library
from usdemo.carry import transfer as carry_transfer
from best_time import best

HERE = Path(__file__).resolve().parent
STYLES = {"flip": ({"amplitude": 2.0}, {"amplitude": 0.5}), "big": ({"amplitude": 1.5}, {"amplitude": 1.5}),
          "small": ({"amplitude": 0.7}, {"amplitude": 0.7}), "bent": ({"lean": 14.0}, {"lean": 2.0})}




def bench_learn() -> None:
    if not os.environ.get("USDEMO_DATA"):
        print("learn: skipped (USDEMO_DATA is not set)")
        return
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "usdemo", "learn", str(HERE / "library" / "bandai.toml"), "-o",
                        str(Path(tmp) / "c.carry.usda")], check=True)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        print(f"| usdemo learn benchmarks/library/bandai.toml | {wall:.1f} s wall | {cpu:.1f} s CPU |")


def bench_apply(frames: int, repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        lines = ['data_root = "."', 'neutral = "normal"']
        for action, gait in (("walk", samples.neutral_walk), ("run", samples.neutral_run)):
            api.write_clip(gait(n_cycles=3.0), root / f"{action}_normal.usda")
            lines += ["[[entry]]", f'action = "{action}"', 'style = "normal"', f'files = ["{action}_normal.usda"]']
            for style, ov in STYLES.items():
                api.write_clip(gait(n_cycles=3.0, **ov[0 if action == "walk" else 1]), root / f"{action}_{style}.usda")
                lines += ["[[entry]]", f'action = "{action}"', f'style = "{style}"',
                          f'files = ["{action}_{style}.usda"]']
        (root / "lib.toml").write_text("\n".join(lines), encoding="utf-8")
        model = learn.learn(library.load_library(root / "lib.toml"))
        model = layer.load_carry(layer.save_carry(model, root / "c.carry.usda"))
    b = samples.neutral_walk(n_cycles=3.0)
    e = samples.neutral_walk(n_cycles=3.0, amplitude=1.9)
    comp = api.extract(b, e, estimator="relation-aware")
    cadence = samples.NEUTRAL_RUN.cadence
    t = samples.neutral_run(n_cycles=max(3.0, frames * cadence / 30.0))
    _, d = carry_transfer.apply(comp, t, model)
    assert d.pair is not None, d.message
    plain = best(lambda: api.apply(comp, t), repeat)
    carried = best(lambda: carry_transfer.apply(comp, t, model), repeat)
    print(f"| apply, {t.n_frames} frames x {t.n_joints} joints | plain {plain:.3f} s | --carry {carried:.3f} s "
          f"| +{100 * (carried / plain - 1):.1f} % |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-learn", action="store_true")
    args = ap.parse_args()
    if not args.no_learn:
        bench_learn()
    bench_apply(args.frames, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
