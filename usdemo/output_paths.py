"""Output paths every command checks before it reads anything: one place, one set of rules.

A command calls :func:`output_file` (or :func:`output_dir` for a directory it fills) for each of
its outputs first, so that a refused output costs nothing (``usdemo evaluate`` no longer runs its
whole evaluation before finding it cannot write). The rules:

- its text is one the OS takes (:func:`usdemo.paths.check_path_text`: no NUL, no name over
  255 bytes);
- an output may not be one of the inputs, may not be a directory (a file output), and is
  replaced only with ``--force`` (:func:`usdemo.atomic.check_output_path`);
- a file output's directory must exist, unless ``--mkdir`` asks for the missing ones (then
  they are created when the file is written): a typo in a directory name is an error, not a
  new directory tree. A directory output (``usdemo demo -o DIR``, ``evaluate -o DIR``) is
  created with its parents, since it is what ``-o`` names; the command says so;
- the directory the output goes into (or, with ``--mkdir``, the nearest existing one above it)
  must be writable, checked by creating and removing a temporary file there, which is what
  writing will do (``os.access`` says yes to root even on a directory marked immutable, and
  knows nothing of read-only mounts).

Errors are :class:`~usdemo.errors.OutputError` naming the output.
"""
from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from .atomic import check_output_path
from .errors import OutputError
from .paths import check_path_text

MKDIR_HELP = "create the output's missing parent directories (without it they must exist)"


def add_mkdir_option(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--mkdir``: create missing directories above the outputs."""
    p.add_argument("--mkdir", action="store_true", help=MKDIR_HELP)


def _nearest_existing(path: Path) -> Path:
    for parent in path.absolute().parents:
        if parent.exists():
            return parent
    return Path(path.absolute().anchor)


def check_writable_dir(directory: Path, output: Path) -> None:
    """OutputError unless a file can be created in ``directory`` (the one ``output`` goes into)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".usdemo-probe-", dir=directory)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OutputError(f"cannot write into {directory}: {reason}", path=output) from None
    os.close(fd)
    os.unlink(name)


def _check_parents(out: Path, mkdir: bool) -> None:
    parent = out.absolute().parent
    if parent.is_dir():
        check_writable_dir(parent, out)
        return
    existing = _nearest_existing(out)
    if not existing.is_dir():
        raise OutputError(f"{existing} is a file, not a directory", path=out)
    if not mkdir:
        missing = os.path.relpath(parent, existing)
        raise OutputError(f"directory {parent} does not exist ({missing} is missing under {existing}); "
                          "create it or pass --mkdir", path=out)
    check_writable_dir(existing, out)


def output_file(path: str | os.PathLike, *, inputs: Iterable[str | os.PathLike] = (),
                force: bool = False, mkdir: bool = False) -> Path:
    """Check a file output (the rules in the module docstring); returns it as a Path."""
    check_path_text(path, "output", OutputError)
    out = check_output_path(path, inputs=inputs, force=force)
    _check_parents(out, mkdir)
    return out


def output_dir(path: str | os.PathLike) -> Path:
    """Check a directory the command writes into (it may exist, or be created with its parents
    by the command: it is what ``-o`` names); returns it as a Path."""
    check_path_text(path, "output", OutputError)
    out = Path(path)
    if out.exists():
        if not out.is_dir():
            raise OutputError(f"output {out} exists and is not a directory")
        check_writable_dir(out, out)
        return out
    _check_parents(out, mkdir=True)
    return out

