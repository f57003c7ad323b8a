"""The CLI's option layer: the parameter -> flag table matches the real flags."""

from __future__ import annotations

import typer

from singscan.cli import app
from singscan.cli.flags import COMMAND_FLAGS, FLAGS, error_message
from singscan.exceptions import OptionError
from singscan.sweep.result import SweepSettings


def all_flags() -> set[str]:
    group = typer.main.get_command(app)
    names: set[str] = set()
    for command in group.commands.values():  # type: ignore[attr-defined]
        for param in command.params:
            names.update(getattr(param, "opts", []))
    return names


def test_every_flag_in_the_table_is_an_option_of_some_command():
    flags = set(FLAGS.values()) | {f for m in COMMAND_FLAGS.values() for f in m.values()}
    assert flags <= all_flags(), flags - all_flags()


def test_library_errors_name_the_parameter_and_the_cli_the_flag():
    try:
        SweepSettings(band=2.0)
    except OptionError as exc:
        assert str(exc) == "band must be in (0, 1), got 2.0"
        assert error_message(exc, "sweep") == "--band must be in (0, 1), got 2.0"
    else:
        raise AssertionError("band=2 was accepted")


def test_command_specific_spelling():
    exc = OptionError("{path}: file not found: x.npz", parameter="path")
    assert error_message(exc, "plot") == "--from: file not found: x.npz"
    assert error_message(exc, "sweep") == "path: file not found: x.npz"
