"""The end of a batch: the summary table (stdout) and the JSON report (``--report FILE``).

Table: one row per kind and a total, columns done / skipped / failed (and cancelled, after a
Ctrl-C) / seconds, where seconds is the sum of the items' own compute time (a worker's read of
a shared target is split among its items); the wall-clock time follows on its own line.

JSON report (unlike outputs, it may record the executor, workers and times)::

    {"format_version": 1, "job": "...", "executor": "local", "workers": 2, "force": false,
     "dry_run": false, "interrupted": false, "wall_seconds": 12.3,
     "summary": {"extract": {"done": 2, "skipped": 0, "failed": 0, "cancelled": 0, "seconds": 1.2,
                              "cpu_seconds": 1.1}, ...},
     "items": [{"id": "tired/run_x1.0.usda", "kind": "apply", "label": "...", "output": "/abs/path",
                "status": "done", "reason": "output missing", "seconds": 0.4, "cpu_seconds": 0.38,
                "error": null,
                "warnings": [], "traceback": null}, ...]}
"""
from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import atomic_output

STATUSES = ("done", "skipped", "failed", "cancelled")
KINDS = ("extract", "apply")
FORMAT_VERSION = 1


@dataclass
class Outcome:
    """What happened to one item."""

    id: str
    kind: str
    label: str
    output: str
    status: str = "cancelled"        # done | skipped | failed | cancelled (never ran)
    reason: str = ""                 # why it ran or was skipped
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    finished_at: float | None = None  # seconds from the start of the run to its result arriving
    error: str | None = None
    traceback: str | None = None
    warnings: list[str] = field(default_factory=list)


def summarize(outcomes: Iterable[Outcome]) -> dict[str, dict[str, Any]]:
    rows: dict[str, dict[str, Any]] = {k: {s: 0 for s in STATUSES} | {"seconds": 0.0, "cpu_seconds": 0.0}
                                       for k in (*KINDS, "total")}
    for o in outcomes:
        for k in (o.kind, "total"):
            rows[k][o.status] = rows[k].get(o.status, 0) + 1
            rows[k]["seconds"] += o.seconds
            rows[k]["cpu_seconds"] += o.cpu_seconds
    for r in rows.values():
        r["seconds"] = round(r["seconds"], 3)
        r["cpu_seconds"] = round(r["cpu_seconds"], 3)
    return rows


def format_table(summary: dict[str, dict[str, Any]], wall: float, executor: str, workers: int) -> str:
    cols = ["done", "skipped", "failed"]
    if summary["total"]["cancelled"]:
        cols.append("cancelled")
    head = ["kind", *cols, "seconds"]
    body = [[k, *(str(summary[k][c]) for c in cols), f"{summary[k]['seconds']:.2f}"]
            for k in (*KINDS, "total")]
    widths = [max(len(r[i]) for r in [head, *body]) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
             for r in [head, *body]]
    plural = "s" if workers != 1 else ""
    if workers == 0:
        lines.append(f"wall clock {wall:.2f} s, nothing to run")
    else:
        lines.append(f"wall clock {wall:.2f} s, {workers} {executor} worker{plural}")
    return "\n".join(lines)


def report_dict(job: str, outcomes: list[Outcome], *, executor: str, workers: int, force: bool,
                dry_run: bool, interrupted: bool, wall: float) -> dict[str, Any]:
    return {"format_version": FORMAT_VERSION, "job": job, "executor": executor, "workers": workers,
            "force": force, "dry_run": dry_run, "interrupted": interrupted, "wall_seconds": round(wall, 3),
            "summary": summarize(outcomes),
            "items": [{"id": o.id, "kind": o.kind, "label": o.label, "output": o.output, "status": o.status,
                       "reason": o.reason, "seconds": round(o.seconds, 4),
                       "cpu_seconds": round(o.cpu_seconds, 4),
                       "finished_at": None if o.finished_at is None else round(o.finished_at, 4),
                       "error": o.error,
                       "warnings": o.warnings, "traceback": o.traceback} for o in outcomes]}


def write_report(path: str | Path, data: dict[str, Any]) -> None:
    """Write the JSON report atomically (replacing an older report)."""
    with atomic_output(path, force=True) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
