"""The batch coordinator: plan, skip what is up to date, run the rest, record, report.

Order of events:
1. load and validate the job, build the plan (every problem in the job is raised here, before
   any work starts);
2. read the manifests; an output that exists but that no manifest records is refused unless
   ``force`` (the batch never silently replaces a file it did not make);
3. ``dry_run``: describe and stop;
4. mark the items to run ``pending``, remove temporaries a killed run left behind;
5. submit tasks whose dependencies are met (extractions first; a target's applications as soon
   as the components they need exist), collect results as they finish, mark outputs ``done``;
   an item that fails is reported and does not stop the others; applications of a component
   whose extraction failed fail with that reason without running;
6. on Ctrl-C: tasks not started are cancelled, running ones finish (atomic writes: no partial
   file); a second Ctrl-C terminates the workers (their temporary files are removed);
7. summary table, JSON report.
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from ..atomic import check_output_path
from ..errors import OutputError
from ..output_paths import output_dir, output_file
from ..usd.formats import READ_EXTENSIONS
from .executors import WorkerStopped, default_workers, make_executor, plugin_modules, prestart_local_pool
from .jobfile import Job, load_job
from .lock import OutputLock
from .manifest import Manifests, stale_temporaries_of
from .plan import ApplyItem, ExtractItem, Item, Plan, build_plan
from .progress import Progress
from .report import Outcome, format_table, report_dict, summarize, write_report
from .tasks import ItemResult, Task, plugin_env


@dataclass
class BatchOptions:
    executor: str = "local"
    workers: int | None = None       # None: all cores (local) / as many as cores (LocalCluster)
    scheduler: str | None = None
    processes: bool = True           # Dask LocalCluster of processes (False: threads)
    force: bool = False
    wait: bool = False               # wait for another batch holding the output directory's lock
    dry_run: bool = False
    report: str | None = None
    mkdir: bool = False              # --report's missing directories are created
    stream: TextIO | None = None     # progress and messages (default stderr)
    tty: bool | None = None          # force the bar on/off (default: stream.isatty())


@dataclass
class BatchResult:
    plan: Plan
    outcomes: list[Outcome]
    wall_seconds: float
    executor: str
    workers: int
    interrupted: bool = False
    report: dict[str, Any] = field(default_factory=dict)

    @property
    def summary(self) -> dict[str, dict[str, Any]]:
        return summarize(self.outcomes)

    @property
    def exit_code(self) -> int:
        """0 all done or skipped; 1 some failed; 130 interrupted."""
        if self.interrupted:
            return 130
        return 1 if any(o.status == "failed" for o in self.outcomes) else 0

    def table(self) -> str:
        return format_table(self.summary, self.wall_seconds, self.executor, self.workers)


#: At most this many applications per task: a worker reads a target once per task, while small
#: tasks keep the workers evenly loaded and let Ctrl-C cancel the rest quickly.
ITEMS_PER_TASK = 4


def _tasks(plan: Plan, to_run: list[Item], job_name: str) -> list[Task]:
    plugins, env = plugin_modules(), plugin_env()
    tasks: list[Task] = []
    extract_task: dict[str, str] = {}
    for it in to_run:
        if isinstance(it, ExtractItem):
            tid = f"extract:{it.component}"
            extract_task[it.component] = tid
            tasks.append(Task(tid, "extract", [it], job_name, plugins, env))
    groups: dict[tuple, list[ApplyItem]] = {}
    for it in to_run:
        if isinstance(it, ApplyItem):
            k = (it.target.path, it.reader, tuple(sorted(it.read_options.items())))
            groups.setdefault(k, []).append(it)
    n = 0
    for group in groups.values():
        for start in range(0, len(group), ITEMS_PER_TASK):
            items = group[start:start + ITEMS_PER_TASK]
            deps = tuple(dict.fromkeys(extract_task[i.component] for i in items
                                       if i.component in extract_task))
            tasks.append(Task(f"apply:{n}:{Path(items[0].target.path).name}", "apply", items, job_name,
                              plugins, env, deps))
            n += 1
    return tasks


class _Run:
    def __init__(self, plan: Plan, opts: BatchOptions, outcomes: dict[str, Outcome],
                 manifests: Manifests, progress: Progress):
        self.plan, self.opts, self.outcomes = plan, opts, outcomes
        self.manifests, self.progress = manifests, progress
        self.items = {it.id: it for it in plan.items}
        self.t0 = time.monotonic()
        self.stopping = False
        self.failed_components: dict[str, str] = {}

    def stop_now(self, ex: Any) -> None:
        """A second Ctrl-C: stop the running tasks now (their writes are rolled back)."""
        if ex is not None and not self.stopping:
            self.stopping = True
            self.progress.message("stopping the workers")
            ex.terminate()

    def record(self, res: ItemResult) -> None:
        it = self.items[res.id]
        o = self.outcomes[res.id]
        o.status, o.seconds, o.error, o.traceback = res.status, res.seconds, res.error, res.traceback
        o.cpu_seconds = res.cpu_seconds
        o.finished_at = time.monotonic() - self.t0
        o.warnings = list(res.warnings)
        if res.status == "done":
            self.manifests.of(it).mark_done(it, res.output_sha256 or "")
        elif isinstance(it, ExtractItem):
            self.failed_components[it.component] = res.error or "failed"
        for w in res.warnings:
            self.progress.message(f"warning: {it.label}: {w}")
        self.progress.item(it.label, res.status, res.seconds, res.error)
        self.manifests.flush()

    def fail_task(self, task: Task, message: str) -> None:
        for it in task.items:
            self.record(ItemResult(it.id, "failed", error=message))

    def ready(self, task: Task, done_tasks: set[str]) -> bool:
        return all(d in done_tasks for d in task.deps)

    def prune(self, task: Task) -> Task | None:
        """Drop (as failed) the items whose component could not be extracted; None if none is left."""
        keep = []
        for it in task.items:
            if isinstance(it, ApplyItem) and it.component in self.failed_components:
                self.record(ItemResult(it.id, "failed", error=f"not run: component {it.component!r} "
                                       f"failed ({self.failed_components[it.component]})"))
            else:
                keep.append(it)
        if not keep:
            return None
        task.items = keep
        return task

    def execute(self, ex: Any, tasks: list[Task]) -> bool:
        """Run ``tasks`` on ``ex``; True if interrupted."""
        waiting = list(tasks)
        running: dict[Any, Task] = {}
        done_tasks: set[str] = set()
        interrupted = False

        def submit_ready() -> None:
            for task in [t for t in waiting if self.ready(t, done_tasks)]:
                waiting.remove(task)
                t = self.prune(task)
                if t is None:
                    done_tasks.add(task.id)
                    continue
                try:
                    running[ex.submit(t)] = t
                except Exception as exc:  # noqa: BLE001 - e.g. the pool broke when a worker died
                    done_tasks.add(task.id)
                    self.fail_task(t, f"could not start: {type(exc).__name__}: {exc}")

        def collect(handles: set[Any]) -> None:
            for h in handles:
                task = running.pop(h)
                done_tasks.add(task.id)
                if h.cancelled():
                    continue  # its items stay "cancelled"
                try:
                    results = ex.result(h)
                except WorkerStopped:
                    continue  # stopped by a second Ctrl-C: its items stay "cancelled"
                except Exception as exc:  # noqa: BLE001 - a worker died, a Dask task was lost...
                    self.fail_task(task, str(exc))
                    continue
                for res in results:
                    self.record(res)

        try:
            submit_ready()
            while running:
                collect(ex.wait(list(running), timeout=0.5))
                submit_ready()
        except KeyboardInterrupt:
            interrupted = True
            ex.cancel()
            waiting.clear()
            n = sum(1 for h in running if not h.cancelled())
            if n:
                self.progress.message(f"interrupted: letting {n} running task(s) finish "
                                      "(Ctrl-C again to stop them now)")
            deadline = None
            while running:
                collect(ex.wait(list(running), timeout=0.25))
                if self.stopping and deadline is None:
                    deadline = time.monotonic() + 10
                if deadline is not None and time.monotonic() > deadline:
                    break   # workers that do not stop: their items stay "cancelled"
        return interrupted


class _CtrlC:
    """The batch's Ctrl-C policy, from the moment workers may exist until they are gone.

    The first Ctrl-C raises KeyboardInterrupt (the runner cancels what has not started and
    waits for the rest); any later one calls :attr:`stop_now` instead of raising, so it cannot
    break the shutdown half-way (which left pool workers waiting for a sentinel that never came,
    and the coordinator waiting for them at exit).
    """

    def __init__(self) -> None:
        self.seen = False
        self.stop_now: Callable[[], None] = lambda: None

    def _handler(self, signum: int, frame: Any) -> None:
        if not self.seen:
            self.seen = True
            raise KeyboardInterrupt
        self.stop_now()

    @contextlib.contextmanager
    def installed(self) -> Iterator["_CtrlC"]:
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        old = signal.signal(signal.SIGINT, self._handler)
        try:
            yield self
        finally:
            signal.signal(signal.SIGINT, old)


def run_batch(job_path: str | os.PathLike, opts: BatchOptions | None = None) -> BatchResult:
    """Run the job at ``job_path``; see the module docstring. Raises UsdemoError before any work."""
    opts = opts or BatchOptions()
    t0 = time.monotonic()
    job = load_job(job_path)
    ctrl_c = _CtrlC()
    with ctrl_c.installed():
        early = None
        try:
            if opts.executor == "local" and (opts.workers or default_workers()) > 1 and not opts.dry_run:
                # start the pool now: the workers' imports (pxr, plugins) overlap the planning
                prestart_local_pool()
                early = make_executor(opts.executor, opts.workers)
                ctrl_c.stop_now = early.terminate
                early.warm()
            return _run_job(job, opts, t0, early, ctrl_c)
        finally:
            if early is not None:
                # a no-op when _run_job used and closed it; otherwise (nothing to run, or a failure)
                # its workers are idle or still importing: stop them rather than wait for that
                early.close(kill=True)


def _run_job(job: Job, opts: BatchOptions, t0: float, early: Any, ctrl_c: _CtrlC) -> BatchResult:
    plan = build_plan(job)
    if opts.report:  # before the lock, which creates the output directory
        _check_report_path(Path(opts.report), plan, Manifests(plan.items), opts.mkdir)
    if opts.dry_run:
        return _run_plan(job, plan, opts, t0, early, ctrl_c)
    stream = opts.stream or sys.stderr
    # the lock file goes into the output directory: it must be writable (one line naming it)
    output_dir(plan.output_dir)
    with OutputLock(plan.output_dir, job.path).held(
            wait=opts.wait, say=lambda m: print(f"usdemo batch: {m}", file=stream, flush=True)):
        return _run_plan(job, plan, opts, t0, early, ctrl_c)


def _run_plan(job: Job, plan: Plan, opts: BatchOptions, t0: float, early: Any, ctrl_c: _CtrlC) -> BatchResult:
    """Everything after the plan (the output directory's lock held unless a dry run)."""
    manifests = Manifests(plan.items)
    outcomes: dict[str, Outcome] = {}
    to_run: list[Item] = []
    for it in plan.items:
        st = manifests.of(it).status(it, force=opts.force)
        o = Outcome(it.id, it.kind, it.label, it.output, reason=st.reason)
        if st.up_to_date:
            o.status = "skipped"
        else:
            if not st.owned and not opts.force:
                what = "is a symbolic link" if os.path.islink(it.output) else \
                    "exists and no batch manifest records it"
                raise OutputError(f"{it.id}: {it.output} {what}; pass --force to replace it",
                                  path=job.path)
            to_run.append(it)
        outcomes[it.id] = o
    _check_composed(job, to_run)
    if to_run and not opts.dry_run:
        # the output directory (created with its parents: the job names it) must be writable,
        # or every item would fail the same way after its inputs were read
        output_dir(plan.output_dir)
    stream = opts.stream or sys.stderr
    progress = Progress(len(to_run), stream, opts.tty)
    for w in manifests.warnings():
        progress.message(f"warning: {w}")
    ex_name = opts.executor if not (opts.executor == "local" and opts.workers == 1) else "in-process"
    if opts.dry_run:
        for it in to_run:
            outcomes[it.id].status = "would-run"
        _describe(plan, outcomes, to_run)
        return _finish(plan, opts, list(outcomes.values()), t0, ex_name, opts.workers or 0, False)

    skipped = len(plan.items) - len(to_run)
    if skipped:
        progress.message(f"{skipped} of {len(plan.items)} outputs are up to date, skipped "
                         "(--force rebuilds them)")
    interrupted = False
    workers = opts.workers or 0
    if to_run:
        for tmp in stale_temporaries_of(to_run):
            tmp.unlink(missing_ok=True)
        for it in to_run:
            manifests.of(it).mark_pending(it)
        for m in manifests.by_dir.values():
            m.remove_stale_temporaries()
        manifests.flush(now=True)
        tasks = _tasks(plan, to_run, job.path.name)
        run = _Run(plan, opts, outcomes, manifests, progress)
        run.t0 = t0
        ex = None
        try:
            ex = early or make_executor(opts.executor, opts.workers, opts.scheduler, opts.processes)
            ctrl_c.stop_now = lambda: run.stop_now(ex)
            ex_name, workers = ex.name, ex.workers
            interrupted = run.execute(ex, tasks)
        except KeyboardInterrupt:  # before execute could handle it (starting the executor)
            interrupted = True
        finally:
            manifests.flush(now=True)
            progress.close()
            if ex is not None:
                ex.close(kill=interrupted)
    return _finish(plan, opts, list(outcomes.values()), t0, ex_name, workers, interrupted)


def _real_parent(path: str) -> str:
    """``path`` with its directory resolved; its last component, if a link, is the link."""
    return os.path.join(os.path.realpath(os.path.dirname(path)), os.path.basename(path))


def _check_composed(job: Job, to_run: list[Item]) -> None:
    """Refuse, before any work, to replace an existing output that a USD input of the job
    composes (a sublayer, reference or payload of a target, an over asset): it is an input."""
    existing = {_real_parent(it.output): it for it in to_run if os.path.lexists(it.output)}
    if not existing:
        return
    usd_inputs = {i.path for it in to_run for i in it.inputs
                  if Path(i.path).suffix.lower() in READ_EXTENSIONS}
    if not usd_inputs:
        return
    from ..usd.dependencies import composed_files
    for path in sorted(usd_inputs):
        for real in composed_files(path)[1:]:
            if real in existing:
                it = existing[real]
                raise job.error(f"output {it.id} is a layer (or asset) that the input {path} composes; "
                                "usdemo never overwrites a layer of its input's stage, even with --force",
                                it.where)


def _check_report_path(path: Path, plan: Plan, manifests: Manifests, mkdir: bool = False) -> None:
    """Refuse, before any work, a ``--report`` path that the end of the run could not or must not
    write: the job file, an input, an output or a manifest of the job, or a path below a file."""
    taken = [plan.job.path, *(i.path for it in plan.items for i in it.inputs),
             *(it.output for it in plan.items), *(m.path for m in manifests.by_dir.values())]
    if path.is_dir():
        raise OutputError(f"--report {path} is a directory; expected a file path")
    try:
        check_output_path(path, inputs=taken, force=True)
    except OutputError:
        raise OutputError(f"--report {path} is a file of the job (its job file, an input, an output or a "
                          "manifest); choose another path") from None
    try:
        output_file(path, force=True, mkdir=mkdir)  # a missing or unwritable directory
    except OutputError as exc:
        raise OutputError(f"--report {exc.message}", path=exc.path) from None


def _finish(plan: Plan, opts: BatchOptions, outcomes: list[Outcome], t0: float, executor: str,
            workers: int, interrupted: bool) -> BatchResult:
    wall = time.monotonic() - t0
    res = BatchResult(plan, outcomes, wall, executor, workers, interrupted)
    res.report = report_dict(str(plan.job.path), outcomes, executor=executor, workers=workers,
                             force=opts.force, dry_run=opts.dry_run, interrupted=interrupted, wall=wall)
    if opts.report:
        write_report(opts.report, res.report)
    return res


def _describe(plan: Plan, outcomes: dict[str, Outcome], to_run: list[Item]) -> None:
    run_ids = {it.id for it in to_run}
    out = sys.stdout
    print(f"job {plan.job.path}: {len(plan.items)} outputs under {plan.output_dir}", file=out)
    for it in plan.items:
        o = outcomes[it.id]
        action = "run " if it.id in run_ids else "skip"
        deps = ""
        if isinstance(it, ApplyItem):
            deps = f"  [needs {it.component}]"
        print(f"  {action} {it.label} -> {it.id}  ({o.reason}){deps}", file=out)
    print(f"would run {len(to_run)}, skip {len(plan.items) - len(to_run)}", file=out)
