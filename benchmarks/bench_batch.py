"""Batch throughput: apply 4 emotion components to 100 real Bandai clips (400 layers).

    USDEMO_DATA=/work/shared/data python benchmarks/bench_batch.py [--targets 100] [--components 4]

The components are extracted once first (not timed: a library), then the same application-only
job runs as ``usdemo batch JOB --force`` with 1 local worker (in-process), 2 local workers
(process pool) and a 2-worker Dask LocalCluster (processes), each in its own directory. Items
per second = layers written / wall-clock seconds of the whole command (interpreter start,
imports, pool or cluster start-up included: what a farm job pays). ``item cpu s`` is the CPU time the workers spent in the items (from the
JSON report; imports and start-up excluded) and ``cpu/wall`` the cores the items actually got:
near 1 and 2 on an idle machine, lower when other processes share the cores. ``steady items/s``
counts from the first result to the last (start-up and the first task excluded). The outputs of the three runs are compared byte for byte. Prints a table.

Speed goal (issue 7): 2 workers at least 1.7x the throughput of 1. On a shared machine other
processes take cores too: the table prints the load average before and after each run.
"""
from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from usdemo.batch.runner import BatchOptions, run_batch

EMOTIONS = ("exhausted", "elderly", "youthful", "feminine")


def _data() -> Path:
    raw = os.environ.get("USDEMO_DATA")
    if not raw:
        sys.exit("bench_batch: set USDEMO_DATA to the shared motion data (e.g. /work/shared/data)")
    return Path(raw)


def _files(root: Path, n_targets: int, n_components: int) -> tuple[list[tuple[str, Path, Path]], list[Path]]:
    d2 = root / "bandai" / "dataset-2"
    pairs = [(e, d2 / "dataset-2_walk_normal_001.bvh", d2 / f"dataset-2_walk_{e}_001.bvh")
             for e in EMOTIONS[:n_components]]
    targets = sorted((root / "bandai" / "dataset-1").glob("*.bvh"))[:n_targets]
    missing = [p for _, a, b in pairs for p in (a, b) if not p.exists()]
    if missing or len(targets) < n_targets:
        sys.exit(f"bench_batch: missing data under {root}: {missing or 'dataset-1 targets'}")
    return pairs, targets


def _toml_list(paths: list[Path]) -> str:
    return "[\n" + "".join(f'  "{p}",\n' for p in paths) + "]"


def _frames(path: Path) -> int:
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("Frames:"):
                return int(line.split()[1])
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=100)
    ap.add_argument("--components", type=int, default=4, choices=range(1, len(EMOTIONS) + 1))
    ap.add_argument("--keep", metavar="DIR", help="work in DIR and keep it (default: a temp dir)")
    args = ap.parse_args()
    pairs, targets = _files(_data(), args.targets, args.components)
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="usdemo-bench-batch-"))
    work.mkdir(parents=True, exist_ok=True)

    lib_job = work / "library.toml"
    lib_job.write_text("[output]\ndir = \"library\"\n" + "".join(
        f'[components.{e}]\nneutral = "{a}"\nemotional = "{b}"\n' for e, a, b in pairs))
    t0 = time.perf_counter()
    lib = run_batch(lib_job, BatchOptions(workers=1, force=True, stream=io.StringIO()))
    if lib.exit_code:
        sys.exit(f"bench_batch: extraction failed: {[o.error for o in lib.outcomes if o.error]}")
    t_lib = time.perf_counter() - t0

    configs = [("local", 1, "in-process"), ("local", 2, "local pool"), ("dask", 2, "dask LocalCluster")]
    rows = []
    outputs = {}
    for executor, workers, label in configs:
        run_dir = work / f"{executor}-{workers}"
        run_dir.mkdir(exist_ok=True)
        job = run_dir / "job.toml"     # one name for every run: it is recorded in the outputs
        job.write_text('[output]\ndir = "out"\n' + "".join(
            f'[components.{e}]\nfile = "{work}/library/components/{e}.emotion.usda"\n' for e, _, _ in pairs)
            + f'[[apply]]\ncomponents = "*"\ntargets = {_toml_list(targets)}\n')
        report = run_dir / "report.json"
        cmd = [sys.executable, "-m", "usdemo", "batch", str(job), "--executor", executor,
               "--workers", str(workers), "--force", "--no-progress-bar", "--report", str(report)]
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
        if proc.returncode not in (0, 1):
            sys.exit(f"bench_batch: {' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
        rep = json.loads(report.read_text())
        s = rep["summary"]["total"]
        ends = sorted(i["finished_at"] for i in rep["items"] if i["finished_at"] is not None)
        # after the first result: pool/cluster start-up and the first task excluded
        steady = (len(ends) - 1) / (ends[-1] - ends[0]) if len(ends) > 1 and ends[-1] > ends[0] else 0.0
        rows.append((label, workers, s["done"], s["failed"], wall, s["done"] / wall, load0, load1,
                     s["cpu_seconds"], steady))
        outputs[label] = {p.relative_to(run_dir / "out").as_posix(): p.read_bytes()
                          for p in sorted((run_dir / "out").rglob("*.usda"))}

    base = rows[0][5]
    n_frames = sum(_frames(t) for t in targets)
    print(f"apply {len(pairs)} components to {len(targets)} Bandai dataset-1 clips "
          f"({n_frames} frames in all); {len(os.sched_getaffinity(0))} cores; "
          f"library extracted in {t_lib:.2f} s")
    head = ("executor", "workers", "items", "failed", "wall s", "items/s", "vs 1", "steady items/s",
            "vs 1", "item cpu s", "cpu/wall", "load before", "load after")
    table = [head] + [(r[0], str(r[1]), str(r[2]), str(r[3]), f"{r[4]:.2f}", f"{r[5]:.2f}",
                       f"{r[5] / base:.2f}x", f"{r[9]:.2f}", f"{r[9] / rows[0][9]:.2f}x", f"{r[8]:.2f}",
                       f"{r[8] / r[4]:.2f}", f"{r[6]:.2f}", f"{r[7]:.2f}")
                      for r in rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(head))]
    for r in table:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))
    ref = outputs[rows[0][0]]
    same = all(o == ref for o in outputs.values())
    print(f"outputs byte-identical across executors: {'yes' if same else 'NO'} ({len(ref)} layers each)")
    print(f"goal: 2 local workers >= 1.7x of 1 -> {rows[1][5] / base:.2f}x end to end, "
          f"{rows[1][9] / rows[0][9]:.2f}x steady state")
    if not args.keep:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
