"""Progress on stderr: a one-line bar on a terminal, plain lines otherwise (logs, farm output).

Bar (redrawn in place, at most every 0.1 s)::

    batch [##########..........]  120/400  3 failed  12.1 items/s  ETA 0:23

Plain mode prints one line per finished item (and never uses ``\\r``)::

    usdemo batch: [120/400] done apply tired x1 -> run_001.bvh (0.41 s)
    usdemo batch: [121/400] FAILED apply tired x1 -> bad.bvh: bad.bvh:12:4: expected a number
"""
from __future__ import annotations

import shutil
import sys
import time
from typing import TextIO


class Progress:
    def __init__(self, total: int, stream: TextIO | None = None, tty: bool | None = None):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.total = total
        self.count = self.failed = 0
        self.start = time.monotonic()
        self._drawn = 0.0
        self._width = 0

    def item(self, label: str, status: str, seconds: float = 0.0, error: str | None = None) -> None:
        """One finished item (``done`` or ``failed``)."""
        self.count += 1
        if status == "failed":
            self.failed += 1
        if self.tty:
            if status == "failed":
                self._clear()
                print(f"usdemo batch: FAILED {label}: {error}", file=self.stream)
            self._draw(force=self.count == self.total or status == "failed")
        else:
            head = f"usdemo batch: [{self.count}/{self.total}]"
            if status == "failed":
                print(f"{head} FAILED {label}: {error}", file=self.stream, flush=True)
            else:
                print(f"{head} {status} {label} ({seconds:.2f} s)", file=self.stream, flush=True)

    def message(self, text: str) -> None:
        if self.tty:
            self._clear()
        print(f"usdemo batch: {text}", file=self.stream, flush=True)
        if self.tty and self.count:
            self._draw(force=True)

    def _clear(self) -> None:
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0

    def _draw(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._drawn < 0.1:
            return
        self._drawn = now
        elapsed = now - self.start
        rate = self.count / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.count) / rate if rate > 0 else 0.0
        cols = shutil.get_terminal_size((80, 20)).columns
        tail = f"  {self.count}/{self.total}"
        if self.failed:
            tail += f"  {self.failed} failed"
        tail += f"  {rate:.1f} items/s  ETA {int(eta) // 60}:{int(eta) % 60:02d}"
        width = max(10, min(40, cols - len(tail) - 10))
        filled = int(width * self.count / self.total) if self.total else width
        line = f"batch [{'#' * filled}{'.' * (width - filled)}]{tail}"
        self.stream.write("\r" + line.ljust(self._width))
        self.stream.flush()
        self._width = len(line)

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0
