"""Benchmark: the BVH reader against np.loadtxt of the same MOTION block.

Generates, in a temporary directory, a BVH of FRAMES frames and JOINTS joints (a root with 6
channels and limbs of 3-channel joints, each limb ending in an End Site; smooth random motion
printed with 6 decimals: about 35 MB for 20,000 x 60) and prints one table, best of REPEATS:

- np.loadtxt of the MOTION rows (the yardstick; ``skiprows`` past the header), and for the
  record the two other bulk parsers one might use, np.fromstring and float(split()),
- reading the clip (``usdemo.api.read_clip``),
- reading + forward kinematics of every frame (``clip.world()``),
- ``usdemo convert`` to .usdc in-process, when that command exists,
- peak traced memory of one read (tracemalloc), against the float64 size of the motion block,
  and the growth of the peak resident set over one read in a fresh process after one warm-up
  read (this counts what tracemalloc cannot see: polars' own buffers and the file's pages it
  maps; not the one-time imports and library pages).

The rows are parsed by polars when the ``fast`` extra is installed (the table says which, and
prints the numpy-only read beside it); ``USDEMO_BVH_PARSER=numpy`` forces numpy throughout.

Targets: read <= 1.2x loadtxt; read + FK <= 2x; peak memory < 4x the motion's float64 size;
convert <= 3x (the writer's).

    python benchmarks/bench_bvh.py [--frames 20000] [--joints 60] [--repeats 3]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from usdemo.bvh import fast_rows

PARSER = "polars" if fast_rows.available() else "np.loadtxt"


def generate_bvh(path: Path, frames: int, joints: int, seed: int = 1) -> int:
    """Write the benchmark BVH; returns the number of header lines before the first row."""
    rng = np.random.default_rng(seed)
    limbs = 6
    lines = ["HIERARCHY", "ROOT Hips", "{", "\tOFFSET 0 0 0",
             "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    rest = joints - 1
    sizes = [rest // limbs + (1 if i < rest % limbs else 0) for i in range(limbs)]
    k = 1
    for limb, size in enumerate(sizes):
        depth_pad = []
        for d in range(size):
            pad = "\t" * (d + 1)
            off = rng.normal(0, 6, 3)
            lines += [f"{pad}JOINT L{limb}_J{k}", f"{pad}{{", f"{pad}\tOFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}",
                      f"{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation"]
            depth_pad.append(pad)
            k += 1
        if size:
            pad = depth_pad[-1] + "\t"
            lines += [f"{pad}End Site", f"{pad}{{", f"{pad}\tOFFSET 0 4 0", f"{pad}}}"]
        for pad in reversed(depth_pad):
            lines.append(f"{pad}}}")
    lines.append("}")
    n_channels = 6 + 3 * (joints - 1)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    t = np.arange(frames)[:, None] / 30.0
    freq = rng.uniform(0.3, 3.0, (1, n_channels))
    phase = rng.uniform(0, 2 * np.pi, (1, n_channels))
    amp = rng.uniform(5, 170, (1, n_channels))
    motion = amp * np.sin(t * freq + phase)
    motion[:, :3] = np.cumsum(rng.normal(0, 0.5, (frames, 3)), axis=0) + [0, 95, 0]
    with open(path, "w", newline="\n") as f:
        f.write("\n".join(lines) + "\n")
        np.savetxt(f, motion, fmt="%.6f")
    return len(lines)


def best_interleaved(steps: dict, repeats: int) -> dict:
    """Best time of each step over ``repeats`` rounds, the steps interleaved within a round so
    that a busy machine slows them alike."""
    times: dict = {name: [] for name in steps}
    for _ in range(repeats):
        for name, fn in steps.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: min(ts) for name, ts in times.items()}


def _breakdown_steps(path: Path) -> dict:
    """The reader's stages on their own: parsing, channel conversion, Clip construction."""
    from usdemo.bvh.convert import joint_motion, make_clip
    from usdemo.bvh.hierarchy import parse_hierarchy
    from usdemo.bvh.fast_rows import polars_rows
    from usdemo.bvh.motion import parse_motion_header, read_rows
    from usdemo.bvh.tokens import TokenStream

    def parse():
        with open(path, encoding="utf-8", newline=None) as f:
            ts = TokenStream(f, str(path))
            h = parse_hierarchy(ts)
            header = parse_motion_header(ts)
            rows = polars_rows(path, header.first_row_line, h.n_channels)
            return h, rows if rows is not None else read_rows(f, h.n_channels, header, path)

    h, rows = parse()
    keep, t, q = joint_motion(h, rows)
    return {
        f"  of which: hierarchy + rows ({PARSER})": parse,
        "  of which: channels -> arrays": lambda: joint_motion(h, rows),
        "  of which: Clip construction + checks": lambda: make_clip(h, keep, t, q, 30.0,
                                                                   meters_per_unit=0.01),
    }


