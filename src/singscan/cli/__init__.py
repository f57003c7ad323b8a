"""Command-line interface: a thin layer over the Python API.

Each command parses its options, calls the library (see the README's
"Python API" for the same work from Python) and prints the result.  Library
errors name the Python parameter at fault (``band must be in (0, 1)``); the
CLI alone spells parameters as flags (``--band``), through
:data:`singscan.flags.FLAGS`.

One module per group of commands (:mod:`singscan.cli.check`,
:mod:`singscan.cli.sweep`, …), the options they share in
:mod:`singscan.cli.declarations`, the application in :mod:`singscan.cli.application`;
here the entry point.

Exit codes: see :func:`main` (and the README's table).
"""

from __future__ import annotations

import contextlib
import os
import sys
import traceback

import typer

from .. import signals
from ..exceptions import SingscanError
from ..flags import error_message
from ..options import USAGE_ERROR, gather_multi_values, refuse_repeated_options
from ..outputs import GuardedStream
from .application import app
from .common import say

__all__ = ["INTERNAL_ERROR", "app", "main"]

#: Exit code of an internal error (a bug), apart from bad input (2) and --fail-on (1).
INTERNAL_ERROR = 3


def _exit_code(exc: BaseException) -> int | None:
    """The exit code of a command that raised ``exc``; None for a bug.

    Prints the one line that explains the exit, if any.
    """
    if isinstance(exc, typer.Exit):
        return int(exc.exit_code)
    if isinstance(exc, SystemExit) and isinstance(exc.code, (int, type(None))):
        return exc.code or 0
    if isinstance(exc, SingscanError):
        say(f"error: {error_message(exc, _command[0] if _command else None)}")
        return 2
    if isinstance(exc, USAGE_ERROR):
        ctx = getattr(exc, "ctx", None)
        hint = (
            f" (see `singscan {ctx.info_name} --help`)"
            if ctx and ctx.info_name != "singscan"
            else " (see `singscan --help`)"
        )
        say(f"error: {exc.format_message()}{hint}")  # type: ignore[attr-defined]
        return 2
    if isinstance(exc, (KeyboardInterrupt, typer.Abort)):
        return signals.exit_code()
    return None


_command: list[str] = []


def main(argv: list[str] | None = None) -> None:
    """Entry point: every exit of the CLI, and every line it prints about one.

    Exit codes: 0 ran; 1 a ``--fail-on`` condition was met; 2 bad input or an
    output that could not be written (one ``error:`` line on stderr); 3 an
    internal error (a bug: one ``internal error:`` line, the traceback with
    ``SINGSCAN_DEBUG=1``); 130 interrupted by SIGINT, 143 by SIGTERM.
    """
    stdout = GuardedStream(sys.stdout)
    sys.stdout = stdout
    code: int | None
    with signals.handling_interrupts():
        try:
            args = gather_multi_values(list(sys.argv[1:] if argv is None else argv))
            refuse_repeated_options(args)
            _command[:] = [a for a in args if not a.startswith("-")][:1]
            command = typer.main.get_command(app)
            # No arguments at all: the help, as `singscan --help` prints it, exit 0.
            result = command.main(args or ["--help"], prog_name="singscan", standalone_mode=False)
            code = result if isinstance(result, int) else 0
            stdout.flush()
        except BaseException as exc:  # noqa: BLE001 (the one place every exit is decided)
            code = _exit_code(exc)
            if code is None:
                if os.environ.get("SINGSCAN_DEBUG", "") not in ("", "0"):
                    traceback.print_exc()
                what = " ".join(str(exc).split())[:300]
                say(
                    f"internal error: {type(exc).__name__}{': ' + what if what else ''} "
                    "(run with SINGSCAN_DEBUG=1 for the traceback)"
                )
                code = INTERNAL_ERROR
        # Typer returns 130 for a KeyboardInterrupt raised anywhere in a command,
        # silently; an interrupted sweep returns it after its partial report.
        if code == 130 or signals.received() is not None:
            say("interrupted")
            code = signals.exit_code()
        if stdout.failed:
            # What could not be written is dropped: the interpreter's last flush
            # would otherwise fail again on the way out.
            with contextlib.suppress(OSError, ValueError):
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, stdout.stream.fileno())
                os.close(devnull)
        sys.stdout = stdout.stream
    sys.exit(code)
