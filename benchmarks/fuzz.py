"""Long fuzzing runs of usdemo's parsers: ``python benchmarks/fuzz.py --minutes N``.

Runs each harness of ``tests/fuzz_targets.py`` (bvh, usd, component, job, case, joint_map) for N
minutes in a child process of its own, with hypothesis generating mutated seed files (set
USDEMO_DATA to seed from the shared data). Prints, per parser, the inputs tried, the unique
failures (an exception that is not a UsdemoError, a message over several lines or 300
characters, a stray warning), the hangs (an input running over 10 s: caught in the child, or
the child killed by the watchdog when native code does not return), the allocations over the
budget (tracemalloc peak over 6x the float64 size an input can hold, 64 MB at least) and the
crashes (the child dying), and saves one reproducer per failure under --out.

    USDEMO_DATA=../shared/data python benchmarks/fuzz.py --minutes 10
    python benchmarks/fuzz.py --minutes 1 --targets bvh,job --out /tmp/fuzz

A reproducer is the input file (``<target>-<n>.<suffix>``) with its signature beside it
(``.txt``); ``tests/fuzz_targets.check`` replays it.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

#: the watchdog kills a child whose current input has not changed for this long
WATCHDOG_SECONDS = 20.0


# -- the child: one target, until its deadline ------------------------------------------------
def child(name: str, seconds: float, state_dir: Path, out: Path, measure: bool) -> None:
    from hypothesis import HealthCheck, Phase, given, settings

    from fuzz_targets import TARGETS, check, mutated
    target = TARGETS[name]
    work = Path(tempfile.mkdtemp(prefix=f"usdemo-fuzz-{name}-"))
    seeds = target.seed_files(work)
    state_file, current = state_dir / "state.json", state_dir / "current.bin"
    state = json.loads(state_file.read_text()) if state_file.exists() else \
        {"tried": 0, "hangs": 0, "over_budget": 0, "failures": {}, "seeds": len(seeds)}
    deadline = time.monotonic() + seconds
    last_save = [0.0]

    def save(force: bool = False) -> None:
        if force or time.monotonic() - last_save[0] > 1.0:
            tmp = state_file.with_suffix(".tmp")
            tmp.write_text(json.dumps(state))
            os.replace(tmp, state_file)
            last_save[0] = time.monotonic()

    def record(signature: str, data: bytes) -> None:
        if signature == "hang":
            state["hangs"] += 1
        elif signature == "allocation over budget":
            state["over_budget"] += 1
        entry = state["failures"].setdefault(signature, {"count": 0, "reproducer": None})
        entry["count"] += 1
        if entry["reproducer"] is None:
            rep = out / f"{name}-{len(state['failures'])}{target.suffix}"
            rep.write_bytes(data)
            rep.with_suffix(rep.suffix + ".txt").write_text(signature + "\n")
            entry["reproducer"] = str(rep)

    @settings(max_examples=100, database=None, deadline=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(mutated(seeds))
    def batch(data: bytes) -> None:
        if time.monotonic() > deadline:
            return
        current.write_bytes(data)  # the watchdog's heartbeat, and the reproducer of a crash
        failure = check(target, data, work, measure=measure)
        state["tried"] += 1
        if failure is not None:
            record(failure, data)
        save()

    try:
        while time.monotonic() < deadline:
            batch()
    finally:
        save(force=True)
        current.unlink(missing_ok=True)
        shutil.rmtree(work, ignore_errors=True)


# -- the parent: a child per target, a watchdog, the table -----------------------------------
def run_target(name: str, seconds: float, out: Path, measure: bool) -> dict:
    state_dir = Path(tempfile.mkdtemp(prefix=f"usdemo-fuzz-state-{name}-"))
    state_file, current = state_dir / "state.json", state_dir / "current.bin"
    crashes: list[str] = []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end - 1:
        left = t_end - time.monotonic()
        cmd = [sys.executable, __file__, "--child", name, "--seconds", f"{left:.1f}", "--state", str(state_dir),
               "--out", str(out)] + (["--no-measure"] if not measure else [])
        log = state_dir / "stderr.txt"  # a file, not a pipe: a chatty child must never block on it
        with open(log, "wb") as err:
            proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        beat, beat_at = None, time.monotonic()
        hung = False
        while proc.poll() is None:
            time.sleep(1.0)
            try:
                mark = current.stat().st_mtime_ns
            except FileNotFoundError:
                mark = None
            if mark != beat:
                beat, beat_at = mark, time.monotonic()
            elif mark is not None and time.monotonic() - beat_at > WATCHDOG_SECONDS:
                proc.kill()
                proc.wait()
                hung = True
        stderr = log.read_bytes()[-4000:].decode("utf-8", "replace")
        if proc.returncode == 0 and not hung:
            break
        # a hang in native code, or the child died: the input it was on is the reproducer
        state = json.loads(state_file.read_text()) if state_file.exists() else \
            {"tried": 0, "hangs": 0, "over_budget": 0, "failures": {}}
        signature = "hang (native code; watchdog)" if hung else f"crash (exit {proc.returncode})"
        if hung:
            state["hangs"] += 1
        data = current.read_bytes() if current.exists() else b""
        entry = state["failures"].setdefault(signature, {"count": 0, "reproducer": None})
        entry["count"] += 1
        state["tried"] += 1
        if entry["reproducer"] is None:
            rep = out / f"{name}-{len(state['failures'])}.bin"
            rep.write_bytes(data)
            rep.with_suffix(".bin.txt").write_text(signature + "\n" + stderr[-2000:])
            entry["reproducer"] = str(rep)
        state_file.write_text(json.dumps(state))
        current.unlink(missing_ok=True)
        crashes.append(signature)
    state = json.loads(state_file.read_text()) if state_file.exists() else \
        {"tried": 0, "hangs": 0, "over_budget": 0, "failures": {}}
    shutil.rmtree(state_dir, ignore_errors=True)
    return state


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="minutes per parser (default 1)")
    ap.add_argument("--targets", default="", help="comma-separated parsers (default: all)")
    ap.add_argument("--out", default="fuzz-reproducers", help="directory for reproducers")
    ap.add_argument("--no-measure", action="store_true", help="skip the allocation budget (tracemalloc)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--state", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.child:
        child(args.child, args.seconds, Path(args.state), out, not args.no_measure)
        return 0
    from fuzz_targets import TARGETS, shared_data
    names = [n for n in args.targets.split(",") if n] or list(TARGETS)
    unknown = [n for n in names if n not in TARGETS]
    if unknown:
        ap.error(f"unknown target(s) {', '.join(unknown)}; known: {', '.join(TARGETS)}")
    print(f"fuzzing {', '.join(names)} for {args.minutes:g} min each; seeds from "
          f"{shared_data() or 'built-in files only (set USDEMO_DATA for the shared data)'}", flush=True)
    rows, total_fail = [], 0
    for name in names:
        t0 = time.monotonic()
        state = run_target(name, args.minutes * 60, out, not args.no_measure)
        secs = time.monotonic() - t0
        unique = [s for s in state["failures"] if not s.startswith("hang") and s != "allocation over budget"]
        total_fail += len(state["failures"])
        rows.append((name, state["tried"], state.get("seeds", "?"), len(unique), state["hangs"],
                     state["over_budget"], secs, state["failures"]))
        print(f"  {name}: {state['tried']} inputs, {len(unique)} unique failures, {state['hangs']} hangs, "
              f"{state['over_budget']} over budget ({secs:.0f} s)", flush=True)
    print()
    print(f"{'parser':<10} {'inputs':>8} {'seeds':>6} {'unique failures':>16} {'hangs':>6} {'over budget':>12} "
          f"{'inputs/s':>9}")
    for name, tried, seeds, unique, hangs, over, secs, _ in rows:
        print(f"{name:<10} {tried:>8} {seeds:>6} {unique:>16} {hangs:>6} {over:>12} {tried / max(secs, 1e-9):>9.1f}")
    print(f"{'total':<10} {sum(r[1] for r in rows):>8} {'':>6} {sum(r[3] for r in rows):>16} "
          f"{sum(r[4] for r in rows):>6} {sum(r[5] for r in rows):>12}")
    for name, *_, failures in rows:
        for signature, entry in failures.items():
            print(f"  {name}: {signature} x{entry['count']} -> {entry['reproducer']}")
    if not total_fail:
        print("no failures")
    return 1 if total_fail else 0


if __name__ == "__main__":
    sys.exit(main())