_RSS_SCRIPT = """
import sys
import numpy as np
from usdemo.api import read_clip
import usdemo.bvh.fast_rows

def rss(field):
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(field))

if sys.argv[2] == "read_clip":
    # one warm-up read of a 5 MB file: the first read's lazy imports, polars' import and the
    # pages of its library that a big parse touches (13 MB) are the process's, not the read's
    read_clip(sys.argv[4])
base = rss("VmRSS:")
result = read_clip(sys.argv[1]) if sys.argv[2] == "read_clip" else np.loadtxt(sys.argv[1], skiprows=int(sys.argv[3]))
print(rss("VmHWM:") - base)
"""


def peak_rss_bytes(path: Path, what: str, skip: int, parser: str | None = None) -> int | None:
    """Growth of the peak resident set over one read in a fresh process (everything: numpy,
    polars' own buffers and threads, the file's mapped pages), or None off Linux."""
    if not Path("/proc/self/status").exists():
        return None
    env = dict(os.environ)
    if parser:
        env["USDEMO_BVH_PARSER"] = parser
    small = path.with_name("rss-warm-up.bvh")
    if not small.exists():
        generate_bvh(small, 2500, 60)  # over fast_rows.MIN_BYTES: polars is used and warmed
    out = subprocess.run([sys.executable, "-c", _RSS_SCRIPT, str(path), what, str(skip), str(small)],
                         capture_output=True, text=True, check=True, env=env)
    return int(out.stdout.strip())


def peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        result = fn()
        peak = tracemalloc.get_traced_memory()[1] - base
        del result
    finally:
        tracemalloc.stop()
    return peak


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--joints", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)

    from usdemo.api import read_clip
    from usdemo.cli import COMMANDS
    from usdemo.cli import main as cli_main

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.bvh"
        skip = generate_bvh(path, args.frames, args.joints)
        size_mb = path.stat().st_size / 1e6
        baseline = np.loadtxt(path, skiprows=skip)
        motion_bytes = baseline.nbytes
        clip = read_clip(path)  # warm up imports and the page cache
        assert clip.n_frames == args.frames
        np.testing.assert_array_equal(clip.translations[:, 0], baseline[:, :3])

        data = path.read_bytes()
        block = data[data.index(b"Frame Time") :].split(b"\n", 1)[1]  # the MOTION rows
        del data
        steps = {
            "np.loadtxt of the MOTION block": lambda: np.loadtxt(path, skiprows=skip),
            "  (np.fromstring(rows, sep=' '))": lambda: np.fromstring(block, sep=" "),
            "  (np.array(rows.split(), float))": lambda: np.array(block.split(), dtype=float),
            f"read_clip (rows by {PARSER})": lambda: read_clip(path),
            **_breakdown_steps(path),
            "read_clip + clip.world()": lambda: read_clip(path).world(),
        }
        if "convert" in COMMANDS:
            out = Path(tmp) / "bench.usdc"

            def convert() -> None:
                with contextlib.redirect_stdout(io.StringIO()):
                    rc = cli_main(["convert", str(path), "-o", str(out), "--force"])
                assert rc == 0

            steps["usdemo convert -> .usdc (in-process)"] = convert
        timings = best_interleaved(steps, args.repeats)
        t_load = timings["np.loadtxt of the MOTION block"]
        rows = list(timings.items())
        if fast_rows.available():
            os.environ[fast_rows.PARSER_VARIABLE] = "numpy"
            numpy_read = best_interleaved({"read": lambda: read_clip(path)}, args.repeats)["read"]
            del os.environ[fast_rows.PARSER_VARIABLE]
            rows.insert(1, ("  (read_clip, rows by np.loadtxt)", numpy_read))
        peak = peak_bytes(lambda: read_clip(path))
        peak_load = peak_bytes(lambda: np.loadtxt(path, skiprows=skip))
        rss = peak_rss_bytes(path, "read_clip", skip)
        rss_load = peak_rss_bytes(path, "loadtxt", skip)

    print(f"BVH: {args.frames} frames x {args.joints} joints ({clip.n_joints} with End Sites), "
          f"{baseline.shape[1]} channels, {size_mb:.1f} MB; best of {args.repeats}")
    print(f"{'step':40s} {'seconds':>8s} {'x loadtxt':>10s}")
    for name, sec in rows:
        print(f"{name:40s} {sec:8.3f} {sec / t_load:10.2f}")
    print(f"{'peak traced memory, read_clip':40s} {peak / 1e6:7.1f}M {peak / motion_bytes:9.2f}x motion float64 "
          f"({motion_bytes / 1e6:.1f} MB)")
    print(f"{'peak traced memory, np.loadtxt':40s} {peak_load / 1e6:7.1f}M {peak_load / motion_bytes:9.2f}x")
    if rss is not None:
        print(f"{'peak RSS growth, read_clip (fresh proc)':40s} {rss / 1e6:7.1f}M {rss / motion_bytes:9.2f}x")
        print(f"{'peak RSS growth, np.loadtxt (fresh proc)':40s} {rss_load / 1e6:7.1f}M {rss_load / motion_bytes:9.2f}x")
    clip_bytes = clip.translations.nbytes + clip.rotations.nbytes
    print(f"{'the clip arrays themselves':40s} {clip_bytes / 1e6:7.1f}M {clip_bytes / motion_bytes:9.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
