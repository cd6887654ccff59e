"""Benchmark: ``usdemo convert`` of a big BVH to UsdSkel, against np.loadtxt of its MOTION block.

Generates a BVH of FRAMES frames and JOINTS joints (root 6 channels, others 3; random smooth
motion) in a temporary directory and prints one table: the best of REPEATS runs of

- np.loadtxt of the MOTION rows (the yardstick),
- reading the clip (BVH reader),
- writing the layer (.usdc and .usda, writer only),
- ``usdemo convert`` in-process (read + write + provenance hashing), and as a subprocess
  (adds interpreter start-up and the pxr import),
- ``usdemo check`` of the .usdc.

Target: convert to .usdc end to end under 3x np.loadtxt.

    python benchmarks/bench_convert.py [--frames 20000] [--joints 60] [--repeats 3]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from best_time import best


def generate_bvh(path: Path, frames: int, joints: int, seed: int = 0) -> None:
    """A BVH with a chain-and-branch hierarchy: joint j's parent is (j - 1) // 2 (a binary tree)."""
    rng = np.random.default_rng(seed)
    children: dict[int, list[int]] = {j: [] for j in range(joints)}
    for j in range(1, joints):
        children[(j - 1) // 2].append(j)
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        pad = "\t" * depth
        kind = "ROOT" if j == 0 else "JOINT"
        off = rng.normal(0, 8, 3) if j else np.zeros(3)
        lines.append(f"{pad}{kind} J{j}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}")
        if j == 0:
            lines.append(f"{pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation")
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            lines.append(f"{pad}\tEnd Site")
            lines.append(f"{pad}\t{{")
            lines.append(f"{pad}\t\tOFFSET 0 5 0")
            lines.append(f"{pad}\t}}")
        lines.append(f"{pad}}}")

    emit(0, 0)
    t = np.arange(frames) / 30.0
    phase = rng.uniform(0, 2 * np.pi, (1, 3 + 3 * joints))
    amp = rng.uniform(5, 60, (1, 3 + 3 * joints))
    motion = amp * np.sin(t[:, None] * rng.uniform(0.5, 3, (1, 3 + 3 * joints)) + phase)
    motion[:, :3] += [0, 90, 0]
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
        np.savetxt(f, motion, fmt="%.6f")




def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--joints", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()

    from usdemo.api import read_clip, write_clip
    from usdemo.cli import main as cli_main

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        bvh = d / "big.bvh"
        generate_bvh(bvh, a.frames, a.joints)
        text = bvh.read_text()
        skip = text[:text.index("Frame Time:")].count("\n") + 1
        size_mb = bvh.stat().st_size / 1e6

        rows: list[tuple[str, float]] = []
        rows.append(("np.loadtxt MOTION block", best(lambda: np.loadtxt(bvh, skiprows=skip), a.repeats)))
        clip = read_clip(bvh)
        rows.append(("read_clip (BVH reader)", best(lambda: read_clip(bvh), a.repeats)))
        rows.append(("write .usdc (writer only)",
                     best(lambda: write_clip(clip, d / "w.usdc", force=True), a.repeats)))
        rows.append(("write .usda (writer only)",
                     best(lambda: write_clip(clip, d / "w.usda", force=True), a.repeats)))

        def convert(ext: str) -> None:
            with contextlib.redirect_stdout(io.StringIO()):
                code = cli_main(["convert", str(bvh), "-o", str(d / f"c{ext}"), "--force"])
            assert code == 0

        rows.append(("usdemo convert -> .usdc (in-process)", best(lambda: convert(".usdc"), a.repeats)))
        rows.append(("usdemo convert -> .usda (in-process)", best(lambda: convert(".usda"), a.repeats)))

        def convert_subprocess() -> None:
            subprocess.run([sys.executable, "-m", "usdemo", "convert", str(bvh), "-o", str(d / "s.usdc"),
                            "--force"], check=True, stdout=subprocess.DEVNULL)

        rows.append(("usdemo convert -> .usdc (subprocess)", best(convert_subprocess, a.repeats)))

        def check() -> None:
            with contextlib.redirect_stdout(io.StringIO()):
                assert cli_main(["check", str(d / "c.usdc")]) == 0

        rows.append(("usdemo check .usdc", best(check, a.repeats)))

        base = rows[0][1]
        print(f"BVH: {a.frames} frames x {a.joints} joints ({3 + 3 * a.joints} channels), {size_mb:.1f} MB; "
              f"best of {a.repeats}")
        print(f"{'step':40s} {'seconds':>8s} {'x loadtxt':>10s}")
        for name, sec in rows:
            print(f"{name:40s} {sec:8.3f} {sec / base:10.2f}")
        usdc = (d / "c.usdc").stat().st_size / 1e6
        usda = (d / "c.usda").stat().st_size / 1e6
        print(f"output sizes: .usdc {usdc:.1f} MB, .usda {usda:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
