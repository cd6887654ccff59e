"""One batch per output directory (issue 16, item 9): a second run refuses naming the holder,
or waits with --wait; a stale lock of a dead process is taken over and said so."""
from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from batch_support import synthetic_tree, write_job
from usdemo.batch.lock import LOCK_NAME, OutputLock
from usdemo.batch.runner import BatchOptions, run_batch
from usdemo.errors import OutputError

JOB = """\
[components.tired]
neutral = "data/walk_neutral.usda"
emotional = "data/walk_tired.usda"
[[apply]]
components = "*"
targets = ["data/run_a.usda", "data/run_b.usda"]
"""


@pytest.fixture
def job(tmp_path):
    synthetic_tree(tmp_path)
    return write_job(tmp_path, JOB)


def _run(job, **kw):
    stream = io.StringIO()
    res = run_batch(job, BatchOptions(workers=1, stream=stream, **kw))
    return res, stream.getvalue()


def test_defect_two_batches_on_one_output_dir_both_run_every_item(job, tmp_path):
    lock = OutputLock(tmp_path / "out", job)
    lock.acquire()
    try:
        with pytest.raises(OutputError, match=rf"the output directory .*out is in use by another usdemo batch "
                                              rf"\(pid {os.getpid()} on host {socket.gethostname()}, job "
                                              r".*job.toml since .*\); pass --wait to wait for it"):
            _run(job)
        assert not (tmp_path / "out" / "tired").exists(), "the refused run did work"
    finally:
        lock.release()
    res, _ = _run(job)
    assert res.exit_code == 0 and not (tmp_path / "out" / LOCK_NAME).exists()


def test_wait_waits_for_the_holder(job, tmp_path):
    lock = OutputLock(tmp_path / "out", job)
    lock.acquire()
    timer = threading.Timer(1.0, lock.release)
    timer.start()
    t0 = time.monotonic()
    res, said = _run(job, wait=True)
    timer.join()
    assert res.exit_code == 0 and time.monotonic() - t0 >= 0.9
    assert "is in use by another usdemo batch" in said and "waiting for it to finish" in said


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_a_stale_lock_of_a_dead_process_is_taken_over_and_said_so(job, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    pid = _dead_pid()
    (out / LOCK_NAME).write_text(json.dumps({"pid": pid, "host": socket.gethostname(), "job": "old.toml",
                                             "started": time.time() - 60}))
    res, said = _run(job)
    assert res.exit_code == 0
    assert f"took over the stale lock {out / LOCK_NAME} of a batch that is no longer running (pid {pid} " in said
    assert not (out / LOCK_NAME).exists()


def test_a_lock_held_from_another_host_is_refused_with_the_file_to_delete(job, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).write_text(json.dumps({"pid": 1234, "host": "render-node-7", "started": time.time()}))
    with pytest.raises(OutputError, match=rf"pid 1234 on host render-node-7.*; if that run is gone, delete "
                                          rf".*{LOCK_NAME}"):
        _run(job)


def test_a_dry_run_takes_no_lock(job, tmp_path):
    lock = OutputLock(tmp_path / "out", job)
    lock.acquire()
    try:
        res, _ = _run(job, dry_run=True)
        assert all(o.status == "would-run" for o in res.outcomes)
    finally:
        lock.release()


def test_two_concurrent_cli_runs_do_every_item_once(job, tmp_path):
    cmd = [sys.executable, "-m", "usdemo", "batch", "-j", "1", "--wait", "--no-progress-bar", str(job)]
    procs = [subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    done = sum(err.count("] done ") for _, err in outs)
    assert done == 3, outs  # one extraction + two applications, each made once
    assert sum("3 of 3 outputs are up to date" in err for _, err in outs) == 1, outs
