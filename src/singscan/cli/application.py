"""The Typer application: the root options (``--version``) and every command,
registered in the order ``singscan --help`` lists them."""

from __future__ import annotations

import typer

from singscan.cli.aspects import aspects_command
from singscan.cli.check import check
from singscan.cli.info import info, robots, schema_command
from singscan.cli.path import path_command
from singscan.cli.plot import plot_command, report_command
from singscan.cli.servo import servo_thresholds_command
from singscan.cli.sweep import merge_command, sweep
from singscan.version import __version__

app = typer.Typer(
    add_completion=True,  # --install-completion, --show-completion: no start-up cost (docs)
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Find and classify the singularities of robot manipulators.",
)


def _version(value: bool) -> None:
    if value:
        print(f"singscan {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version."
    ),
) -> None:
    """Find and classify the singularities of robot manipulators.

    Exit codes: 0 ran, 1 a --fail-on condition was met, 2 bad input or an output that
    cannot be written, 3 internal error (SINGSCAN_DEBUG=1 shows the traceback), 130
    interrupted (Ctrl-C), 143 terminated (SIGTERM; a sweep still reports what it covered).
    """


app.command()(check)
app.command()(sweep)
app.command("plot")(plot_command)
app.command()(info)
app.command()(robots)
app.command("path")(path_command)
app.command("merge")(merge_command)
app.command("schema")(schema_command)
app.command("servo-thresholds")(servo_thresholds_command)
app.command("report")(report_command)
app.command("aspects")(aspects_command)
