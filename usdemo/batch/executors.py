"""Executors: where tasks run. One small interface, three implementations.

``InProcess``   runs each task when submitted, in this process (``--workers 1``; debuggable).
``LocalPool``   a process pool (``concurrent.futures``). Start method (:func:`start_method`):
                ``fork`` from a single-threaded coordinator that has not loaded USD (the CLI),
                else ``forkserver`` (a clean, warm server; never a fork of a process running
                USD's threads), else ``spawn``. Default: one worker per core.
``Dask``        ``dask.distributed`` (the ``usdemo[dask]`` extra, imported only here): a client of
                the scheduler at ``--scheduler ADDRESS``, or of a ``LocalCluster`` started for
                the run (``workers`` processes, one thread each; ``processes=False`` for threads).

Interface: ``submit(task) -> handle``; ``wait(handles, timeout) -> done handles``;
``result(handle) -> list[ItemResult]`` (raises if the task itself could not run, e.g. a
worker died); ``cancel()`` drops tasks not yet started; ``terminate()`` also stops running
ones; ``close()``. Handles are hashable.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import sys
import threading
from collections.abc import Iterable
from typing import Any

from ..errors import UsdemoError
from . import EXECUTORS
from .tasks import ItemResult, Task, init_worker, run_task, warm_up


class WorkerStopped(Exception):
    """A task was stopped in its worker (the second Ctrl-C); its items count as cancelled."""


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class _Lazy:
    """An in-process task handle: runs when :meth:`InProcess.wait` picks it."""

    def __init__(self, task: Task):
        self.task = task
        self.state = "pending"            # pending | done | cancelled
        self._result: list[ItemResult] = []
        self._error: BaseException | None = None

    def run(self) -> None:
        try:
            self._result = run_task(self.task)
        except Exception as exc:  # noqa: BLE001 - reported as the task's failure
            self._error = exc
        except BaseException:
            self.state = "cancelled"      # Ctrl-C inside the task: its write was rolled back
            raise
        self.state = "done"

    def done(self) -> bool:
        return self.state != "pending"

    def cancelled(self) -> bool:
        return self.state == "cancelled"

    def result(self) -> list[ItemResult]:
        if self._error is not None:
            raise self._error
        return self._result


class InProcess:
    """Runs one task per :meth:`wait` call, in this process (progress after every task)."""

    name = "in-process"

    def __init__(self) -> None:
        self.workers = 1
        self._handles: list[_Lazy] = []

    def submit(self, task: Task) -> _Lazy:
        h = _Lazy(task)
        self._handles.append(h)
        return h

    def wait(self, handles: Iterable[_Lazy], timeout: float | None = None) -> set[_Lazy]:
        handles = list(handles)
        finished = {h for h in handles if h.done()}
        if finished:
            return finished
        for h in handles:
            h.run()
            return {h}
        return set()

    def result(self, handle: _Lazy) -> list[ItemResult]:
        return handle.result()

    def cancel(self) -> None:
        for h in self._handles:
            if h.state == "pending":
                h.state = "cancelled"

    def terminate(self) -> None:
        self.cancel()

    def close(self, kill: bool = False) -> None:
        self.cancel()


def start_method() -> str:
    """``fork`` when this process is single-threaded and has not loaded USD or polars (the
    ``usdemo batch`` coordinator only plans and hashes): workers start at once, sharing its imports. Otherwise
    (a process that runs USD or other threads, e.g. a test session or a DCC) ``forkserver``,
    whose workers fork from a clean, warm server; ``spawn`` where neither exists."""
    methods = multiprocessing.get_all_start_methods()
    # polars runs a native thread pool that ``threading`` does not see and that does not survive
    # a fork (a forked worker hangs on its first parse). numpy's OpenBLAS pool also runs from
    # import on, but it re-initialises itself in a forked child, so it does not count.
    if ("fork" in methods and "pxr" not in sys.modules and "polars" not in sys.modules
            and threading.active_count() == 1):
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def _pool_context(method: str) -> Any:
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        # the fork server imports this once; every worker forked from it starts warm
        ctx.set_forkserver_preload(["usdemo.batch.warm"])
    return ctx


def prestart_local_pool() -> None:
    """Start the fork server (if the pool will use one) now, so its imports overlap the planning."""
    if start_method() == "forkserver":
        _pool_context("forkserver")
        from multiprocessing import forkserver
        forkserver.ensure_running()


class LocalPool:
    name = "local"

    def __init__(self, workers: int):
        self.workers = workers
        self.start_method = start_method()
        self._ctx = _pool_context(self.start_method)
        self.pool = self._new_pool()
        self._futures: list[cf.Future] = []

    def warm(self) -> None:
        """Start the workers now, so that their imports overlap the coordinator's planning."""
        for _ in range(self.workers):
            self.pool.submit(warm_up)

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=self._ctx, initializer=init_worker)

    def submit(self, task: Task) -> cf.Future:
        try:
            fut = self.pool.submit(run_task, task)
        except cf.process.BrokenProcessPool:
            # a worker died (a crash in native code, the OOM killer): the tasks it had in flight
            # fail with that reason; the rest of the batch goes on in a fresh pool
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._new_pool()
            fut = self.pool.submit(run_task, task)
        self._futures.append(fut)
        return fut

    def wait(self, handles: Iterable[cf.Future], timeout: float | None = None) -> set[cf.Future]:
        handles = list(handles)
        # cf.wait never wakes for a future cancelled by Future.cancel() (only for "cancelled and
        # notified" ones), so cancelled handles are returned here, not waited for
        cancelled = {f for f in handles if f.cancelled()}
        if cancelled:
            return cancelled
        done, _ = cf.wait(handles, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return set(done)

    def result(self, handle: cf.Future) -> list[ItemResult]:
        try:
            return handle.result()
        except cf.process.BrokenProcessPool as exc:
            raise UsdemoError(f"a worker process died ({exc})") from None
        except (SystemExit, KeyboardInterrupt):
            # raised in the worker (SIGTERM from terminate()) and sent back: not ours to exit on
            raise WorkerStopped() from None

    def _worker_processes(self) -> list[Any]:
        # concurrent.futures has no public handle on its processes; shutdown() drops the dict
        return list((getattr(self.pool, "_processes", None) or {}).values())

    def cancel(self) -> None:
        # Future.cancel succeeds for tasks not yet handed to a worker; the few already queued
        # to the workers run to the end. (No shutdown here: shutting the pool down while it is
        # still starting its workers makes the fork server print a traceback.)
        for fut in self._futures:
            fut.cancel()

    def terminate(self) -> None:
        # SIGTERM: the worker unwinds (see tasks.init_worker), deleting its temporary file
        for proc in self._worker_processes():
            if proc.is_alive():
                proc.terminate()

    def close(self, kill: bool = False) -> None:
        """Shut the pool down; ``kill`` (after a Ctrl-C or an error) first stops the workers, so
        that none is left waiting for work."""
        if kill:
            self.cancel()
            self.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class Dask:
    name = "dask"

    def __init__(self, workers: int, scheduler: str | None = None, processes: bool = True):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise UsdemoError("--executor dask needs dask.distributed: pip install 'usdemo[dask]' "
                              f"({exc})") from None
        self.cluster = None
        try:
            if scheduler:
                self.client = Client(scheduler, timeout=30)
            else:
                # ":0": distributed binds port 8787 even for None, and warns (or, under
                # warnings-as-errors, fails) when another cluster holds it
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes,
                                            dashboard_address=":0", silence_logs=40)
                self.client = Client(self.cluster)
        except OSError as exc:
            raise UsdemoError(f"cannot reach the Dask scheduler {scheduler or '(local cluster)'}: {exc}") from None
        except ValueError as exc:  # Dask's address parsing: no port, unknown scheme
            if not scheduler:
                raise
            raise UsdemoError(f"--scheduler {scheduler!r} is not a Dask scheduler address (expected "
                              f"tcp://HOST:PORT): {exc}") from None
        info = self.client.scheduler_info()
        self.workers = len(info.get("workers", {})) or workers
        self._futures: list[Any] = []
        if scheduler:
            try:
                try:
                    theirs = self.client.run(software)
                except Exception as exc:  # noqa: BLE001 - e.g. usdemo is not installed on a worker
                    raise UsdemoError(f"cannot ask the Dask workers of {scheduler} for their usdemo version "
                                      f"({type(exc).__name__}: {exc}); is usdemo installed on them?") from None
                check_worker_software(software(), theirs)
            except BaseException:
                self.client.close()
                raise

    def submit(self, task: Task) -> Any:
        fut = self.client.submit(run_task, task, key=f"usdemo-batch-{task.id}-{os.getpid()}-"
                                 f"{len(self._futures)}", pure=False)
        self._futures.append(fut)
        return fut

    def wait(self, handles: Iterable[Any], timeout: float | None = None) -> set[Any]:
        from dask.distributed import TimeoutError as DaskTimeout
        from dask.distributed import wait
        handles = list(handles)
        try:
            done, _ = wait(handles, timeout=timeout, return_when="FIRST_COMPLETED")
        except (DaskTimeout, TimeoutError):
            return {h for h in handles if h.done()}
        return set(done)

    def result(self, handle: Any) -> list[ItemResult]:
        try:
            return handle.result()
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # noqa: BLE001 - worker lost, task cancelled, ...
            raise UsdemoError(f"the Dask task failed: {type(exc).__name__}: {exc}") from None

    def cancel(self) -> None:
        pending = [f for f in self._futures if not f.done()]
        if pending:
            self.client.cancel(pending)

    def terminate(self) -> None:
        self.cancel()

    def close(self, kill: bool = False) -> None:
        try:
            if kill:
                self.cancel()
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


