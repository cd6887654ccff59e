"""Atomic output: write to a temporary file beside the target, then rename over it.

Nothing half-written is ever left at the output path, and an input is never overwritten.
"""
from __future__ import annotations

import contextlib
import glob
import hashlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import OutputError, UsdemoError
from .usd.formats import READ_EXTENSIONS


def _default_file_mode() -> int:
    """The mode ``open()`` would give a new file: 0o666 less the process umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


# mkstemp creates 0600 files; outputs must get the permissions an ordinary new file would get
_FILE_MODE = _default_file_mode()


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_output_path(path: str | os.PathLike, *, inputs: Iterable[str | os.PathLike] = (),
                      force: bool = False) -> Path:
    """Refuse an output that equals an input, is a directory, lies below a file, exists when
    ``force`` is false, or (existing) is a layer or asset a USD input's stage composes."""
    out = Path(path)
    inputs = list(inputs)
    for inp in inputs:
        if _same_file(out, Path(inp)):
            raise OutputError(f"output {out} is also an input; usdemo never overwrites its inputs")
    if out.is_dir():
        raise OutputError(f"output {out} is a directory; expected a file path")
    if out.exists():
        if not force:
            raise OutputError(f"output {out} exists; pass --force to replace it")
        _refuse_composed(out, inputs)
    for parent in out.parents:  # the nearest existing ancestor must be a directory
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"output {out}: {parent} is a file, not a directory")
            break
    return out


#: the suffixes of USD files, whose stage may compose other files
_USD_SUFFIXES = READ_EXTENSIONS


def _refuse_composed(out: Path, inputs: Iterable[str | os.PathLike]) -> None:
    """An existing output that a USD input composes (sublayer, reference, payload, an asset they
    name) is part of that input: replacing it, even with --force, would destroy the input."""
    real = os.path.join(os.path.realpath(out.parent), out.name)  # a link itself is replaced, not followed
    for inp in inputs:
        if Path(inp).suffix.lower() not in _USD_SUFFIXES or not os.path.isfile(inp):
            continue
        from .usd.dependencies import composed_files  # pxr only when a USD input is involved
        if real in composed_files(inp)[1:]:
            raise OutputError(f"output {out} is a layer (or asset) that the input {inp} composes; "
                              "usdemo never overwrites a layer of its input's stage, even with --force")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, inputs: Iterable[str | os.PathLike] = (),
                  force: bool = False) -> Iterator[Path]:
    """Yield a temporary path with the same suffix as ``path``; rename it to ``path`` on success.

    On any exception (KeyboardInterrupt included) the temporary file is removed and ``path``
    is left as it was. The suffix is kept so that writers that pick a format from the
    extension (USD's .usda/.usdc) behave as for the final name.
    """
    out = check_output_path(path, inputs=inputs, force=force)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=out.suffix or ".tmp", dir=out.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, _FILE_MODE)
    try:
        yield tmp
        os.replace(tmp, out)
    except BaseException as exc:
        # the temporary file, and any a writer made beside it from its name (USD saves through a
        # temporary file of its own, left behind when it is interrupted)
        for leftover in (tmp, *out.parent.glob(glob.escape(tmp.stem) + ".*")):
            with contextlib.suppress(OSError):
                leftover.unlink()
        if isinstance(exc, UsdemoError):
            _name_the_output(exc, tmp, out)
        raise


def _name_the_output(exc: UsdemoError, tmp: Path, out: Path) -> None:
    """A writer's error names the file it was given; the user knows only the output's name."""
    if exc.path is not None and os.path.abspath(exc.path) == os.path.abspath(tmp):
        exc.path = os.fspath(out)
    exc.message = exc.message.replace(os.fspath(tmp), os.fspath(out)).replace(tmp.name, out.name)


def sha256_file(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    with open(path, "rb") as f:
        if hasattr(hashlib, "file_digest"):  # Python 3.11+: reads into one reused buffer
            return hashlib.file_digest(f, "sha256").hexdigest()
        h = hashlib.sha256()
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()
