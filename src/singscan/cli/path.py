"""``singscan path``: a joint trajectory, its waypoints and the segments between them."""

from __future__ import annotations

import sys
from dataclasses import replace
from typing import TYPE_CHECKING

import typer

import singscan._util.signals as signals
import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import (
    ChainOptions,
    RobotSource,
    SettingsOptions,
    err,
    out,
    print_margin,
    say_search_cut,
    to_radians,
)
from singscan.cli.options import parse_fail_on
from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from singscan.classify.analysis import Settings
    from singscan.model.robot import Robot


#: TRAJECTORY, or several (files, directories, glob patterns) after ROBOT.
TrajectoriesArg = typer.Argument(
    None,
    metavar="TRAJECTORY...",
    show_default=False,
    help=opt.TrajectoryArg.help
    + " Several trajectories (after ROBOT), a directory of them or a quoted glob "
    "pattern are checked in one command (--workers shares them among processes): a "
    "table (or singscan.paths/1 JSON) with one row each and the totals.",
)


@bundled
def path_command(
    first: str | None = opt.PathRobotArg,
    rest: list[str] | None = TrajectoriesArg,
    files: RobotSource = opt.source(robot=None),
    step: float = opt.StepOpt,
    margin: float | None = opt.MarginOpt,
    margin_deg: float | None = opt.number(
        None,
        "--margin-deg",
        help="Exit 1 unless the whole path is certified to stay this many degrees "
        "(Euclidean joint distance) away from every singular configuration.",
    ),
    deg: bool = opt.PathDegOpt,
    waypoints: bool = opt.WaypointsOpt,
    chain: ChainOptions = opt.chain(torso=False),
    tolerances: SettingsOptions = opt.SETTINGS,
    json: bool = opt.JsonOpt,
    fail_on: str | None = opt.FailOpt,
    workers: str = typer.Option(
        "1",
        "--workers",
        help="Processes that share several trajectories (runs of 25 files each): a "
        "positive integer, or auto (one per core). The results are those of one process.",
    ),
) -> None:
    """Check a joint trajectory: waypoints and the straight segments between them.

    Usage: singscan path [ROBOT] TRAJECTORY, or singscan path ROBOT TRAJECTORY...
    (files, directories, glob patterns).  Exit 1 when a --fail-on condition is met
    anywhere on a path, or σ_min/σ_max drops below --margin; with several
    trajectories, exit 2 when one could not be read (the others are checked).
    """
    from singscan._util.progress import busy
    from singscan.engines.workers import resolve_workers
    from singscan.path.check import check_path, validate_margin, validate_step
    from singscan.report import render_path, write_path_json
    from singscan.trajectory.waypoints import open_trajectory

    n_workers = resolve_workers(workers)  # a bad value is refused before anything is loaded
    if first is None:
        raise OptionError("path needs a TRAJECTORY file: singscan path [ROBOT] TRAJECTORY")
    robot, sources = (None, [first]) if not rest else (first, list(rest))
    settings = tolerances.settings()
    conditions = parse_fail_on(fail_on)
    validate_step(step)
    validate_margin(margin)
    r = replace(files, robot=robot).load(chain)
    clearance_margin = to_radians(margin_deg, "--margin-deg")
    if len(sources) > 1 or _is_many(sources[0]):
        if waypoints:
            raise OptionError(
                "--waypoints lists the waypoints of one trajectory: give a single TRAJECTORY"
            )
        _many(
            r, sources, settings, step, margin, clearance_margin, deg, conditions, json, n_workers
        )
        return
    trajectory = sources[0]
    # A CSV file is read block by block as it is checked; Ctrl-C / SIGTERM gives
    # the result of the path checked so far, marked interrupted.
    traj = open_trajectory(trajectory, r, deg)
    with busy(err.is_terminal, "checking the path", err):
        res = check_path(
            r, traj, settings, step, margin, clearance=True, clearance_margin=clearance_margin
        )
    gap = res.clearance
    if gap is not None and gap.cut:
        say_search_cut(gap.budget, r.n, " from the path's lowest point")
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


def _is_many(source: str) -> bool:
    """A directory or a glob pattern (that is not a file's own name)."""
    from pathlib import Path

    p = Path(source)
    return p.is_dir() or (not p.exists() and any(c in source for c in "*?["))


def _many(
    r: Robot,
    sources: list[str],
    settings: Settings,
    step: float,
    margin: float | None,
    clearance_margin: float | None,
    deg: bool,
    conditions: set[str],
    json: bool,
    workers: int = 1,
) -> None:
    """Several trajectories in one command: a row each and the totals."""
    from singscan._util.progress import busy
    from singscan.path.many import check_paths, expand_sources
    from singscan.report.paths import render_paths, write_paths_json

    files = expand_sources(sources)
    with busy(err.is_terminal, f"checking {len(files)} paths", err):
        many = check_paths(
            r, files, settings, step, margin, clearance_margin, deg, conditions, workers
        )
    if json:
        write_paths_json(many, sys.stdout)
    else:
        render_paths(many, out)
    for o in many.outcomes:
        if o.error is not None:
            print(f"error: {o.error}", file=sys.stderr)
    if many.interrupted:
        raise typer.Exit(signals.exit_code())
    if many.count("error"):
        raise typer.Exit(2)
    if many.count("failed"):
        raise typer.Exit(1)
