"""Command-line interface: a thin layer over the Python API.

Each command parses its options, calls the library (the documentation's
"Python API example", docs/examples/python-api.md, does the same work from
Python) and prints the result.  Library errors name the Python parameter at
fault (``band must be in (0, 1)``); the CLI alone spells parameters as flags (``--band``), through
:data:`singscan.cli.flags.FLAGS`.

One module per group of commands (:mod:`singscan.cli.check`,
:mod:`singscan.cli.sweep`, …), the options they share in
:mod:`singscan.cli.declarations` (groups of them as the bundles of
:mod:`singscan.cli.bundles`), the application in :mod:`singscan.cli.application`;
here the entry point.

Exit codes: see :func:`main` (and the table in docs/reference/cli.md).
"""

import sys

# `app` (singscan.cli.application.app) is imported on first use, see
# __getattr__: the entry point installs its interrupt handlers before Typer.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from singscan.cli.application import app  # noqa: F401

__all__ = ["INTERNAL_ERROR", "main"]

#: Exit code of an internal error (a bug), apart from bad input (2) and --fail-on (1).
INTERNAL_ERROR = 3


def main(argv: list[str] | None = None) -> None:
    """Entry point: run one command and exit with its code.

    Exit codes: 0 ran; 1 a ``--fail-on`` condition was met; 2 bad input or an
    output that could not be written (one ``error:`` line on stderr); 3 an
    internal error (a bug: one ``internal error:`` line, the traceback with
    ``SINGSCAN_DEBUG=1``); 130 interrupted by SIGINT, 143 by SIGTERM (one
    line ``interrupted``, after what an interrupted sweep covered).

    The interrupt handlers come first, before Typer or any command's module is
    imported, so a Ctrl-C during start-up is an interrupt like any other.
    """
    _one_blas_thread()
    try:
        import singscan._util.signals as signals

        with signals.handling_interrupts():
            from singscan.cli.entry import run

            code = run(argv)  # settles: later interrupts are ignored
    except KeyboardInterrupt as exc:
        # Only while the handlers were being installed or the entry imported.
        sys.stderr.write("interrupted\n")
        code = 128 + getattr(exc, "signum", 2)  # 2: SIGINT, the default handler's
    if argv is None:
        # The process's own entry point: an interrupt during the interpreter's
        # shutdown must not replace the decided code (nor kill it silently).
        import singscan._util.signals as signals

        signals.ignore_until_exit()
    sys.exit(code)


def _one_blas_thread() -> None:
    """One BLAS thread for the command, unless the user chose otherwise.

    singscan's linear algebra is on stacks of small matrices (6 × 7 Jacobians,
    their SVDs), which BLAS threads do not speed up; starting OpenBLAS's threads
    costs ~75 ms of CPU with numpy's import (on 2 cores), and with ``--workers``
    every worker's threads would compete for the same cores.  Effective only
    before numpy is imported, which the entry point guarantees.
    """
    import os

    if "numpy" not in sys.modules:
        for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")


def __getattr__(name: str) -> object:
    """``app``, the Typer application, imported on first use."""
    if name == "app":
        from singscan.cli.application import app

        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
