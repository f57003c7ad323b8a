"""What every command of the CLI shares: its two consoles, the robot and the
settings its options describe, and the one-line messages it prints."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from rich.console import Console

from singscan.cli.options import split_names
from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from singscan.classify.analysis import Settings
    from singscan.model.robot import Robot

out = Console()
err = Console(stderr=True)


@dataclass(frozen=True)
class RobotSource:
    """Where the robot comes from: ``ROBOT``, ``--xacro-arg``, ``--package-path``.

    Attributes:
        robot: the ROBOT argument (a file, ``-``, a spec or example-robot-data
            name), or None for the built-in planar 2R.
        xacro_args: ``NAME:=VALUE`` arguments of a .xacro ROBOT.
        package_paths: ``NAME=DIR`` locations of ROS packages.
    """

    robot: str | None = None
    xacro_args: list[str] | None = None
    package_paths: list[str] | None = None

    def load(self, chain: ChainOptions) -> Robot:
        """The robot of the options (:func:`singscan.load_robot`; ``--joints`` split),
        its notes kept for :func:`flush_notes`."""
        from singscan.model.loading import load_robot

        loaded = load_robot(
            self.robot,
            frame=chain.frame,
            limb=chain.limb,
            task=chain.task,
            joints=split_names(chain.joints) if chain.joints is not None else None,
            length_scale=chain.length_scale,
            with_torso=chain.with_torso,
            xacro_args=self.xacro_args,
            package_paths=self.package_paths,
        )
        tell(loaded)
        return loaded

    def limbs(self, chain: ChainOptions) -> list[Robot]:
        """:func:`singscan.model.loading.load_limbs` of the options (``--joints`` is
        one chain's: not given here), each limb's notes kept."""
        from singscan.model.loading import load_limbs

        found = load_limbs(
            self.robot,
            frame=chain.frame,
            limb=chain.limb,
            task=chain.task,
            length_scale=chain.length_scale,
            with_torso=chain.with_torso,
            xacro_args=self.xacro_args,
            package_paths=self.package_paths,
        )
        for r in found:
            tell(r, prefix=f"{r.frame}: " if len(found) > 1 else "")
        return found


@dataclass(frozen=True)
class ChainOptions:
    """Which chain of the robot, and its task: ``--frame``, ``--limb``,
    ``--with-torso``, ``--task``, ``--joints``, ``--length-scale`` (a command
    without one of them has its default here).

    Attributes:
        frame: end-effector frame; limb: a limb named after its end effector.
        task: the Jacobian rows; joints: the moving joints, as given (space- or
            comma-separated); length_scale: length per radian (robot's unit).
        with_torso: move the chain an arm shares with another limb too.
    """

    frame: str | None = None
    limb: str | None = None
    task: str | None = None
    joints: str | None = None
    length_scale: float | None = None
    with_torso: bool = False

    def without_joints(self) -> ChainOptions:
        """The same chain with its default moving joints (``--joints`` dropped)."""
        return replace(self, joints=None)

    def with_task(self, task: str) -> ChainOptions:
        """The same chain with the task rows ``task``."""
        return replace(self, task=task)


@dataclass(frozen=True)
class SettingsOptions:
    """``--tol``, ``--kappa``, ``--euler`` and ``--gimbal-tol`` as given."""

    tol: float
    kappa: float
    euler: str
    gimbal_tol: float

    def settings(self) -> Settings:
        """The per-configuration :class:`~singscan.Settings` (validated there)."""
        from singscan.classify.analysis import Settings

        return Settings(
            tol=self.tol, kappa=self.kappa, euler=self.euler, gimbal_tol=self.gimbal_tol
        )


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
