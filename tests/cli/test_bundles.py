"""Option bundles (singscan.cli.bundles): a group of options declared once, unfolded
into each command's signature where the command places it, received as one value."""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import pytest
import typer

from singscan.cli import app
from singscan.cli.bundles import Bundle, Field, bundled


@dataclass(frozen=True)
class _Pair:
    left: str | None
    right_value: int


PAIR = Bundle(
    _Pair,
    (
        Field("left", str | None, typer.Option(None, "--left")),
        Field("right", int, typer.Option(0, "--right"), "right_value"),
    ),
)


def test_a_bundle_unfolds_in_place_and_arrives_as_one_value():
    seen = []

    def command(first: int = typer.Option(1, "--first"), pair: _Pair = PAIR, last: bool = False):
        seen.append((first, pair, last))

    unfolded = bundled(command)
    assert list(inspect.signature(unfolded).parameters) == ["first", "left", "right", "last"]
    unfolded(first=2, left="a", right=3, last=True)
    assert seen == [(2, _Pair("a", 3), True)]


def test_two_options_of_one_name_are_refused():
    def command(left: str = "", pair: _Pair = PAIR):
        pass

    with pytest.raises(TypeError, match="repeats an option name"):
        bundled(command)


#: The options of three commands in the order their --help listed them before the
#: bundles (written out by hand from that help).
BEFORE = {
    "check": "--xacro-arg --package-path --q --q-file --nearest --margin-deg --deg --frame "
    "--limb --with-torso --task --joints --length-scale --tol --kappa --euler --gimbal-tol "
    "--json --explain --fail-on --plot",
    "plot": "--xacro-arg --package-path --joints --q --grid --samples --metric --kind "
    "--projection --deg --out --size --dpi --from --frame --limb --task --length-scale --tol "
    "--kappa --euler --gimbal-tol",
    "servo-thresholds": "--xacro-arg --package-path --frame --limb --joints --stop-deg "
    "--slow-deg --quantile --starts --samples --seed --plot --format --json",
}


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_the_commands_list_their_options_where_they_did(name):
    command = typer.main.get_command(app).commands[name]  # type: ignore[attr-defined]
    options = [p.opts[0] for p in command.params if p.param_type_name == "option"]
    assert options == BEFORE[name].split()
