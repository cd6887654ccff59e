"""usdemo.parallel, and the guards around the speed paths: the start method of batch pools,
the shape check of bulk USD samples, zero quaternions in to_matrix."""
from __future__ import annotations

import sys
import threading
import time
import types

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, Vt

from usdemo import parallel
from usdemo import rotations as rot
from usdemo.batch import executors
from usdemo.errors import InputError
from usdemo.usd.samples import _stack


def test_map_in_threads_keeps_order_and_uses_threads(monkeypatch):
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "3")
    names = parallel.map_in_threads(lambda i: (i, threading.current_thread().name), range(6))
    assert [i for i, _ in names] == list(range(6))
    assert all(n.startswith("usdemo-parallel") for _, n in names)
    # short work stays in the calling thread
    here = parallel.map_in_threads(lambda i: threading.current_thread().name, range(3), n_frames=10)
    assert set(here) == {threading.current_thread().name}


def test_small_operations_use_threads_only_when_asked(monkeypatch):
    me = threading.current_thread().name
    monkeypatch.delenv(parallel.THREADS_VARIABLE, raising=False)
    names = parallel.map_in_threads(lambda i: threading.current_thread().name, range(4), small_ops=True)
    assert set(names) == {me}
    big = parallel.map_in_threads(lambda i: threading.current_thread().name, range(4))
    assert parallel.thread_count() == 1 or me not in big  # large operations: threads by default
    explicit = parallel.map_in_threads(lambda i: threading.current_thread().name, range(4), threads=2,
                                       small_ops=True)  # an explicit count is kept
    assert me not in explicit
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "2")
    names = parallel.map_in_threads(lambda i: threading.current_thread().name, range(4), small_ops=True)
    assert me not in names


def test_map_in_threads_reraises_and_cancels_what_has_not_started(monkeypatch):
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "2")
    started = []

    def work(i: int) -> int:
        started.append(i)
        if i == 0:
            raise ValueError("item 0 fails")
        time.sleep(0.05)
        return i

    with pytest.raises(ValueError, match="item 0 fails"):
        parallel.map_in_threads(work, range(40))
    time.sleep(0.2)  # nothing queued starts after the failure
    assert len(started) < 40


def test_thread_count_reads_the_variable(monkeypatch):
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "1")
    assert parallel.thread_count() == 1
    assert parallel.spans(100_000) == [(0, 100_000)]
    monkeypatch.setenv(parallel.THREADS_VARIABLE, "not a number")
    assert 1 <= parallel.thread_count() <= 4


def test_pool_does_not_fork_a_process_that_loaded_polars(monkeypatch):
    """polars runs a native thread pool that ``threading`` does not see; a forked worker would
    inherit its locks and hang. numpy (OpenBLAS) alone still allows a fork."""
    monkeypatch.setattr(executors.multiprocessing, "get_all_start_methods",
                        lambda: ["fork", "spawn", "forkserver"])
    monkeypatch.delitem(sys.modules, "pxr", raising=False)
    monkeypatch.delitem(sys.modules, "polars", raising=False)
    monkeypatch.setattr(executors.threading, "active_count", lambda: 1)
    assert "numpy" in sys.modules and executors.start_method() == "fork"
    monkeypatch.setitem(sys.modules, "polars", types.ModuleType("polars"))
    assert executors.start_method() == "forkserver"
    monkeypatch.delitem(sys.modules, "polars")
    monkeypatch.setitem(sys.modules, "pxr", types.ModuleType("pxr"))
    assert executors.start_method() == "forkserver"


def _float3_attribute():
    stage = Usd.Stage.CreateInMemory()
    return stage.DefinePrim("/A").CreateAttribute("t", Sdf.ValueTypeNames.Float3Array)


def test_bulk_samples_of_another_shape_are_refused():
    attr = _float3_attribute()
    times = np.arange(2, dtype=float)
    good = [Vt.Vec3fArray([Gf.Vec3f(1, 2, 3)] * 2)] * 2
    np.testing.assert_array_equal(_stack(good, attr, times, 2, 3), np.tile([1.0, 2, 3], (2, 2, 1)))
    flat = [Vt.FloatArray([1, 2, 3, 4, 5, 6])] * 2  # 3n numbers, but not n float3s
    with pytest.raises(InputError, match="element"):
        _stack(flat, attr, times, 2, 3)
    wide = [Vt.Vec4fArray([Gf.Vec4f(1, 2, 3, 4)] * 3)] * 2  # 12 numbers as 3 x 4, not 4 x 3
    with pytest.raises(InputError):
        _stack(wide, attr, times, 4, 3)


def test_to_matrix_refuses_a_zero_quaternion():
    with pytest.raises(ValueError, match="zero norm"):
        rot.to_matrix(np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(rot.to_matrix(np.array([0.0, 0.0, 0.0, 2.0])), np.eye(3))
