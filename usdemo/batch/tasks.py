"""What a worker runs: one task (an extraction, or the applications to one target).

:func:`run_task` is a plain module-level function of a picklable :class:`Task`, so every
executor (in-process, process pool, Dask) runs the same code and the outputs are the same
bytes wherever they are made. Provenance written into outputs holds only paths relative to
the job file, SHA-256s, options and ``usdemo batch <job file name>``: never the executor,
worker, host, time or a temporary path.

A failing item is caught here (``Exception``, not ``BaseException``: Ctrl-C and SystemExit pass
through) and returned as a failed :class:`ItemResult`; the other items of the task still run.
Outputs go through :func:`usdemo.api.write_clip` / ``save_component``, i.e. atomically.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import importlib
import os
import signal
import threading
import time
import traceback
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from .. import parallel
from ..atomic import sha256_file
from ..clip import Clip
from ..errors import UsdemoError
from .plan import ApplyItem, ExtractItem, Input, Item


@dataclass
class Task:
    """A unit of work: ``items`` share their inputs (one extraction, or one target's applications)."""

    id: str
    kind: str                         # "extract" | "apply"
    items: list[Item]
    job_name: str                     # the job file's name, for the recorded command
    plugins: tuple[tuple[str, str], ...] = ()   # in-process plugins to register: (name, module)
    env: tuple[tuple[str, str], ...] = ()       # the coordinator's plugin environment
    deps: tuple[str, ...] = ()        # ids of the tasks this one needs (their components)


@dataclass
class ItemResult:
    id: str
    status: str                       # "done" | "failed"
    seconds: float = 0.0             # wall-clock seconds in the worker
    cpu_seconds: float = 0.0         # CPU seconds of the worker (the task's, split evenly)
    output_sha256: str | None = None
    error: str | None = None
    traceback: str | None = None      # for errors that are not UsdemoErrors (bugs)
    warnings: list[str] = field(default_factory=list)


#: Environment variables that decide which plugins load (see :mod:`usdemo.plugins`).
PLUGIN_ENV = ("USDEMO_DISABLE_PLUGIN_AUTOLOAD", "USDEMO_DISABLED_PLUGINS")


def plugin_env() -> tuple[tuple[str, str], ...]:
    return tuple((k, os.environ.get(k, "")) for k in PLUGIN_ENV)


def ensure_plugins(plugins: Sequence[tuple[str, str]], env: Sequence[tuple[str, str]] = ()) -> None:
    """Make this process's plugin host match the coordinator's: the same plugin environment
    (a pool worker is forked from a fork server started earlier, maybe under another one) and
    the coordinator's in-process registrations ``plugins``."""
    from ..plugins import PluginHost, get_host, reset_host
    stale = False
    for k, v in env:
        if os.environ.get(k, "") != v:
            os.environ[k] = v
            stale = True
    host = None if stale else get_host()
    if host is not None and all(host.pm.get_plugin(name) is not None for name, _ in plugins):
        return
    reset_host(PluginHost(extra_plugins={n: importlib.import_module(m) for n, m in plugins}))


def init_worker() -> None:
    """Process-pool initializer: Ctrl-C is the coordinator's to handle; SIGTERM unwinds cleanly.

    Unwinding (rather than dying) on SIGTERM lets ``atomic_output`` delete its temporary file.
    usdemo.parallel threads are off in workers (``USDEMO_THREADS=1``), and so are polars' own
    (``POLARS_MAX_THREADS=1``), unless the user set them.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the pool's processes already use the cores: no usdemo.parallel threads inside each
    os.environ.setdefault(parallel.THREADS_VARIABLE, "1")
    os.environ.setdefault("POLARS_MAX_THREADS", "1")  # read before polars is first imported

    def _term(signum: int, frame: Any) -> None:
        if not _busy:
            os._exit(128 + signum)      # idle or still starting: nothing to roll back
        raise SystemExit(128 + signum)  # inside a task: unwind so atomic_output cleans up

    signal.signal(signal.SIGTERM, _term)
    _watch_parent()
    try:  # load pxr and the plugins now (already done in a warm fork server)
        importlib.import_module("usdemo.batch.warm")
    except Exception:  # noqa: BLE001 - the first task reports whatever is really broken
        pass


def _watch_parent(interval: float = 0.5) -> None:
    """Exit when the coordinator (or fork server) that started this worker is gone (SIGKILL,
    a crashed node): an orphaned worker would otherwise wait for work for ever."""
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="usdemo-batch-parent-watch", daemon=True).start()


def warm_up() -> None:
    """A no-op task: submitting it makes a pool start its workers (and their imports) early."""


def _relocated(clip: Clip, inp: Input) -> Clip:
    """The clip with its source path relative to the job file (outputs do not depend on where the tree is)."""
    src = dataclasses.replace(clip.source, path=inp.rel, sha256=inp.sha256)
    return clip.replace(source=src)


def _read(inp: Input, reader: str | None, options: dict[str, Any], notes: list[str]) -> Clip:
    from ..api import read_clip
    return _relocated(read_clip(inp.path, reader, **options, warn=notes.append), inp)


@functools.lru_cache(maxsize=32)
def _load_component(path: str, mtime_ns: int, size: int) -> Any:
    from ..component.file import load_component
    return load_component(path)


def _component(path: str) -> Any:
    st = os.stat(path)
    return _load_component(path, st.st_mtime_ns, st.st_size)


def _check_contained(item: Item) -> None:
    """Just before writing: no directory between the output directory and the output has
    become a symbolic link since the plan checked (the write would go where the link points)."""
    from ..paths import contained_output
    parts = PurePosixPath(item.id).parts
    root = Path(item.output).parents[len(parts) - 1]
    contained_output(root, item.id)


def _provenance(task: Task, item: Item, sources: list[dict[str, str]], **extra: Any) -> dict[str, Any]:
    from ..provenance import make_provenance
    return make_provenance(sources, argv=["batch", task.job_name], batch_item=item.id, **extra)


def _failure(item: Item, exc: Exception, seconds: float, notes: list[str]) -> ItemResult:
    if isinstance(exc, UsdemoError):
        return ItemResult(item.id, "failed", seconds, error=str(exc), warnings=list(notes))
    return ItemResult(item.id, "failed", seconds, error=f"{type(exc).__name__}: {exc}",
                      traceback="".join(traceback.format_exception(exc)), warnings=list(notes))


@contextlib.contextmanager
def _capturing(notes: list[str]) -> Iterator[None]:
    """Collect Python warnings (e.g. UsdemoWarning for unmatched joints) into ``notes``.

    The coordinator prints them; a worker's stderr may be nowhere (a farm node). Not
    thread-safe (``warnings.catch_warnings``), which only matters for a Dask cluster of threads.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            notes.extend(str(w.message) for w in caught)


def _extract(task: Task, item: ExtractItem) -> ItemResult:
    from ..api import extract
    from ..component.file import save_component
    t0 = time.perf_counter()
    notes: list[str] = []
    try:
        with _capturing(notes):
            neutral = _read(item.neutral, item.reader, item.read_options, notes)
            emotional = _read(item.emotional, item.reader, item.read_options, notes)
            comp = extract(neutral, emotional, estimator=item.estimator, params=item.params or None,
                           joint_map=item.joint_map)
            prov = _provenance(task, item, [
                {"role": "neutral", "path": item.neutral.rel, "sha256": item.neutral.sha256},
                {"role": "emotional", "path": item.emotional.rel, "sha256": item.emotional.sha256}],
                estimator=item.estimator, params=dict(sorted(item.params.items())) or None)
            _check_contained(item)
            save_component(comp, item.output, force=True, inputs=[item.neutral.path, item.emotional.path],
                           provenance=prov)
        return ItemResult(item.id, "done", time.perf_counter() - t0, output_sha256=sha256_file(item.output),
                          warnings=notes)
    except Exception as exc:  # noqa: BLE001 - one failing item must not stop the others
        return _failure(item, exc, time.perf_counter() - t0, notes)


def _apply_all(task: Task, items: list[ApplyItem]) -> list[ItemResult]:
    from ..api import apply, write_clip
    from ..postprocess import provenance as postprocess_provenance
    t0 = time.perf_counter()
    first = items[0]
    read_notes: list[str] = []
    try:
        with _capturing(read_notes):
            target = _read(first.target, first.reader, first.read_options, read_notes)
    except Exception as exc:  # noqa: BLE001
        dt = (time.perf_counter() - t0) / len(items)
        return [_failure(it, exc, dt, read_notes) for it in items]
    share = (time.perf_counter() - t0) / len(items)
    out = []
    for n, it in enumerate(items):
        t1 = time.perf_counter()
        notes = list(read_notes) if n == 0 else []
        try:
            with _capturing(notes):
                comp = _component(it.component_path)
                if it.carry:
                    from ..carry.layer import load_carry
                    from ..carry.transfer import apply as carry_apply
                    clip, decision = carry_apply(comp, target, load_carry(it.carry), intensity=it.intensity,
                                                 params=it.params or None, joint_map=it.joint_map,
                                                 min_match=it.min_match, feet=it.feet)
                    notes.append(decision.message)
                else:
                    clip = apply(comp, target, intensity=it.intensity, params=it.params or None,
                                 joint_map=it.joint_map, min_match=it.min_match, feet=it.feet)
                comp_sha = sha256_file(it.component_path)
                carry_src = [{"role": "carry", "path": it.carry, "sha256": sha256_file(it.carry)}] if it.carry else []
                prov = _provenance(task, it, [
                    {"role": "target", "path": it.target.rel, "sha256": it.target.sha256},
                    {"role": "component", "path": it.component_rel, "sha256": comp_sha}] + carry_src,
                    component=it.component, estimator=comp.estimator, intensity=it.intensity,
                    params=dict(sorted(it.params.items())) or None, **postprocess_provenance(clip, it.feet))
                opts: dict[str, Any] = {"provenance": prov, "warn": notes.append}
                if it.over:
                    opts["over"] = it.over
                    if it.read_options.get("skeleton"):
                        opts["skeleton"] = it.read_options["skeleton"]
                _check_contained(it)
                write_clip(clip, it.output, it.writer, force=True,
                           inputs=[it.target.path, it.component_path], **opts)
            out.append(ItemResult(it.id, "done", share + time.perf_counter() - t1,
                                  output_sha256=sha256_file(it.output),
                                  warnings=notes))
        except Exception as exc:  # noqa: BLE001
            out.append(_failure(it, exc, share + time.perf_counter() - t1, notes))
    return out


_busy = False   # a pool worker is inside run_task (see init_worker's SIGTERM handler)


def run_task(task: Task) -> list[ItemResult]:
    """Run every item of ``task``; one result per item, in order."""
    global _busy
    _busy = True
    try:
        ensure_plugins(task.plugins, task.env)
        cpu0 = time.process_time()
        if task.kind == "extract":
            results = [_extract(task, it) for it in task.items]  # type: ignore[arg-type]
        else:
            results = _apply_all(task, task.items)  # type: ignore[arg-type]
    finally:
        _busy = False
    cpu = (time.process_time() - cpu0) / max(1, len(results))
    for r in results:
        r.cpu_seconds = cpu
    return results


__all__ = ["Task", "ItemResult", "run_task", "init_worker", "ensure_plugins"]
