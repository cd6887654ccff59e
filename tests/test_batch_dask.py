"""The same job on the local process pool and on a Dask LocalCluster gives byte-identical outputs:
real Bandai clips (2 components x 3 targets) and the synthetic tree."""
from __future__ import annotations

import io
import shutil
import textwrap

import pytest

from batch_support import synthetic_tree, temporaries, tree_bytes, write_job
from usdemo.api import read_clip
from usdemo.batch.runner import BatchOptions, run_batch

pytest.importorskip("dask.distributed")

BANDAI = "bandai/dataset-2/dataset-2_{}.bvh"


def _run(job, **kw):
    return run_batch(job, BatchOptions(stream=io.StringIO(), **kw))


def _local_then_dask(tmp_path, job, n_outputs, scheduler=None):
    local = _run(job, workers=2)
    assert local.exit_code == 0 and local.executor == "local"
    shutil.move(tmp_path / "out", tmp_path / "out_local")
    dask = _run(job, executor="dask", workers=2, scheduler=scheduler)
    assert dask.exit_code == 0 and dask.executor == "dask" and dask.workers == 2
    a, b = tree_bytes(tmp_path / "out_local"), tree_bytes(tmp_path / "out")
    assert len([k for k in a if k.endswith(".usda")]) == n_outputs
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k] == b[k], f"{k} differs between the local and the Dask executor"
    assert temporaries(tmp_path / "out") == []
    # the Dask run's outputs are recorded in its manifests: a local re-run skips them all
    again = _run(job, workers=2)
    assert {o.status for o in again.outcomes} == {"skipped"}


def test_real_bandai_clips_local_and_dask_byte_identical(tmp_path, data_file):
    walk = {s: data_file(BANDAI.format(f"walk_{s}_001")) for s in ("normal", "exhausted", "elderly")}
    runs = [data_file(BANDAI.format(f"run_normal_00{i}")) for i in (1, 2, 3)]
    job = write_job(tmp_path, f"""\
        [output]
        dir = "out"
        [components.exhausted]
        neutral = "{walk['normal']}"
        emotional = "{walk['exhausted']}"
        [components.elderly]
        neutral = "{walk['normal']}"
        emotional = "{walk['elderly']}"
        [[apply]]
        components = "*"
        targets = "{runs[0].parent}/dataset-2_run_normal_00[123].bvh"
        """)
    _local_then_dask(tmp_path, job, 2 + 6)
    out = read_clip(tmp_path / "out/exhausted/dataset-2_run_normal_002_x1.0.usda")
    src = read_clip(runs[1])
    assert out.n_joints == src.n_joints
    assert out.n_frames != src.n_frames  # retimed by the component's frame ratio (eq. 9)


def test_synthetic_tree_local_and_dask_scheduler_byte_identical(tmp_path):
    """Against a running scheduler (--scheduler ADDRESS), as on a farm."""
    from dask.distributed import LocalCluster
    synthetic_tree(tmp_path)
    job = write_job(tmp_path, textwrap.dedent("""\
        [output]
        dir = "out"
        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        [[apply]]
        components = ["tired"]
        targets = ["data/run_*"]
        intensities = [0.25, 1.0]
        """))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=40) as cluster:
        _local_then_dask(tmp_path, job, 1 + 6, scheduler=cluster.scheduler_address)


@pytest.mark.parametrize("address", ["nonsense", "foo://host:1"])
def test_a_malformed_scheduler_address_is_a_usage_error(address):
    # Dask's ValueError came out as a traceback
    from usdemo.batch.executors import make_executor
    from usdemo.errors import UsdemoError
    with pytest.raises(UsdemoError, match=f"--scheduler '{address}' is not a Dask scheduler address"):
        make_executor("dask", 1, address)


def test_local_cluster_starts_while_port_8787_is_taken():
    # distributed binds its HTTP server to 8787 unless told otherwise (even for
    # dashboard_address=None) and warns when another cluster holds it; the warning is an error here
    import socket

    from usdemo.batch.executors import make_executor
    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:
        pass  # something else holds it already: the same situation
    try:
        executor = make_executor("dask", 1)
        try:
            assert executor.client.scheduler_info()["workers"]
        finally:
            executor.close()
    finally:
        holder.close()
