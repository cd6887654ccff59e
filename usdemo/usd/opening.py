"""Opening a USD file for reading: every failure an InputError naming the file.

- a missing file, a directory, a broken layer (text parser errors carry line and column), a
  .usdz holding no layer: InputError from the Tf error USD raises;
- a reference, payload or sublayer that does not resolve: InputError naming the prim that
  introduces it and the asset path (the stage would silently miss part of the scene);
- USD's own diagnostics (it prints warnings to the C-level stderr) are captured while the
  stage opens and handed to ``warn`` one line each, so the command line prints one
  ``usdemo: ...`` line per problem and no C++ noise.
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

from pxr import Sdf, Tf, Usd

from ..errors import InputError
from ..paths import check_input_file
from .stage_util import tf_error_text, usd_message

_CAPTURE_LOCK = threading.RLock()
_DIAG = re.compile(r"^(?:Warning|Coding Error|Runtime Error|Error): in \S+ at line \d+ of \S+ -- (.*)$")


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 while the block runs.

    Yields a list that holds the captured lines once the block has finished. Python's own
    ``sys.stderr`` is flushed first so nothing of ours is swallowed. fd 2 is process-wide, so
    captures are serialised by a lock (threaded batch workers); what another thread writes to
    fd 2 meanwhile is captured too and comes back through ``warn``, not lost.
    """
    lines: list[str] = []
    fd = 2  # C++ diagnostics go to the process's fd 2 whatever sys.stderr is
    with _CAPTURE_LOCK:
        try:
            sys.stderr.flush()
            saved = os.dup(fd)
        except (AttributeError, OSError, ValueError):  # no fd 2 (some embedded interpreters)
            yield lines
            return
        with tempfile.TemporaryFile(mode="w+b") as tmp:
            os.dup2(tmp.fileno(), fd)
            try:
                yield lines
            finally:
                os.dup2(saved, fd)
                os.close(saved)
                tmp.seek(0)
                lines.extend(tmp.read().decode("utf-8", "replace").splitlines())


def usd_diagnostics(lines: list[str]) -> list[str]:
    """The messages of USD diagnostic lines, without the C++ function and file."""
    out: list[str] = []
    continued = False  # inside a diagnostic whose text runs over several lines
    for line in lines:
        m = _DIAG.match(line.strip())
        if m:
            out.append(m.group(1).strip())
            continued = True
        elif line.strip():
            if continued and out:
                out[-1] += " " + line.strip()
            else:
                out.append(line.strip())
    return [usd_message(msg) for msg in out]


#: (mtime_ns, ctime_ns, size, inode) of each file as usdemo last opened it, by real path
_OPENED: dict[str, tuple[int, int, int, int]] = {}


def _file_signature(path: Path) -> tuple[int, int, int, int] | None:
    """What changes when a file is rewritten: the status-change time too, which a copy that
    puts the modification time back (``cp -p``, ``rsync``) cannot restore."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_ctime_ns, st.st_size, st.st_ino


def _refresh_cached_layer(path: Path, signature: tuple[int, int, int, int] | None) -> None:
    # Sdf keeps layers that are still referenced somewhere in memory; a file rewritten on disk
    # since then must not be read stale. Only a file that changed since usdemo last opened it
    # (or that usdemo has not opened) is reloaded: reloading a layer that another thread's
    # stage is reading from crashes USD (MemoryError, or a segfault). ``signature`` is the one
    # recorded after the open, taken before this decision: a rewrite landing after it is
    # seen at the next open.
    layer = Sdf.Layer.Find(os.fspath(path))
    if layer is not None and not layer.dirty:
        if signature is None or _OPENED.get(os.path.realpath(path)) != signature:
            layer.Reload(force=True)  # unforced, USD skips it when the mtime looks unchanged


def _open(path: str | os.PathLike) -> tuple[Usd.Stage, list[str], Path]:
    """(stage, USD's captured diagnostic lines, path); InputError for a missing file, a
    directory or a layer USD cannot open (line and column when the text parser gave them)."""
    p = check_input_file(path, "file", expected="a USD file")
    with captured_stderr() as noise:
        try:
            signature = _file_signature(p)
            _refresh_cached_layer(p, signature)
            stage = Usd.Stage.Open(os.fspath(p), Usd.Stage.LoadAll)
        except Tf.ErrorException as exc:
            stage = None
            error = exc
        else:
            error = None
    if error is not None:
        msg, line, col = tf_error_text(error)
        if p.suffix.lower() == ".usdz" and msg.startswith("Failed to open layer"):
            msg = ("the .usdz package holds no USD layer USD can open (its first file must be "
                   ".usda/.usdc/.usd)")
        raise InputError(f"cannot open as USD: {msg}", path=p, line=line, column=col)
    if stage is None:
        raise InputError("cannot open as USD", path=p)
    if signature is not None:
        with _CAPTURE_LOCK:
            _OPENED[os.path.realpath(p)] = signature
    return stage, noise, p


def open_stage(path: str | os.PathLike, warn: Callable[[str], None] | None = None) -> Usd.Stage:
    """The composed stage of ``path`` (everything loaded), composition errors and all (for
    validators, which report them); InputError if it cannot be opened at all."""
    stage, noise, p = _open(path)
    warn_diagnostics(p, noise, warn)
    return stage


def warn_diagnostics(path: str | os.PathLike, lines: list[str],
                     warn: Callable[[str], None] | None) -> None:
    """Hand each USD diagnostic of the captured ``lines`` to ``warn`` as ``"<path>: USD: <message>"``."""
    if warn is not None:
        for msg in usd_diagnostics(lines):
            warn(f"{path}: USD: {msg}")


def open_stage_for_reading(path: str | os.PathLike,
                           warn: Callable[[str], None] | None = None) -> Usd.Stage:
    """The composed stage of ``path`` (everything loaded), or an InputError saying why not
    (composition errors included)."""
    stage, noise, p = _open(path)
    errors = stage.GetCompositionErrors()
    if errors:
        first = errors[0]
        more = f" (and {len(errors) - 1} more composition error(s))" if len(errors) > 1 else ""
        site = getattr(getattr(first, "rootSite", None), "path", None)
        where = f" at prim <{site}>" if site is not None and str(site) not in ("", "/") else ""
        raise InputError(f"composition error{where}: {usd_message(str(first))}{more}", path=p)
    warn_diagnostics(p, noise, warn)
    return stage
