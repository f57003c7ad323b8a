"""``singscan path``: a joint trajectory, its waypoints and the segments between them."""

from __future__ import annotations

import sys

import typer

from .. import signals
from ..exceptions import OptionError
from ..options import parse_fail_on, strict_float
from . import declarations as opt
from .common import out, print_margin, robot_from_options, settings_from, to_radians


def path_command(
    first: str | None = opt.PathRobotArg,
    second: str | None = opt.TrajectoryArg,
    step: float = opt.StepOpt,
    margin: float | None = opt.MarginOpt,
    margin_deg: float | None = typer.Option(
        None,
        "--margin-deg",
        help="Exit 1 unless the whole path is certified to stay this many degrees "
        "(Euclidean joint distance) away from every singular configuration.",
        parser=strict_float,
        metavar=opt.FLOAT,
    ),
    deg: bool = opt.PathDegOpt,
    waypoints: bool = opt.WaypointsOpt,
    frame: str | None = opt.FrameOpt,
    limb: str | None = opt.LimbOpt,
    task: str | None = opt.TaskOpt,
    joints: str | None = opt.JointsOpt,
    length_scale: float | None = opt.ScaleOpt,
    tol: float = opt.TolOpt,
    kappa: float = opt.KappaOpt,
    euler: str = opt.EulerOpt,
    gimbal_tol: float = opt.GimbalOpt,
    json: bool = opt.JsonOpt,
    fail_on: str | None = opt.FailOpt,
) -> None:
    """Check a joint trajectory: waypoints and the straight segments between them.

    Usage: singscan path [ROBOT] TRAJECTORY.  Exit 1 when a --fail-on condition is met
    anywhere on the path, or σ_min/σ_max drops below --margin.
    """
    from ..path import check_path, validate_margin, validate_step
    from ..report import render_path, write_path_json
    from ..trajectory import open_trajectory

    if first is None:
        raise OptionError("path needs a TRAJECTORY file: singscan path [ROBOT] TRAJECTORY")
    robot, trajectory = (None, first) if second is None else (first, second)
    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    validate_step(step)
    validate_margin(margin)
    r = robot_from_options(robot, frame, task, joints, length_scale, limb)
    clearance_margin = to_radians(margin_deg, "--margin-deg")
    # A CSV file is read block by block as it is checked; Ctrl-C / SIGTERM gives
    # the result of the path checked so far, marked interrupted.
    traj = open_trajectory(trajectory, r, deg)
    res = check_path(
        r, traj, settings, step, margin, clearance=True, clearance_margin=clearance_margin
    )
    gap = res.clearance
    if json:
        write_path_json(res, sys.stdout, waypoints)
    else:
        render_path(res, out, deg, waypoints)
        if gap is not None and gap.margin is not None:
            print_margin(margin_deg, not gap.below_margin, r)
    if res.interrupted:  # after its report
        raise typer.Exit(signals.exit_code())
    if conditions & set(res.flags) or res.below_margin or (gap is not None and gap.below_margin):
        raise typer.Exit(1)
