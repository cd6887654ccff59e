"""Batch mode: build an emotion library once and apply it to many clips (``usdemo batch``).

The pipeline, one module per step:
  :mod:`.jobfile`   TOML job file -> validated :class:`~.jobfile.Job` (errors name file and line);
  :mod:`.plan`      Job -> items (extractions, applications expanded from globs and templates),
                    with the applications depending on the extractions they need;
  :mod:`.manifest`  per-output-directory manifests: which outputs are up to date;
  :mod:`.tasks`     what runs in a worker: read, extract/apply, write atomically;
  :mod:`.executors` in-process, local process pool, Dask distributed;
  :mod:`.runner`    the coordinator: dependencies, progress, failures, Ctrl-C;
  :mod:`.progress`  progress bar (tty) or plain lines; :mod:`.report` summary table and JSON.

The file format and the behaviour are documented in ``docs/batch.md``.
"""
from __future__ import annotations

__all__ = ["EXECUTORS", "load_job", "build_plan", "run_batch"]

#: the ``--executor`` choices (:mod:`.executors`); here so that ``usdemo --help`` imports no batch module
EXECUTORS = ("local", "dask")


def __getattr__(name: str):
    if name == "load_job":
        from .jobfile import load_job
        return load_job
    if name == "build_plan":
        from .plan import build_plan
        return build_plan
    if name == "run_batch":
        from .runner import run_batch
        return run_batch
    raise AttributeError(f"module 'usdemo.batch' has no attribute {name!r}")
