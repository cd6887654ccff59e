"""Speed of the BVH writer: prints a table (no assertions; run it by hand).

    python plugins/usdemo-bvh-writer/benchmarks/bench_write.py

Cases: the longest real file of the shared data (when USDEMO_DATA is set) and synthetic
clips up to 20,000 frames x 60 joints. Columns: total write time, the MOTION formatting alone,
and np.savetxt on the same array for comparison (its per-row Python loop).
"""
from __future__ import annotations

import io
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import usdemo
from usdemo import testing
from usdemo_bvh_writer.writer import motion_text, write_bvh


def _best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    clips = []
    data = os.environ.get("USDEMO_DATA")
    if data and (Path(data) / "bvh-quirks/assimp__01_03.bvh").is_file():
        clips.append(("assimp__01_03.bvh", usdemo.read_clip(Path(data) / "bvh-quirks/assimp__01_03.bvh")))
    for frames, joints in ((1000, 30), (20000, 60)):
        clips.append((f"synthetic {frames}x{joints}",
                      testing.swinging_chain(n_frames=frames, n_joints=joints, speed=100.0,
                                             amplitude=np.linspace(5, 40, joints))))
    print(f"{'clip':24s} {'frames':>7s} {'joints':>6s} {'values':>9s} {'write s':>8s} "
          f"{'format s':>8s} {'savetxt s':>9s} {'MB':>6s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, clip in clips:
            out = Path(tmp) / "out.bvh"
            t_write = _best(lambda: write_bvh(clip, out, {}))
            text = out.read_text()
            rows = np.loadtxt(io.StringIO(text.split("Frame Time:")[1].split("\n", 1)[1]), ndmin=2)
            t_fmt = _best(lambda: motion_text(rows, "%.10g"))
            t_savetxt = _best(lambda: np.savetxt(io.StringIO(), rows, fmt="%.10g"), repeat=1)
            print(f"{name:24s} {clip.n_frames:7d} {clip.n_joints:6d} {rows.size:9d} {t_write:8.3f} "
                  f"{t_fmt:8.3f} {t_savetxt:9.3f} {out.stat().st_size / 1e6:6.1f}")


if __name__ == "__main__":
    main()
