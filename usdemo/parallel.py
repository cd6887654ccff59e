"""Independent array work in threads: spans of frames, or groups of joints.

numpy releases the GIL inside each operation on arrays of more than a few hundred elements, so
array code whose pieces do not depend on each other (Euler conversion and forward kinematics per
span of frames; the method's features, rebuild and resampling per group of joints) runs on every
core when the pieces go to threads. Small work stays in the calling thread: below
:data:`MIN_FRAMES` frames the thread start costs more than it saves.

``USDEMO_THREADS=N`` caps the threads (``1`` turns this off; the batch runner's worker
processes set it to 1 so that N workers do not each start N threads).

Work made of many small operations (the method's joint groups: thousands of numpy calls on
cache-sized blocks each) runs in the calling thread unless ``USDEMO_THREADS`` is set: every
call hands the GIL over, and two threads made it slower than one on the 2-vCPU machine this
project is measured on (``bench_method.py --threads 1,2``, benchmarks/README.md). Large
operations (Euler conversion and forward kinematics over spans of frames, a few calls of ~1M
elements each) gain there and stay threaded.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: frames below which one span (no thread) is used
MIN_FRAMES = 4096
#: the environment variable that caps the thread count
THREADS_VARIABLE = "USDEMO_THREADS"


def requested_threads() -> int | None:
    """``USDEMO_THREADS`` as a count (>= 1), or None when it is unset or not a number."""
    raw = os.environ.get(THREADS_VARIABLE, "").strip()
    try:
        return max(1, int(raw)) if raw else None
    except ValueError:
        return None


def thread_count() -> int:
    """Threads to use: ``USDEMO_THREADS`` if set (>= 1), else the cores, at most 4."""
    requested = requested_threads()
    return requested if requested is not None else min(4, os.cpu_count() or 1)


def spans(n_frames: int, min_frames: int | None = None) -> list[tuple[int, int]]:
    """Contiguous ``(start, stop)`` frame spans covering ``range(n_frames)``, one per thread
    (one span below ``min_frames``, default :data:`MIN_FRAMES`)."""
    count = thread_count() if n_frames >= (MIN_FRAMES if min_frames is None else min_frames) else 1
    count = max(1, min(count, n_frames))
    bounds = [round(i * n_frames / count) for i in range(count + 1)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def run(work: Callable[[int, int], None], frame_spans: Sequence[tuple[int, int]]) -> None:
    """Call ``work(start, stop)`` for every span, in threads when there are several.

    Exceptions are re-raised in the caller (the first span's first).
    """
    map_in_threads(lambda span: work(*span), frame_spans, threads=len(frame_spans))


def map_in_threads(work: Callable[[T], R], items: Iterable[T], *, threads: int | None = None,
                   n_frames: int | None = None, small_ops: bool = False) -> list[R]:
    """``[work(item) for item in items]``, the items shared among threads.

    threads: at most this many (default :func:`thread_count`); ``n_frames``: the frames each
    item covers, when known: under :data:`MIN_FRAMES` everything runs in the calling thread.
    ``small_ops``: each item is many small numpy calls; unless ``threads`` is given, threads
    only when ``USDEMO_THREADS`` asks for them (module docstring).
    Results keep the items' order; the first exception (in item order) is re-raised once the
    items already running have finished, and the items not yet started are cancelled.
    """
    items = list(items)
    count = min(len(items), thread_count() if threads is None else threads)
    if small_ops and threads is None and requested_threads() is None:
        count = 1
    if n_frames is not None and n_frames < MIN_FRAMES:
        count = 1
    if count <= 1:
        return [work(item) for item in items]
    with ThreadPoolExecutor(count, thread_name_prefix="usdemo-parallel") as pool:
        futures = [pool.submit(work, item) for item in items]
        try:
            return [future.result() for future in futures]
        except BaseException:  # an error or Ctrl-C: do not start the items still queued
            for future in futures:
                future.cancel()
            raise
