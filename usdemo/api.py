"""The Python API behind the commands: read, write, extract, apply, transfer."""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .atomic import atomic_output
from .clip import Clip
from .errors import InputError, OutputError, UsdemoError
from .paths import check_input_file
from .plugins import get_host


def read_clip(path: str | os.PathLike, reader: str | None = None, **options: Any) -> Clip:
    """Read ``path`` with the reader named ``reader`` or the one for its extension.

    ``options`` are the standard read options of :mod:`usdemo.records` (units, drop_end_sites,
    skeleton, warn) and any the reader documents.
    """
    p = Path(path)
    # before the reader is chosen: a directory has no file type to name ("is a directory")
    check_input_file(p, "file", expected="a file to read")
    spec = get_host().by_extension("reader", p, reader)
    try:
        return spec.read(p, options)
    except UsdemoError as exc:
        if exc.path is None:
            exc.path = os.fspath(p)
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", path=p) from exc


def write_clip(clip: Clip, path: str | os.PathLike, writer: str | None = None, *,
               force: bool = False, inputs: Iterable[str | os.PathLike] = (), **options: Any) -> Path:
    """Write ``clip`` to ``path`` atomically with the writer named ``writer`` or the one for its extension.

    Refuses to overwrite an input, or an existing file unless ``force``. Returns the path.
    """
    out = Path(path)
    spec = get_host().by_extension("writer", out, writer)
    try:
        with atomic_output(out, inputs=inputs, force=force) as tmp:
            spec.write(clip, tmp, options)
    except OSError as exc:  # disk full, permission denied: the user's problem, not a bug
        raise OutputError(f"cannot write: {exc}", path=out) from exc
    return out


# Emotion transfer (usdemo.emotion_transfer) and the component file (usdemo.component.file).
from .component.file import load_component, save_component  # noqa: E402
from .emotion_transfer import apply, extract, transfer  # noqa: E402
