"""One batch at a time per output directory: an advisory lock file naming its holder.

``.usdemo-batch.lock`` in the output directory holds the holder's pid, host, job file and start
time (one JSON line) and is ``flock``-ed for as long as the run lasts. A second ``usdemo batch``
on the same directory refuses with one line naming the holder (or, with ``--wait``, waits for it
to finish); two runs would otherwise both run every item and race on the manifests.

Stale locks: the kernel drops a ``flock`` when its process dies (kill -9 included), so a lock
file that can be locked but still names a holder on this host was left by a run that is gone:
it is taken over, and the taker says so. A holder on another host (a shared file system, where
``flock`` may not reach across machines) cannot be checked from here: the run refuses, naming
the holder and the file to delete if that run is gone.

The file is removed when the run ends (and the output directory, if the lock made it and
nothing was written in it). A waiter that locked a file since removed (its inode is
no longer the path's) starts over, so two runs can never both believe they hold the lock.
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..errors import OutputError

LOCK_NAME = ".usdemo-batch.lock"
#: seconds between attempts while waiting (--wait)
POLL_SECONDS = 0.5


def _describe(holder: dict[str, Any]) -> str:
    pid, host = holder.get("pid", "?"), holder.get("host", "?")
    job = holder.get("job")
    since = holder.get("started")
    when = time.strftime(" since %Y-%m-%d %H:%M:%S", time.localtime(since)) if isinstance(since, (int, float)) else ""
    return f"pid {pid} on host {host}" + (f", job {job}" if job else "") + when


class OutputLock:
    """The lock of one output directory; :meth:`acquire` then :meth:`release` (or ``with``)."""

    def __init__(self, directory: str | os.PathLike, job: str | os.PathLike):
        self.dir = Path(directory)
        self.path = self.dir / LOCK_NAME
        self.job = os.fspath(job)
        self._fd: int | None = None
        self._made_dir = False  # this lock created the output directory

    def _read(self, fd: int) -> dict[str, Any]:
        os.lseek(fd, 0, os.SEEK_SET)
        raw = os.read(fd, 4096)
        try:
            data = json.loads(raw.decode("utf-8")) if raw.strip() else {}
        except (UnicodeDecodeError, ValueError):
            data = {}
        return data if isinstance(data, dict) else {}

    def _open_locked(self) -> tuple[int, bool]:
        """(fd of the lock file, whether this process got the flock)."""
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except FileNotFoundError:  # the output directory does not exist (yet, or any more)
                self.dir.mkdir(parents=True, exist_ok=True)
                self._made_dir = True
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return fd, False
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                return fd, True
            os.close(fd)  # the holder removed the file as we locked it: start over

    def acquire(self, *, wait: bool = False, say: Callable[[str], None] = lambda m: None) -> None:
        """Take the lock; OutputError naming the holder when another run has it (unless ``wait``:
        then wait for it, telling ``say`` once). A stale lock is taken over, and ``say`` told."""
        host = socket.gethostname()
        told = False
        while True:
            try:
                fd, got = self._open_locked()
            except OSError as exc:  # below a file, read-only, no permission
                above = next((p for p in (self.dir, *self.dir.parents) if p.exists()), None)
                if above is not None and not above.is_dir():
                    raise OutputError(f"output directory {self.dir}: {above} is a file, not a directory") from None
                raise OutputError(f"cannot create the batch lock {self.path}: {exc.strerror or exc}") from None
            holder = self._read(fd)
            if got and holder and holder.get("host") != host and holder.get("pid") is not None:
                got = False  # held from another machine: flock cannot tell us whether it lives
                remote = True
            else:
                remote = False
            if got:
                if holder.get("pid") is not None:  # named a holder, yet nobody holds the flock
                    say(f"took over the stale lock {self.path} of a batch that is no longer "
                        f"running ({_describe(holder)})")
                self._write(fd, host)
                self._fd = fd
                return
            os.close(fd)
            message = (f"the output directory {self.dir} is in use by another usdemo batch "
                       f"({_describe(holder) if holder else 'holder unknown'})")
            if not wait:
                if self._made_dir:
                    with contextlib.suppress(OSError):
                        self.dir.rmdir()
                hint = (f"; if that run is gone, delete {self.path}" if remote
                        else "; pass --wait to wait for it")
                raise OutputError(message + hint)
            if not told:
                say(message + ": waiting for it to finish")
                told = True
            time.sleep(POLL_SECONDS)

    def _write(self, fd: int, host: str) -> None:
        data = {"pid": os.getpid(), "host": host, "job": self.job, "started": time.time()}
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, (json.dumps(data, sort_keys=True) + "\n").encode("utf-8"))
        os.fsync(fd)

    def release(self) -> None:
        """Remove the lock file and drop the lock (a no-op when not held)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self._fd)  # closing drops the flock
        self._fd = None
        if self._made_dir:  # nothing was written (a refused run): leave no empty directory
            with contextlib.suppress(OSError):
                self.dir.rmdir()

    @contextlib.contextmanager
    def held(self, *, wait: bool = False, say: Callable[[str], None] = lambda m: None) -> Iterator["OutputLock"]:
        self.acquire(wait=wait, say=say)
        try:
            yield self
        finally:
            self.release()
