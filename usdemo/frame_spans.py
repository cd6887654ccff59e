"""Split work over frames into contiguous spans that run in threads at once.

numpy releases the GIL inside each operation on arrays of more than a few hundred elements, so
per-frame-independent array code (Euler conversion, forward kinematics) runs on every core when
the frames are cut into spans, one thread each. Short clips stay in one span: below
:data:`MIN_FRAMES` the thread start costs more than it saves.

``USDEMO_THREADS=N`` caps the threads (``1`` turns this off; the batch runner's worker
processes set it to 1 so that N workers do not each start N threads).
"""
from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

#: frames below which one span (no thread) is used
MIN_FRAMES = 4096
#: the environment variable that caps the thread count
THREADS_VARIABLE = "USDEMO_THREADS"


def thread_count() -> int:
    """Threads to use: ``USDEMO_THREADS`` if set (>= 1), else the cores, at most 4."""
    raw = os.environ.get(THREADS_VARIABLE, "").strip()
    if raw:
        try:
            return max(1, int(raw))
        except ValueError:
            pass
    return min(4, os.cpu_count() or 1)


def spans(n_frames: int, min_frames: int | None = None) -> list[tuple[int, int]]:
    """Contiguous ``(start, stop)`` frame spans covering ``range(n_frames)``, one per thread
    (one span below ``min_frames``, default :data:`MIN_FRAMES`)."""
    count = thread_count() if n_frames >= (MIN_FRAMES if min_frames is None else min_frames) else 1
    count = max(1, min(count, n_frames))
    bounds = [round(i * n_frames / count) for i in range(count + 1)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def run(work: Callable[[int, int], None], frame_spans: list[tuple[int, int]]) -> None:
    """Call ``work(start, stop)`` for every span, in threads when there are several.

    Exceptions are re-raised in the caller (the first span's first).
    """
    if len(frame_spans) <= 1:
        for a, b in frame_spans:
            work(a, b)
        return
    with ThreadPoolExecutor(len(frame_spans), thread_name_prefix="usdemo-frames") as pool:
        futures = [pool.submit(work, a, b) for a, b in frame_spans]
        for future in futures:
            future.result()
