"""A farm-style Dask run (issue 16, item 10): ``dask scheduler`` and two ``dask worker`` processes
started as separate commands on 127.0.0.1, ``usdemo batch --scheduler tcp://...`` against them:
outputs byte-identical to the local pool's, a worker killed mid-job loses no item, and workers
whose usdemo or plugins differ are refused at the start."""
from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from batch_support import synthetic_tree, tree_bytes, write_job
from usdemo.batch.executors import check_worker_software, software
from usdemo.batch.manifest import MANIFEST_NAME
from usdemo.batch.runner import BatchOptions, run_batch
from usdemo.errors import UsdemoError

pytest.importorskip("dask.distributed")
DASK = Path(sys.executable).parent / "dask"


class Farm:
    """A scheduler and workers, each a process of its own (killed at the end, by pid)."""

    def __init__(self, root: Path):
        self.root = root
        self.file = root / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.logs: list = []

    def _start(self, *args: str, env: dict | None = None) -> subprocess.Popen:
        log = open(self.root / f"dask-{len(self.procs)}.log", "wb")
        self.logs.append(log)
        p = subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT, cwd=self.root,
                             env={**os.environ, **(env or {})})
        self.procs.append(p)
        return p

    def start(self, n_workers: int = 2, worker_env: dict | None = None) -> str:
        # a random port for its HTTP server too: --no-dashboard still binds :8787 (other runs use it)
        self._start("scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0",
                    "--scheduler-file", str(self.file))
        address = self._wait_for_file()
        for _ in range(n_workers):
            self.workers.append(self._start("worker", "--scheduler-file", str(self.file), "--nthreads", "1",
                                            "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                                            "--death-timeout", "60", env=worker_env))
        from dask.distributed import Client
        with Client(address, timeout=60) as c:
            c.wait_for_workers(n_workers, timeout=120)
        return address

    def _wait_for_file(self) -> str:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                return json.loads(self.file.read_text())["address"]
            except (FileNotFoundError, ValueError, KeyError):
                time.sleep(0.2)
        raise RuntimeError("the dask scheduler did not start")

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for log in self.logs:
            log.close()


@pytest.fixture
def farm(tmp_path):
    if not DASK.exists():
        pytest.skip(f"no dask command beside {sys.executable}")
    f = Farm(tmp_path)
    yield f
    f.stop()


JOB = """\
[output]
dir = "out"
[components.tired]
neutral = "data/walk_neutral.usda"
emotional = "data/walk_tired.usda"
[[apply]]
components = ["tired"]
targets = ["data/run_*", "data/more/*.usda"]
intensities = [0.25, 0.5, 1.0]
"""


def _tree(tmp_path, copies: int = 1) -> Path:
    data = synthetic_tree(tmp_path, run_cycles=1.0)
    (data / "more").mkdir()
    for i in range(copies):
        shutil.copy(data / "run_a.usda", data / "more" / f"run_{i:02d}.usda")
    return write_job(tmp_path, textwrap.dedent(JOB))


def _local(job, tmp_path) -> dict[str, bytes]:
    res = run_batch(job, BatchOptions(workers=2, stream=io.StringIO()))
    assert res.exit_code == 0
    out = tree_bytes(tmp_path / "out")
    shutil.rmtree(tmp_path / "out")
    return out


def test_farm_outputs_are_byte_identical_to_the_local_pool(farm, tmp_path):
    job = _tree(tmp_path)
    local = _local(job, tmp_path)
    address = farm.start()
    r = subprocess.run([sys.executable, "-m", "usdemo", "batch", "--executor", "dask", "--scheduler", address,
                        "--no-progress-bar", str(job)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "2 dask worker" in r.stdout, r.stdout
    assert tree_bytes(tmp_path / "out") == local


def test_a_worker_killed_mid_job_loses_no_item(farm, tmp_path):
    job = _tree(tmp_path, copies=6)
    local = _local(job, tmp_path)
    address = farm.start()
    batch = subprocess.Popen([sys.executable, "-m", "usdemo", "batch", "--executor", "dask", "--scheduler", address,
                              "--no-progress-bar", str(job)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    seen = []
    for line in batch.stderr:  # progress lines: kill a worker once applications are under way
        seen.append(line)
        if "] done apply" in line:
            farm.workers[0].kill()
            break
    rest_err = batch.stderr.read()
    out, _ = batch.communicate(timeout=600)
    assert batch.returncode == 0, "".join(seen) + rest_err
    assert farm.workers[0].poll() is not None, "the worker was not killed"
    assert tree_bytes(tmp_path / "out") == local
    n_items = 1 + 9 * 3
    manifests = [json.loads(p.read_text()) for p in (tmp_path / "out").rglob(MANIFEST_NAME)]
    entries = [e for m in manifests for e in m["outputs"].values()]
    assert len(entries) == n_items and all(e["status"] == "done" for e in entries)


def test_workers_with_other_software_are_refused_at_the_start(farm, tmp_path):
    # a distribution registering a usdemo plugin that only the workers have
    extra = tmp_path / "site"
    info = extra / "usdemo_farm_extra-9.9.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: usdemo-farm-extra\nVersion: 9.9\n")
    (info / "entry_points.txt").write_text("[usdemo]\nfarm_extra = usdemo_farm_extra\n")
    env = {"PYTHONPATH": os.pathsep.join(filter(None, [str(extra), os.environ.get("PYTHONPATH")]))}
    address = farm.start(n_workers=1, worker_env=env)
    job = _tree(tmp_path)
    with pytest.raises(UsdemoError, match=r"the Dask worker tcp://127.0.0.1:\d+ runs usdemo-farm-extra 9.9, this "
                                          r"machine \(not installed\); every worker needs the same usdemo"):
        run_batch(job, BatchOptions(executor="dask", scheduler=address, stream=io.StringIO()))


def test_software_comparison_names_the_worker_and_the_package():
    mine = software()
    assert mine["usdemo"]
    check_worker_software(mine, {"tcp://a:1": dict(mine)})
    with pytest.raises(UsdemoError, match=r"tcp://b:2 runs usdemo 0.0.1, this machine "):
        check_worker_software(mine, {"tcp://a:1": dict(mine), "tcp://b:2": {**mine, "usdemo": "0.0.1"}})
