"""What every command of the CLI shares: its two consoles, the robot and the
settings its options describe, and the one-line messages it prints."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from rich.console import Console

from singscan.cli.options import split_names
from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from singscan.classify.analysis import Settings
    from singscan.model.robot import Robot

out = Console()
err = Console(stderr=True)


def robot_from_options(
    robot: str | None,
    frame: str | None,
    task: str | None,
    joints: str | None,
    length_scale: float | None,
    limb: str | None = None,
    with_torso: bool = False,
    xacro_args: list[str] | None = None,
    package_paths: list[str] | None = None,
) -> Robot:
    """The robot the options describe (:func:`singscan.load_robot`; ``--joints`` split)."""
    from singscan.model.loading import load_robot

    names = split_names(joints) if joints is not None else None
    loaded = load_robot(
        robot,
        frame=frame,
        limb=limb,
        task=task,
        joints=names,
        length_scale=length_scale,
        with_torso=with_torso,
        xacro_args=xacro_args,
        package_paths=package_paths,
    )
    tell(loaded)
    return loaded


def limbs_from_options(
    robot: str | None,
    frame: str | None,
    limb: str | None,
    task: str | None,
    length_scale: float | None,
    with_torso: bool = False,
    xacro_args: list[str] | None = None,
    package_paths: list[str] | None = None,
) -> list[Robot]:
    """:func:`singscan.model.loading.load_limbs` of the options, each limb's notes told."""
    from singscan.model.loading import load_limbs

    found = load_limbs(
        robot,
        frame=frame,
        limb=limb,
        task=task,
        length_scale=length_scale,
        with_torso=with_torso,
        xacro_args=xacro_args,
        package_paths=package_paths,
    )
    for r in found:
        tell(r, prefix=f"{r.frame}: " if len(found) > 1 else "")
    return found


#: Notes of the robots a command loaded, printed once it succeeded (an error is
#: then the only line on stderr).
_notes: list[str] = []


def tell(robot: Robot, prefix: str = "") -> None:
    """Keep the robot's notes (:func:`singscan.model.choices.robot_notes`) for
    :func:`flush_notes`, one ``note:`` line each."""
    from singscan.model.choices import robot_notes

    _notes.extend(f"note: {prefix}{note}" for note in robot_notes(robot))


def flush_notes(show: bool = True) -> None:
    """Print the kept notes on stderr (``show``), and forget them."""
    for line in _notes if show else []:
        say(line)
    _notes.clear()


def settings_from(tol: float, kappa: float, euler: str, gimbal_tol: float) -> Settings:
    """The per-configuration :class:`~singscan.Settings` of ``--tol``, ``--kappa``, ``--euler``
    and ``--gimbal-tol`` (validated there)."""
    from singscan.classify.analysis import Settings

    return Settings(tol=tol, kappa=kappa, euler=euler, gimbal_tol=gimbal_tol)


def say(line: str) -> None:
    """One line on stderr, as written (no markup, no wrapping)."""
    err.print(line, markup=False, highlight=False, soft_wrap=True)


def say_search_cut(budget: int | None, n: int, where: str = "") -> None:
    """The note that the nearest-singularity search ran out of its budget (``check``,
    ``path``): its result is the closest singular point reached, not the search's end."""
    say(
        f"note: the nearest-singularity search{where} was cut after its budget of {budget} "
        f"points (each {n + 1} Jacobians; the budget shrinks with the chain's "
        f"{n} joints): the nearest found is the closest reached, not the end of the "
        "search"
    )


def to_radians(value: float | None, what: str) -> float | None:
    """A positive number of degrees as radians, or ``None``."""
    if value is None:
        return None
    if not math.isfinite(value) or value <= 0:
        raise OptionError(f"{what} must be a positive number of degrees, got {value:g}")
    return math.radians(value)


def print_margin(margin_deg: float | None, kept: bool, robot: Robot | None = None) -> None:
    """The verdict of ``--margin-deg`` on one pose or path: certified or not.

    With a prismatic joint the radius is a distance in unit-free joint coordinates
    (rad, prismatic joints in units of the length scale), not an angle: say so.
    """
    what = f"margin {margin_deg:g}°"
    if robot is not None and bool(robot.prismatic.any()) and margin_deg is not None:
        what = (
            f"margin {math.radians(margin_deg):.3g} (--margin-deg {margin_deg:g} as a unit-free "
            f"joint distance: rad, prismatic joints in units of {robot.length_scale:.3g})"
        )
    out.print(
        f"{what}: " + ("certified" if kept else "NOT CERTIFIED"),
        style="green" if kept else "bold red",
        highlight=False,
    )
