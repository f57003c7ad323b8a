"""The run of one ``singscan`` command: every exit of the CLI, and every line it
prints about one (imported by :func:`singscan.cli.main` once the interrupt
handlers are installed)."""

from __future__ import annotations

import contextlib
import os
import sys
import traceback

import typer

import singscan._util.signals as signals
from singscan._util.outputs import GuardedStream
from singscan.cli import INTERNAL_ERROR
from singscan.cli.common import flush_notes, say
from singscan.cli.flags import error_message
from singscan.cli.options import (
    USAGE_ERROR,
    gather_multi_values,
    refuse_empty_values,
    refuse_repeated_options,
)
from singscan.exceptions import SingscanError


def _exit_code(exc: BaseException) -> int | None:
    """The exit code of a command that raised ``exc``; None for a bug.

    Prints the one line that explains the exit, if any.
    """
    if isinstance(exc, KeyboardInterrupt):
        return signals.exit_code()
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
    if isinstance(exc, typer.Abort):
        return signals.exit_code()
    return None


_command: list[str] = []


def run(argv: list[str] | None = None) -> int:
    """Run the command ``argv`` (default ``sys.argv[1:]``) to its exit code.

    Call it with the interrupt handlers installed (:func:`singscan.cli.main`
    does): an interrupt then ends the command with its exit code and the line
    ``interrupted``.  Once the output is written and the exit code decided,
    later interrupts are ignored (:func:`singscan._util.signals.settle`): a finished
    report keeps its real exit code.

    Returns:
        The exit code (see :func:`singscan.cli.main`).
    """
    stdout = GuardedStream(sys.stdout)
    sys.stdout = stdout
    code: int | None
    try:
        from singscan.cli.application import app

        given = list(sys.argv[1:] if argv is None else argv)
        refuse_empty_values(given)
        args = gather_multi_values(given)
        refuse_repeated_options(args)
        _command[:] = [a for a in args if not a.startswith("-")][:1]
        command = typer.main.get_command(app)
        # No arguments at all: the help, as `singscan --help` prints it, exit 0.
        result = command.main(args or ["--help"], prog_name="singscan", standalone_mode=False)
        code = result if isinstance(result, int) else 0
        stdout.flush()
        flush_notes()
        # The output is written and the code decided: a later interrupt changes nothing.
        signals.settle()
    except BaseException as exc:  # noqa: BLE001 (the one place every exit is decided)
        flush_notes(show=False)  # an error is the one line about it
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
        sys.stderr.write("interrupted\n")
        code = signals.exit_code()
    signals.settle()
    if stdout.failed:
        # What could not be written is dropped: the interpreter's last flush
        # would otherwise fail again on the way out.
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stdout.stream.fileno())
            os.close(devnull)
    sys.stdout = stdout.stream
    return code
