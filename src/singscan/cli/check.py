"""``singscan check``: one configuration (``--q``) or every pose of a file (``--q-file``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer
from rich.console import Console

import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import (
    ChainOptions,
    RobotSource,
    SettingsOptions,
    out,
    print_margin,
    say_search_cut,
    to_radians,
)
from singscan.cli.options import parse_fail_on, parse_q
from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

    from singscan.classify.analysis import Settings
    from singscan.clearance.poses import PoseResult
    from singscan.model.robot import Robot


@bundled
def check(
    source: RobotSource = opt.SOURCE,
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
    margin_deg: float | None = opt.number(
        None,
        "--margin-deg",
        help="Exit 1 unless every pose is certified to be this many degrees (Euclidean "
        "joint distance) away from every singular configuration.",
    ),
    deg: bool = opt.DegOpt,
    chain: ChainOptions = opt.CHAIN,
    tolerances: SettingsOptions = opt.SETTINGS,
    json: bool = opt.JsonOpt,
    explain: bool = typer.Option(
        False,
        "--explain",
        help="Also print the evidence behind the boundary/interior verdict: each tested "
        "direction, the displacements ε probed on both sides, the witness configuration "
        "of each reached side, the best residual of each side not reached.",
    ),
    fail_on: str | None = opt.FailOpt,
    plot_file: str | None = typer.Option(
        None,
        "--plot",
        help="Draw the posture at --q to FILE.png or FILE.svg: the arm as a 3-D stick "
        "figure, the lost task direction as an arrow, the self-motion faintly.",
    ),
) -> None:
    """Analyse one configuration: rank, classification (with its evidence), conditioning,
    gimbal lock, distance to the nearest singularity (certified radius and nearest found)."""
    from singscan._util.progress import activity
    from singscan.classify.analysis import analyze
    from singscan.clearance.distance import clearance
    from singscan.report import dumps, render_check

    settings = tolerances.settings()
    conditions = parse_fail_on(fail_on)
    margin = to_radians(margin_deg, "--margin-deg")
    if plot_file is not None:
        _check_plot_file(plot_file, q_file)
    if q is None and q_file is None:
        raise OptionError("check needs one of --q (one pose) or --q-file (many poses)")
    if q is not None and q_file is not None:
        raise OptionError("check takes --q (one pose) or --q-file (many poses), not both")
    if q_file is not None and explain:
        raise OptionError(
            "--explain shows the evidence for one pose: use it with --q, not --q-file"
        )
    r = source.load(chain)
    if q_file is not None:
        _check_poses(r, str(q_file), deg, settings, bool(nearest), json, conditions, margin)
        return
    assert q is not None
    err = Console(stderr=True)
    pose = parse_q(q, r, deg)
    # One counter from the start: on a long chain the analysis and the certified radius
    # take seconds before the search's first points are counted.
    with activity(err.is_terminal, "checking the pose", "search points", err) as tick:
        a = analyze(r, pose, settings)
        if plot_file is not None:
            from singscan.plot.posture import write_posture

            write_posture(r, a.q, plot_file)
        c = clearance(r, a.q, settings, search=nearest is not False, tick=tick)
    if c.cut:
        say_search_cut(c.budget, r.n)
    if json:
        print(dumps({**a.to_json(), "clearance": c.to_json(r)}))
    else:
        render_check(a, out, deg, explain)
        out.print(c.describe(r), markup=False, highlight=False)
        if margin is not None:
            print_margin(margin_deg, c.radius >= margin, r)
        if plot_file is not None:
            out.print(f"wrote {plot_file} (posture)", markup=False, highlight=False)
    if conditions & set(a.flags) or (margin is not None and c.radius < margin):
        raise typer.Exit(1)


def _check_plot_file(plot_file: str, q_file: str | None) -> None:
    """``--plot``: one posture (needs --q), a writable .png/.svg, matplotlib installed."""
    import singscan.plot.draw as plot
    from singscan._util.outputs import check_writable

    if q_file is not None:
        raise OptionError("--plot draws one posture: give --q, not --q-file")
    plot.require_matplotlib("check --plot")
    check_writable(plot_file, "plot", plot.FORMATS, ignore_case=True)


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
    """``check --q-file``: every pose of the file, one table or one JSON document,
    written pose by pose (memory does not grow with the file)."""
    import math
    import sys

    from singscan._util.progress import activity
    from singscan.clearance.poses import iter_poses, render_poses_stream, write_poses_json

    source, results = iter_poses(r, q_file, settings, nearest=nearest, deg=deg)
    err = Console(stderr=True)
    with activity(err.is_terminal, "checking poses", "poses", err) as tick:
        if tick is not None:
            results = _ticking(results, tick)
        if json:
            tally = write_poses_json(r, source, results, sys.stdout)
        else:
            tally = render_poses_stream(r, source, results, out, deg)
    kept = margin is None or tally.closest_radius >= margin
    if not json and margin is not None:
        print_margin(math.degrees(margin), kept, r)
    if conditions & set(tally.flags) or not kept:
        raise typer.Exit(1)


def _ticking(
    results: Iterator[PoseResult], tick: Callable[[int, int], None]
) -> Iterator[PoseResult]:
    for k, p in enumerate(results):
        tick(k + 1, 0)
        yield p
