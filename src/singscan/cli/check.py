"""``singscan check``: one configuration (``--q``) or every pose of a file (``--q-file``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer

from ..exceptions import OptionError
from ..options import parse_fail_on, parse_q, strict_float
from . import declarations as opt
from .common import out, print_margin, robot_from_options, settings_from, to_radians

if TYPE_CHECKING:
    from ..analysis import Settings
    from ..robot import Robot


def check(
    robot: str | None = opt.RobotArg,
    q: str | None = typer.Option(
        None,
        "--q",
        help="One value per moving joint, space- or "
        "comma-separated; negative values are fine: --q -1.57 0.3",
    ),
    q_file: str | None = typer.Option(
        None,
        "--q-file",
        help="Check every pose of FILE (.csv, .json, .yaml: the trajectory formats of "
        "`singscan path`) in one run; --fail-on trips when any pose meets it.",
    ),
    nearest: bool | None = typer.Option(
        None,
        "--nearest/--no-nearest",
        help="Search for the nearest singular configuration (default: on for --q, "
        "off for --q-file; the certified radius is always given).",
    ),
    margin_deg: float | None = typer.Option(
        None,
        "--margin-deg",
        help="Exit 1 unless every pose is certified to be this many degrees (Euclidean "
        "joint distance) away from every singular configuration.",
        parser=strict_float,
        metavar=opt.FLOAT,
    ),
    deg: bool = opt.DegOpt,
    frame: str | None = opt.FrameOpt,
    limb: str | None = opt.LimbOpt,
    with_torso: bool = opt.WithTorsoOpt,
    task: str | None = opt.TaskOpt,
    joints: str | None = opt.JointsOpt,
    length_scale: float | None = opt.ScaleOpt,
    tol: float = opt.TolOpt,
    kappa: float = opt.KappaOpt,
    euler: str = opt.EulerOpt,
    gimbal_tol: float = opt.GimbalOpt,
    json: bool = opt.JsonOpt,
    explain: bool = typer.Option(
        False,
        "--explain",
        help="Also print the evidence behind the boundary/interior verdict: each tested "
        "direction, the displacements ε probed on both sides, the witness configuration "
        "of each reached side, the best residual of each side not reached.",
    ),
    fail_on: str | None = opt.FailOpt,
) -> None:
    """Analyse one configuration: rank, classification (with its evidence), conditioning,
    gimbal lock, distance to the nearest singularity (certified radius and nearest found)."""
    from ..analysis import analyze
    from ..distance import clearance
    from ..report import dumps, render_check

    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    margin = to_radians(margin_deg, "--margin-deg")
    if q is None or q_file is not None:
        if (q is None) == (q_file is None):
            raise OptionError("check needs one of --q (one pose) or --q-file (many poses)")
        r = robot_from_options(robot, frame, task, joints, length_scale, limb, with_torso)
        _check_poses(r, str(q_file), deg, settings, bool(nearest), json, conditions, margin)
        return
    r = robot_from_options(robot, frame, task, joints, length_scale, limb, with_torso)
    a = analyze(r, parse_q(q, r, deg), settings)
    c = clearance(r, a.q, settings, search=nearest is not False)
    if json:
        print(dumps({**a.to_json(), "clearance": c.to_json(r)}))
    else:
        render_check(a, out, deg, explain)
        out.print(c.describe(r), markup=False, highlight=False)
        if margin is not None:
            print_margin(margin_deg, c.radius >= margin)
    if conditions & set(a.flags) or (margin is not None and c.radius < margin):
        raise typer.Exit(1)


def _check_poses(
    r: Robot,
    q_file: str,
    deg: bool,
    settings: Settings,
    nearest: bool,
    json: bool,
    conditions: set[str],
    margin: float | None = None,
) -> None:
    """``check --q-file``: every pose of the file, one table or one JSON document."""
    import math

    from ..poses import check_poses, render_poses
    from ..report import dumps

    res = check_poses(r, q_file, settings, nearest=nearest, deg=deg)
    kept = margin is None or res.closest().clearance.radius >= margin
    if json:
        print(dumps(res.to_json()))
    else:
        render_poses(res, out, deg)
        if margin is not None:
            print_margin(math.degrees(margin), kept)
    if conditions & set(res.flags) or not kept:
        raise typer.Exit(1)
