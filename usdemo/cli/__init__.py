"""The ``usdemo`` command: argparse subcommands, one module each in this package.

Each command module defines ``add_parser(subparsers)`` (which sets ``func`` to its ``run``) and
``run(args) -> int``. Exit codes: 0 success; 1 an error in input, options or output (printed as
``usdemo: error: ...``, traceback only with ``--debug``; any other exception is a bug and ends
in the same one line, naming the command and the exception); 2 bad usage (argparse); 130 interrupted
(Ctrl-C); 143 terminated (SIGTERM, handled as Ctrl-C: no temporary file is left); 141 output pipe
closed.
Commands that check (``usdemo check``) return 1 when the check fails.
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Sequence

from .. import __version__
from ..errors import UsdemoError, one_line

#: Subcommand modules, in the order ``usdemo --help`` lists them.
COMMANDS = ["plugins", "convert", "inspect", "check", "extract", "apply", "transfer", "demo", "batch", "evaluate", "learn", "preview"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="usdemo",
        description="Give character animation an emotion: extract an emotion component from a "
                    "neutral/emotional pair of clips and add it to any motion, as UsdSkel layers.")
    parser.add_argument("--version", action="version", version=f"usdemo {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def _warn_to_stderr(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
    print(f"usdemo: warning: {message}", file=sys.stderr)


class _Termination:
    """SIGTERM (a farm's job killer, ``timeout``) is handled as Ctrl-C is: whatever the current
    SIGINT handler does (raise KeyboardInterrupt, so temporary files are removed; or the batch
    runner's orderly stop), and the exit code becomes 143 instead of 130."""

    def __init__(self) -> None:
        self.received = False
        self._old = None

    def _handler(self, signum, frame):  # noqa: ANN001
        self.received = True
        handler = signal.getsignal(signal.SIGINT)
        if callable(handler):
            handler(signal.SIGINT, frame)
        else:
            raise KeyboardInterrupt

    def __enter__(self) -> "_Termination":
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGTERM, self._handler)
        return self

    def __exit__(self, *exc) -> None:  # noqa: ANN002
        if self._old is not None:
            signal.signal(signal.SIGTERM, self._old)

    def exit_code(self, rc: int) -> int:
        return 143 if self.received and rc == 130 else rc


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    old_show = warnings.showwarning
    warnings.showwarning = _warn_to_stderr
    try:
        with _Termination() as term:
            return term.exit_code(_run(args))
    finally:
        warnings.showwarning = old_show


def _run(args: argparse.Namespace) -> int:
    """The command, with errors turned into one line and an exit code."""
    try:
        return int(args.func(args) or 0)
    except UsdemoError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"usdemo: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("usdemo: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `usdemo inspect ... | head`: the reader went away; say nothing more, like cat does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except Exception as exc:  # a bug (or a library's surprise): still one line and exit 1
        if args.debug:
            traceback.print_exc()
        print(internal_error_line(args.command, exc, debug=args.debug), file=sys.stderr)
        return 1


def internal_error_line(command: str, exc: BaseException, *, debug: bool = False) -> str:
    """The one line an unexpected exception ends in: the command, the exception, the way on."""
    text = one_line(str(exc))
    what = type(exc).__name__ + (f": {text}" if text else "")
    hint = "the traceback is above" if debug else "run with --debug for the traceback"
    return f"usdemo: error: internal error in 'usdemo {command}': {what} (a bug; {hint})"