def software() -> dict[str, str]:
    """What must be the same on the coordinator and every worker for outputs to be the same
    bytes: usdemo's version and every installed usdemo plugin distribution's (name -> version)."""
    import importlib.metadata

    from .. import __version__, hookspecs
    out = {"usdemo": __version__}
    for dist in importlib.metadata.distributions():
        if any(ep.group == hookspecs.PROJECT for ep in dist.entry_points):
            out[str(dist.metadata["name"])] = str(dist.version)
    return out


def check_worker_software(mine: dict[str, str], workers: dict[str, dict[str, str]]) -> None:
    """UsdemoError naming the first worker (address) whose usdemo or plugins differ from ``mine``."""
    for address, theirs in sorted(workers.items()):
        if theirs == mine:
            continue
        for name in sorted(set(mine) | set(theirs)):
            a, b = mine.get(name), theirs.get(name)
            if a != b:
                raise UsdemoError(
                    f"the Dask worker {address} runs {name} {b or '(not installed)'}, this machine "
                    f"{a or '(not installed)'}; every worker needs the same usdemo and plugin versions "
                    "(install the same ones there, or start the workers from this environment)")


def make_executor(kind: str = "local", workers: int | None = None, scheduler: str | None = None,
                  processes: bool = True) -> Any:
    """The executor for ``--executor kind --workers N [--scheduler ADDRESS]``."""
    if kind not in EXECUTORS:
        raise UsdemoError(f"unknown executor {kind!r} (choose {', '.join(EXECUTORS)})")
    if workers is not None and workers < 1:
        raise UsdemoError(f"--workers must be at least 1, got {workers}")
    if kind == "dask":
        return Dask(workers or default_workers(), scheduler, processes)
    if scheduler:
        raise UsdemoError("--scheduler needs --executor dask")
    n = workers or default_workers()
    return InProcess() if n == 1 else LocalPool(n)


def plugin_modules() -> tuple[tuple[str, str], ...]:
    """In-process plugins of this process's host as (name, importable module) for workers.

    Plugins registered with ``PluginHost(extra_plugins=...)`` exist only in this process; a
    worker re-registers them by importing their module. An object that is not an importable
    module cannot be sent, and is left out (workers then report the missing plugin by name).
    """
    from ..plugins import get_host
    host = get_host()
    out = []
    for name, (dist, _) in sorted(host._dist.items()):
        if dist != "(registered in-process)":
            continue
        plugin = host.pm.get_plugin(name)
        mod = getattr(plugin, "__name__", None)
        if mod and sys.modules.get(mod) is plugin:
            out.append((name, mod))
    return tuple(out)
