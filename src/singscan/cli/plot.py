"""``singscan plot`` (singularity maps) and ``singscan report`` (the HTML report)."""

from __future__ import annotations

import sys

import typer

from .. import signals
from ..exceptions import OptionError
from ..options import parse_count, parse_grid, parse_q, split_names
from . import declarations as opt
from .common import robot_from_options, settings_from


def plot_command(
    robot: str | None = opt.RobotArg,
    joints: str | None = opt.PlotJointsOpt,
    q: str | None = opt.HeldQOpt,
    grid: str | None = opt.PlotGridOpt,
    samples: str | None = opt.PlotSamplesOpt,
    metric: str = opt.MetricOpt,
    kind: str | None = opt.KindOpt,
    projection: str | None = opt.ProjectionOpt,
    deg: bool = opt.PlotDegOpt,
    out_file: str | None = opt.PlotOutOpt,
    size: str | None = opt.SizeOpt,
    dpi: float = opt.DpiOpt,
    from_file: str | None = opt.FromOpt,
    frame: str | None = opt.FrameOpt,
    limb: str | None = opt.LimbOpt,
    task: str | None = opt.TaskOpt,
    length_scale: float | None = opt.ScaleOpt,
    tol: float = opt.TolOpt,
    kappa: float = opt.KappaOpt,
    euler: str = opt.EulerOpt,
    gimbal_tol: float = opt.GimbalOpt,
) -> None:
    """Draw singularity maps (PNG or SVG): joint plane and workspace, from a sweep."""
    from .. import plot

    plot.require_matplotlib("singscan plot")
    plot.validate_options(out_file, metric, kind, projection, dpi)
    pixels = plot.parse_size(size) if size is not None else None
    if from_file is not None:
        given = [
            name
            for name, value in (
                ("ROBOT", robot),
                ("--joints", joints),
                ("--q", q),
                ("--grid", grid),
                ("--samples", samples),
                ("--frame", frame),
                ("--limb", limb),
                ("--task", task),
                ("--length-scale", length_scale),
            )
            if value is not None
        ]
        if given:
            raise OptionError(
                f"--from draws a saved sweep, and {', '.join(given)} would "
                "choose a new one: give one or the other"
            )
        data = plot.load_arrays(from_file)
        partial = False
    else:
        from ..engines import run_sweep
        from ..sweep import SweepSettings

        settings = settings_from(tol, kappa, euler, gimbal_tol)
        r = robot_from_options(robot, frame, task, None, length_scale, limb)
        plan = plot.plan_maps(
            r,
            split_names(joints) if joints is not None else None,
            parse_q(q, r, deg) if q is not None else None,
            grid=parse_grid(grid),
            samples=parse_count(samples, "--samples") if samples is not None else None,
            kind=kind,
        )
        res = run_sweep(r, plan, settings, SweepSettings(keep_samples=True))
        if res.per_sample is None:  # interrupted before any chunk was done
            raise typer.Exit(signals.exit_code())
        data = plot.sweep_arrays(res)
        partial = res.partial
    target = out_file or plot.default_path(data)
    fig = plot.plot_maps(
        data, target, kind=kind, metric=metric, projection=projection, deg=deg, size=pixels, dpi=dpi
    )
    print(f"wrote {target} ({plot.describe(fig)})")
    if partial:
        raise typer.Exit(signals.exit_code())


def report_command(
    robot: str | None = opt.RobotArg,
    out_file: str = typer.Option(..., "--out", help="The report: FILE.html (self-contained)."),
    samples: str | None = typer.Option(
        None, "--samples", help="Sweep samples (default as `singscan sweep`)."
    ),
    seed: int = typer.Option(0, "--seed", help="Same seed, same report (but its date)."),
    frame: str | None = opt.FrameOpt,
    limb: str | None = opt.LimbOpt,
    task: str | None = opt.TaskOpt,
    joints: str | None = opt.JointsOpt,
    length_scale: float | None = opt.ScaleOpt,
    tol: float = opt.TolOpt,
    kappa: float = opt.KappaOpt,
    euler: str = opt.EulerOpt,
    gimbal_tol: float = opt.GimbalOpt,
) -> None:
    """Write a self-contained HTML singularity report (families, pictures, statistics)."""
    from .. import plot
    from ..html_report import build_report
    from ..outputs import atomic_path, check_writable, write_failed

    target = check_writable(out_file, "out", (".html", ".htm"), ignore_case=True)
    plot.require_matplotlib("singscan report (its pictures)")
    settings = settings_from(tol, kappa, euler, gimbal_tol)
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    r = robot_from_options(robot, frame, task, joints, length_scale, limb)
    rep = build_report(r, settings, n_samples, seed, "singscan " + " ".join(sys.argv[1:]))
    try:
        with atomic_path(target) as tmp:
            tmp.write_text(rep.html, encoding="utf-8")
    except OSError as exc:
        raise write_failed(target, exc) from None
    print(f"wrote {out_file} ({rep.families} families, {rep.samples:,} samples)")
    if rep.partial:
        raise typer.Exit(signals.exit_code())
