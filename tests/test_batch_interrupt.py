"""A batch killed in the middle (SIGKILL, or Ctrl-C = SIGINT) leaves no partial output, and a
re-run redoes only the items that were not finished."""
from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from batch_support import synthetic_tree, temporaries, tree_bytes, write_job
from usdemo.api import read_clip
from usdemo.batch.manifest import MANIFEST_NAME
from usdemo.batch.runner import BatchOptions, run_batch

INTENSITIES = "[0.2, 0.4, 0.6, 0.8, 1.0, 1.2]"   # 2 components x 3 targets x 6 = 36 applications
TOTAL = 2 + 36
CYCLES = 16.0                                   # long enough targets to interrupt mid-batch


def _done_in_manifests(out: Path) -> set[str]:
    done = set()
    for m in out.rglob(MANIFEST_NAME):
        try:
            entries = json.loads(m.read_text())["outputs"]
        except (OSError, ValueError):
            continue
        done |= {e["item"] for e in entries.values() if e["status"] == "done"}
    return done


def _start(job: Path, *args: str) -> subprocess.Popen:
    """The batch as a subprocess; its stderr (progress lines) goes to ``job``'s dir/stderr.txt."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    err = open(job.parent / "stderr.txt", "w")  # noqa: SIM115 - closed by _finish
    proc = subprocess.Popen([sys.executable, "-m", "usdemo", "batch", str(job), "--no-progress-bar", *args],
                            stdout=subprocess.PIPE, stderr=err, env=env, text=True)
    proc.err_file = err
    return proc


def _finish(proc: subprocess.Popen, job: Path) -> tuple[str, str]:
    out, _ = proc.communicate(timeout=60)
    proc.err_file.close()
    return out, (job.parent / "stderr.txt").read_text()


def _wait_for_progress(proc: subprocess.Popen, job: Path, n: int, timeout: float = 60.0) -> None:
    """Wait until the batch has reported ``n`` finished items."""
    deadline = time.monotonic() + timeout
    while (job.parent / "stderr.txt").read_text().count(" done ") < n:
        if proc.poll() is not None:
            pytest.fail(f"the batch finished before it could be interrupted: {_finish(proc, job)[1]}")
        if time.monotonic() > deadline:
            proc.kill()
            _finish(proc, job)
            pytest.fail("the batch made no progress")
        time.sleep(0.01)


def _check_no_partial(out: Path) -> None:
    for p in out.rglob("*.usda"):
        if not p.name.startswith("."):
            clip = read_clip(p) if ".emotion." not in p.name else None
            assert clip is None or clip.n_frames > 1


@pytest.fixture
def tree(tmp_path):
    synthetic_tree(tmp_path, run_cycles=CYCLES)
    return tmp_path


def _reference(tmp_path_factory) -> dict[str, bytes]:
    """The outputs of an uninterrupted run of the same job in another directory."""
    ref = tmp_path_factory.mktemp("reference")
    synthetic_tree(ref, run_cycles=CYCLES)
    job = write_job(ref, intensities=INTENSITIES)
    assert run_batch(job, BatchOptions(workers=1, stream=io.StringIO())).exit_code == 0
    return tree_bytes(ref / "out")


def test_sigkill_mid_batch_then_rerun_redoes_only_the_missing(tree, tmp_path_factory):
    job = write_job(tree, intensities=INTENSITIES)
    out = tree / "out"
    proc = _start(job, "--workers", "1")
    _wait_for_progress(proc, job, 4)
    proc.send_signal(signal.SIGKILL)
    _finish(proc, job)
    recorded = _done_in_manifests(out)      # may lag the progress lines by the flush interval
    assert len(recorded) < TOTAL
    _check_no_partial(out)

    res = run_batch(job, BatchOptions(workers=1, stream=io.StringIO()))
    assert res.exit_code == 0
    status = {o.id: o.status for o in res.outcomes}
    assert {i for i, s in status.items() if s == "skipped"} == recorded
    assert {i for i, s in status.items() if s == "done"} == set(status) - recorded
    assert temporaries(out) == []
    assert tree_bytes(out) == _reference(tmp_path_factory)


def test_sigint_stops_cleanly_with_exit_130_then_rerun_finishes(tree):
    job = write_job(tree, intensities=INTENSITIES)
    out = tree / "out"
    proc = _start(job, "--workers", "2")
    _wait_for_progress(proc, job, 4)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = _finish(proc, job)
    assert proc.returncode == 130, stderr
    assert "usdemo: interrupted" in stderr and "Traceback" not in stderr
    assert "cancelled" in stdout.splitlines()[0]          # the summary table says what was left
    assert temporaries(out) == []
    _check_no_partial(out)
    recorded = _done_in_manifests(out)      # written at the end of an interrupted run: exact
    assert 4 <= len(recorded) < TOTAL
    assert len(recorded) == stderr.count(" done ")

    res = run_batch(job, BatchOptions(workers=1, stream=io.StringIO()))
    status = {o.id: o.status for o in res.outcomes}
    assert res.exit_code == 0
    assert {i for i, s in status.items() if s == "skipped"} == recorded
    assert len(status) == TOTAL


def _processes_running(job: Path) -> list[int]:
    """Pids of live processes whose command line names ``job`` (the batch and its pool workers)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
                state = (d / "stat").read_text().split()[2]
            except OSError:
                continue
            if str(job).encode() in cmd and state != "Z":
                pids.append(int(d.name))
    return pids


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_sigkill_of_the_coordinator_leaves_no_orphan_workers(tree):
    job = write_job(tree, intensities=INTENSITIES)
    proc = _start(job, "--workers", "2")
    _wait_for_progress(proc, job, 3)
    assert len(_processes_running(job)) >= 3          # the coordinator and its two workers
    proc.send_signal(signal.SIGKILL)
    _finish(proc, job)
    deadline = time.monotonic() + 10
    while _processes_running(job) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _processes_running(job) == []
