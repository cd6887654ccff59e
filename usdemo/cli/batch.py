"""``usdemo batch JOB.toml``: extract an emotion library once and apply it to many clips.

Exit codes: 0 every item done or up to date; 1 some item failed (or the job was rejected
before any work); 130 interrupted (Ctrl-C). The job file format is in ``docs/batch.md`` and
:mod:`usdemo.batch.jobfile`.
"""
from __future__ import annotations

import argparse
import sys

from ..batch import EXECUTORS


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "batch", help="run a batch job: extract components once, apply them to many clips",
        description="Run the TOML job file JOB: extract each emotion component once, apply the "
                    "components to every target (globs) at every intensity, write the layers "
                    "atomically, skip outputs that are up to date (a manifest beside them records "
                    "the inputs' SHA-256 and the options), and report.")
    p.add_argument("job", metavar="JOB.toml", help="the job file (paths in it are relative to it)")
    p.add_argument("--workers", "-j", type=_positive, metavar="N",
                   help="parallel workers (default: all cores; 1 runs in this process)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local process pool (default) or Dask distributed")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786); default: a LocalCluster")
    p.add_argument("--force", action="store_true",
                   help="redo every item, even those up to date, and replace existing outputs")
    p.add_argument("--wait", action="store_true",
                   help="if another batch is writing to the same output directory, wait for it to "
                        "finish (default: refuse, naming it)")
    p.add_argument("--dry-run", "-n", action="store_true", help="print what would be done and stop")
    p.add_argument("--report", metavar="FILE", help="write a JSON report of every item to FILE")
    p.add_argument("--mkdir", action="store_true",
                   help="create --report's missing parent directories (without it they must exist)")
    p.add_argument("--no-progress-bar", action="store_true",
                   help="plain progress lines even on a terminal")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..batch.runner import BatchOptions, run_batch
    if args.scheduler and args.executor != "dask":
        from ..errors import UsdemoError
        raise UsdemoError("--scheduler needs --executor dask")
    opts = BatchOptions(executor=args.executor, workers=args.workers, scheduler=args.scheduler,
                        force=args.force, wait=args.wait, dry_run=args.dry_run, report=args.report,
                        mkdir=args.mkdir,
                        tty=False if args.no_progress_bar else None)
    result = run_batch(args.job, opts)
    if not args.dry_run:
        print(result.table())
        failed = [o for o in result.outcomes if o.status == "failed"]
        for o in failed:
            print(f"usdemo: error: {o.label}: {o.error}", file=sys.stderr)
        if result.interrupted:
            print("usdemo: interrupted", file=sys.stderr)
    return result.exit_code
