"""Path checks every command and file reader shares: what may be opened as an input, what may
be named as an output, and what a job file's output template may produce.

- :func:`check_path_text`: a path usdemo can hand to the operating system at all: no NUL byte,
  no name (component) over :data:`NAME_MAX` bytes, not over :data:`PATH_MAX` bytes in all.
  The OS refuses these with ``ValueError`` or ``OSError(ENAMETOOLONG)``, from deep inside
  whatever call meets them first; checking the text first gives one line naming the path.
- :func:`check_input_file`: an existing *regular* file (a symbolic link to one is fine). A
  FIFO, a character device (``/dev/zero``) or a socket is refused before it is opened: reading
  or hashing one never ends (or blocks until another process writes).
- :func:`contained_output`: an output path a template produced, kept inside a root directory:
  no absolute path, no ``..`` leaving the root, no symbolic link between the root and the file
  (a link inside the output tree would send the write anywhere), and the file itself is never
  a symbolic link that is followed (it is replaced, as ``os.replace`` does).

Errors are :class:`usdemo.errors.InputError` (inputs) or :class:`usdemo.errors.OutputError`.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path, PurePosixPath

from .errors import InputError, OutputError, UsdemoError

#: Longest file name (one path component) in bytes on the file systems usdemo meets (ext4,
#: xfs, APFS, NTFS's 255 UTF-16 units are at least this many bytes).
NAME_MAX = 255
#: Longest whole path in bytes (Linux's PATH_MAX).
PATH_MAX = 4096


def _shown(path: str, limit: int = 80) -> str:
    """``path`` shortened for a one-line message (its start and its end)."""
    text = path.replace("\0", "\\0")
    if len(text) <= limit:
        return text
    return f"{text[:limit // 2 - 2]}...{text[-(limit // 2 - 2):]}"


def path_text_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` cannot be handed to the OS (NUL byte, a name or the path too long), or None."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        raw = text
    else:
        raw = text.encode("utf-8", "surrogateescape")
    if b"\0" in raw:
        return "the path holds a NUL byte"
    if len(raw) > PATH_MAX:
        return f"the path is {len(raw)} bytes long; at most {PATH_MAX} are allowed"
    for part in raw.split(b"/"):
        if len(part) > NAME_MAX:
            return f"a file name in the path is {len(part)} bytes long; at most {NAME_MAX} are allowed"
    return None


def check_path_text(path: str | os.PathLike, what: str = "input",
                    error: type[UsdemoError] = InputError) -> None:
    """Raise ``error`` ("<what> <path>: ...") when ``path`` is not a path the OS can take."""
    problem = path_text_problem(path)
    if problem is not None:
        text = os.fspath(path)
        shown = _shown(text.decode("utf-8", "replace") if isinstance(text, bytes) else text)
        raise error(f"{what} {shown}: {problem}")


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_input_file(path: str | os.PathLike, what: str = "file", expected: str = "a regular file") -> Path:
    """``path`` as a Path if it names an existing regular file; else an InputError naming it.

    ``what`` names the kind of file in the messages ("no such job file"), ``expected`` what it
    should have been ("is a FIFO (named pipe), expected a regular file"). Nothing is opened: a
    FIFO is refused without blocking on it, a device without reading it.
    """
    check_path_text(path, what)
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"no such {what}", path=p) from None
    except NotADirectoryError:
        raise InputError(f"no such {what} (a component of the path is a file)", path=p) from None
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", path=p) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"is {_kind(st.st_mode)}, expected {expected}", path=p)
    return p


def contained_output(root: Path, relative: str, what: str = "output") -> Path:
    """The absolute path of ``relative`` (posix text from a template) below ``root``.

    ``root`` must be absolute and resolved (it may itself have been reached through links: the
    user chose it). Refused with an :class:`OutputError` (the caller adds the job file's line):
    an absolute ``relative``, one whose ``..`` leave ``root``, an empty name, a NUL byte or a
    name over :data:`NAME_MAX` bytes, and a directory between ``root`` and the file that is a
    symbolic link. The final component is not resolved: a link there is replaced by the
    output, never written through.
    """
    check_path_text(relative, what, OutputError)
    if not relative or relative.endswith("/"):
        raise OutputError(f"{what} {relative!r} names no file")
    pure = PurePosixPath(relative)
    if pure.is_absolute() or os.path.isabs(relative):
        raise OutputError(f"{what} {relative!r} is an absolute path; outputs go below the output "
                          f"directory {root}")
    parts: list[str] = []
    for part in pure.parts:
        if part == "..":
            if not parts:
                raise OutputError(f"{what} {relative!r} leaves the output directory {root} ('..')")
            parts.pop()
        elif part != ".":
            parts.append(part)
    if not parts:
        raise OutputError(f"{what} {relative!r} names the output directory itself, not a file")
    out = root.joinpath(*parts)
    check_path_text(out, what, OutputError)
    here = root
    for part in parts[:-1]:
        here = here / part
        if here.is_symlink():
            raise OutputError(f"{what} {relative!r}: {here} is a symbolic link; usdemo does not write "
                              "through links below the output directory")
        if not here.exists():
            break
    return out

