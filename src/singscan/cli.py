"""Command-line interface: a thin layer over the Python API.

Each command parses its options, calls the library (see the README's
"Python API" for the same work from Python) and prints the result.  Library
errors name the Python parameter at fault (``band must be in (0, 1)``); the
CLI alone spells parameters as flags (``--band``), through
:data:`singscan.options.FLAGS`.

Exit codes: see :func:`main` (and the README's table).
"""

from __future__ import annotations

import contextlib
import json as json_module
import os
import sys
import traceback
from typing import TYPE_CHECKING

import typer
from rich.console import Console

from . import __version__, signals
from . import options as opt
from .analysis import Settings, analyze, generic_rank
from .exceptions import OptionError, SingscanError
from .loading import available_robots, load_limbs, load_robot
from .options import (
    USAGE_ERROR,
    JsonOpt,
    error_message,
    gather_multi_values,
    parse_count,
    parse_fail_on,
    parse_grid,
    parse_q,
    refuse_repeated_options,
    split_names,
)
from .outputs import GuardedStream, atomic_path, check_writable, write_failed
from .progress import progress_bar
from .robot import Robot
from .shards import parse_shard
from .sweep import SweepSettings

if TYPE_CHECKING:
    from .multilimb import LimbSweeps

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Find and classify the singularities of robot manipulators.",
)
out = Console()
err = Console(stderr=True)
#: Exit code of an internal error (a bug), apart from bad input (2) and --fail-on (1).
INTERNAL_ERROR = 3


def robot_from_options(
    robot: str | None,
    frame: str | None,
    task: str | None,
    joints: str | None,
    length_scale: float | None,
    limb: str | None = None,
) -> Robot:
    """The robot the options describe (:func:`singscan.load_robot`; ``--joints`` split)."""
    names = split_names(joints) if joints is not None else None
    return load_robot(
        robot, frame=frame, limb=limb, task=task, joints=names, length_scale=length_scale
    )


def settings_from(tol: float, kappa: float, euler: str, gimbal_tol: float) -> Settings:
    """The per-configuration :class:`~singscan.Settings` of ``--tol``, ``--kappa``, ``--euler``
    and ``--gimbal-tol`` (validated there)."""
    return Settings(tol=tol, kappa=kappa, euler=euler, gimbal_tol=gimbal_tol)


@app.command()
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
    ),
    deg: bool = opt.DegOpt,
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
    from .distance import clearance
    from .report import dumps, render_check

    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    margin = _radians(margin_deg, "--margin-deg")
    if q is None or q_file is not None:
        if (q is None) == (q_file is None):
            raise OptionError("check needs one of --q (one pose) or --q-file (many poses)")
        r = robot_from_options(robot, frame, task, joints, length_scale, limb)
        _check_poses(r, str(q_file), deg, settings, bool(nearest), json, conditions, margin)
        return
    r = robot_from_options(robot, frame, task, joints, length_scale, limb)
    a = analyze(r, parse_q(q, r, deg), settings)
    c = clearance(r, a.q, settings, search=nearest is not False)
    if json:
        print(dumps({**a.to_json(), "clearance": c.to_json(r)}))
    else:
        render_check(a, out, deg, explain)
        out.print(c.describe(r), markup=False, highlight=False)
        if margin is not None:
            _print_margin(margin_deg, c.radius >= margin)
    if conditions & set(a.flags) or (margin is not None and c.radius < margin):
        raise typer.Exit(1)


@app.command()
def sweep(
    robot: str | None = opt.RobotArg,
    method: str | None = opt.MethodOpt,
    samples: str | None = opt.SweepSamplesOpt,
    grid: str | None = opt.SweepGridOpt,
    seed: int = opt.SeedOpt,
    band: float = opt.BandOpt,
    structure: bool = opt.StructureOpt,
    workers: str = opt.WorkersOpt,
    q: str | None = opt.HeldQOpt,
    deg: bool = opt.DegOpt,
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
    out_file: str | None = opt.SweepOutOpt,
    plot_file: str | None = opt.PlotFileOpt,
    quiet: bool = opt.QuietOpt,
    fail_on: str | None = opt.FailOpt,
    scheduler: str | None = opt.SchedulerOpt,
    shard: str | None = opt.ShardOpt,
    checkpoint: str | None = opt.CheckpointOpt,
) -> None:
    """Cover joint space; find, describe and classify every singular family.

    Without --frame or --limb, a robot with several limbs (legs, arms) has each limb
    swept in turn: one report section (one JSON entry) per limb.
    """
    from .report import dumps, render_sweep, write_samples
    from .samples_file import SampleWriter
    from .sampling import make_plan
    from .sweep import resolve_workers, run_sweep

    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    counts = parse_grid(grid)
    n_workers = resolve_workers(workers)
    part_of = parse_shard(shard) if shard is not None else None
    if part_of is not None and plot_file is not None:
        raise OptionError("--shard writes a partial result: --plot needs the whole sweep")
    if out_file is not None:
        check_writable(out_file, "out", (".json",) if part_of else (".npz", ".csv"))
    if plot_file is not None:
        from . import plot

        plot.require_matplotlib()
        check_writable(plot_file, "plot", plot.FORMATS, ignore_case=True)
    engine_run = bool(scheduler) or part_of is not None or checkpoint is not None
    # A local --out streams the samples to disk as chunks finish; only --plot
    # (or an engine run's --out) keeps them in memory.
    sink = SampleWriter(out_file) if out_file is not None and not engine_run else None
    sweep_settings = SweepSettings(
        band=band,
        keep_samples=part_of is None
        and (plot_file is not None or (out_file is not None and engine_run)),
        structure=structure,
    )
    limbs: list[Robot] = []
    one_chain = (joints, q, out_file, plot_file, scheduler, shard, checkpoint)
    if all(v is None for v in one_chain):
        # Options about one chain's joints, samples or engine need one limb; the rest fit all.
        limbs = load_limbs(robot, frame=frame, limb=limb, task=task, length_scale=length_scale)
        if len(limbs) > 1:
            coverage = dict(method=method, samples=n_samples, grid=counts, seed=seed)
            res_limbs = _sweep_each_limb(
                limbs, coverage, settings, sweep_settings, n_workers, quiet
            )
            return _finish_limbs(res_limbs, json, deg, conditions)
    r = limbs[0] if limbs else robot_from_options(robot, frame, task, joints, length_scale, limb)
    if q is not None:
        held = robot_from_options(robot, frame, task, None, length_scale, limb)
        r = r.holding(dict(zip(held.joints, parse_q(q, held, deg))))
    plan = make_plan(r.limits, method, n_samples, counts, seed)
    if n_samples is not None and plan.total != n_samples:
        _say(
            f"note: --samples {n_samples} on a grid of {len(plan.grid)} joints is "
            f"{'×'.join(map(str, plan.grid))} = {plan.total} points "
            "(use --method sobol or random for exactly that many)"
        )
    n_workers = resolve_workers(workers, plan.total, settings.backend)  # auto: by sweep size
    show = not quiet and err.is_terminal and plan.chunks > 1
    with progress_bar(show, plan.chunk, err) as progress:
        if engine_run:
            from .engines import open_engine, sweep_on
            from .shards import sweep_shard

            engine = open_engine(scheduler, n_workers)
            try:
                if part_of is not None:
                    part = sweep_shard(
                        engine, r, plan, part_of, settings, sweep_settings, checkpoint, progress
                    )
                else:
                    res = sweep_on(engine, r, plan, settings, sweep_settings, checkpoint, progress)
            finally:
                engine.close()
        else:
            res = run_sweep(
                r, plan, settings, sweep_settings, n_workers, progress=progress, sink=sink
            )
    if part_of is not None:
        text = json_module.dumps(part, allow_nan=False)
        if out_file is not None:
            with atomic_path(out_file) as tmp:
                tmp.write_text(text + "\n")
        else:
            print(text)
        if part["partial"]:
            raise typer.Exit(signals.exit_code())
        return
    # The report first: a file that fails to be written at the end (a full
    # disk) must not take the finished sweep with it.
    if json:
        print(dumps(res.to_json()))
    else:
        render_sweep(res, out, deg)
    sys.stdout.flush()
    if out_file is not None:
        # The streamed file is assembled under a temporary name and renamed.
        try:
            write_samples(res, out_file)
        except OSError as exc:
            raise write_failed(out_file, exc) from None
    if plot_file is not None and res.per_sample is not None:
        plot.plot_maps(plot.sweep_arrays(res), plot_file, deg=deg)
    if conditions & res.flags():
        raise typer.Exit(1)
    if res.partial:
        raise typer.Exit(signals.exit_code())


def _sweep_each_limb(
    limbs: list[Robot],
    coverage: dict,
    settings: Settings,
    sweep_settings: SweepSettings,
    workers: int,
    quiet: bool,
) -> LimbSweeps:
    """:func:`singscan.multilimb.sweep_limbs`, with the progress bar of each limb."""
    from .multilimb import sweep_limbs

    # 16384: the samples per chunk of make_plan, for the rate the bar shows.
    with progress_bar(not quiet and err.is_terminal, 16_384, err) as progress:
        return sweep_limbs(
            limbs,
            **coverage,
            settings=settings,
            sweep=sweep_settings,
            workers=workers,
            progress=None
            if progress is None
            else (lambda limb, done, total: progress(done, total)),
        )


def _finish_limbs(res: LimbSweeps, json: bool, deg: bool, conditions: set[str]) -> None:
    from .limb_report import render_limb_sweeps
    from .report import dumps

    if json:
        print(dumps(res.to_json()))
    else:
        render_limb_sweeps(res, out, deg)
    if conditions & res.flags():
        raise typer.Exit(1)
    if res.partial:
        raise typer.Exit(signals.exit_code())


@app.command("plot")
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
    from . import plot

    plot.require_matplotlib()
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
        from .sweep import run_sweep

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


@app.command()
def info(
    robot: str | None = opt.RobotArg,
    frame: str | None = opt.FrameOpt,
    limb: str | None = opt.LimbOpt,
    task: str | None = opt.TaskOpt,
    joints: str | None = opt.JointsOpt,
    length_scale: float | None = opt.ScaleOpt,
    tol: float = opt.TolOpt,
    json: bool = opt.JsonOpt,
) -> None:
    """Joints, limits, frames, end effectors, task, generic rank and length scale.

    Without --frame or --limb, a robot with several limbs gets one section (one JSON
    entry) per limb.
    """
    from .report import dumps, info_json, render_info

    Settings(tol=tol)
    limbs: list[Robot] = []
    if joints is None:
        limbs = load_limbs(robot, frame=frame, limb=limb, task=task, length_scale=length_scale)
        if len(limbs) > 1:
            from .limb_report import info_limbs_json, render_info_limbs

            ranks = [generic_rank(r, tol) for r in limbs]
            if json:
                print(dumps(info_limbs_json(limbs, ranks)))
            else:
                render_info_limbs(limbs, ranks, out)
            return
    r = limbs[0] if limbs else robot_from_options(robot, frame, task, joints, length_scale, limb)
    rg = generic_rank(r, tol)
    if json:
        print(dumps(info_json(r, rg)))
    else:
        render_info(r, rg, out)


@app.command()
def robots(json: bool = JsonOpt) -> None:
    """The built-in robot specs and the example-robot-data names."""
    from .report import dumps, render_robots

    builtin, erd = available_robots()
    if json:
        print(dumps({"schema": "singscan.robots/1", "builtin": builtin, "example_robot_data": erd}))
    else:
        render_robots(builtin, erd, out)


@app.command("path")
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
    import numpy as np

    from .path import check_path, validate_margin, validate_step
    from .path_clearance import path_clearance
    from .path_search import Line, checked_blocks
    from .report import render_path, write_path_json
    from .trajectory import read_trajectory

    if first is None:
        raise OptionError("path needs a TRAJECTORY file: singscan path [ROBOT] TRAJECTORY")
    robot, trajectory = (None, first) if second is None else (first, second)
    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    validate_step(step)
    validate_margin(margin)
    r = robot_from_options(robot, frame, task, joints, length_scale, limb)
    traj = read_trajectory(trajectory, r, deg)
    res = check_path(r, traj, settings, step=step, margin=margin)
    # The clearance bound needs the checked points' path parameters (floats only).
    checked = np.unique(
        np.concatenate(list(checked_blocks(Line(traj.points, r.joint_scale), step)))
    )
    gap = path_clearance(r, traj.points, checked, settings, _radians(margin_deg, "--margin-deg"))
    if json:
        write_path_json(res, sys.stdout, waypoints, extra={"clearance": gap.to_json(r)})
    else:
        render_path(res, out, deg, waypoints)
        out.print(gap.describe(r), markup=False, highlight=False)
        if gap.margin is not None:
            out.print(
                f"margin {margin_deg:g}°: "
                + ("NOT CERTIFIED" if gap.below_margin else "certified"),
                style="bold red" if gap.below_margin else "green",
                highlight=False,
            )
    if conditions & set(res.flags) or res.below_margin or gap.below_margin:
        raise typer.Exit(1)


@app.command("merge")
def merge_command(
    parts: list[str] = opt.PartsArg,
    deg: bool = opt.DegOpt,
    json: bool = opt.JsonOpt,
    fail_on: str | None = opt.FailOpt,
) -> None:
    """Merge the shards of one sweep into the result a single run gives."""
    from .report import dumps, render_sweep
    from .shards import merge_parts

    conditions = parse_fail_on(fail_on)
    res = merge_parts(parts)
    if json:
        print(dumps(res.to_json()))
    else:
        render_sweep(res, out, deg)
    if conditions & res.flags():
        raise typer.Exit(1)


@app.command("schema")
def schema_command(
    name: str | None = typer.Argument(
        None,
        metavar="NAME",
        show_default=False,
        help="check, path, info, robots, … (or singscan.check/1); omit to list them.",
    ),
) -> None:
    """Print the JSON Schema (draft 2020-12) of a --json output, or list the schemas."""
    from .schema import available, schema_id, schema_text

    if name is None:
        for n in available():
            print(f"{n}\t{schema_id(n)}")
        return
    print(schema_text(name), end="")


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


def _say(line: str) -> None:
    """One line on stderr, as written (no markup, no wrapping)."""
    err.print(line, markup=False, highlight=False, soft_wrap=True)


def _exit_code(exc: BaseException) -> int | None:
    """The exit code of a command that raised ``exc``; None for a bug.

    Prints the one line that explains the exit, if any.
    """
    if isinstance(exc, typer.Exit):
        return int(exc.exit_code)
    if isinstance(exc, SystemExit) and isinstance(exc.code, (int, type(None))):
        return exc.code or 0
    if isinstance(exc, SingscanError):
        _say(f"error: {error_message(exc, _command[0] if _command else None)}")
        return 2
    if isinstance(exc, USAGE_ERROR):
        ctx = getattr(exc, "ctx", None)
        hint = (
            f" (see `singscan {ctx.info_name} --help`)"
            if ctx and ctx.info_name != "singscan"
            else " (see `singscan --help`)"
        )
        _say(f"error: {exc.format_message()}{hint}")  # type: ignore[attr-defined]
        return 2
    if isinstance(exc, (KeyboardInterrupt, typer.Abort)):
        return signals.exit_code()
    return None


_command: list[str] = []


def main(argv: list[str] | None = None) -> None:
    """Entry point: every exit of the CLI, and every line it prints about one.

    Exit codes: 0 ran; 1 a ``--fail-on`` condition was met; 2 bad input or an
    output that could not be written (one ``error:`` line on stderr); 3 an
    internal error (a bug: one ``internal error:`` line, the traceback with
    ``SINGSCAN_DEBUG=1``); 130 interrupted by SIGINT, 143 by SIGTERM.
    """
    stdout = GuardedStream(sys.stdout)
    sys.stdout = stdout
    code: int | None
    with signals.handling_interrupts():
        try:
            args = gather_multi_values(list(sys.argv[1:] if argv is None else argv))
            refuse_repeated_options(args)
            _command[:] = [a for a in args if not a.startswith("-")][:1]
            command = typer.main.get_command(app)
            # No arguments at all: the help, as `singscan --help` prints it, exit 0.
            result = command.main(args or ["--help"], prog_name="singscan", standalone_mode=False)
            code = result if isinstance(result, int) else 0
            stdout.flush()
        except BaseException as exc:  # noqa: BLE001 (the one place every exit is decided)
            code = _exit_code(exc)
            if code is None:
                if os.environ.get("SINGSCAN_DEBUG", "") not in ("", "0"):
                    traceback.print_exc()
                what = " ".join(str(exc).split())[:300]
                _say(
                    f"internal error: {type(exc).__name__}{': ' + what if what else ''} "
                    "(run with SINGSCAN_DEBUG=1 for the traceback)"
                )
                code = INTERNAL_ERROR
        # Typer returns 130 for a KeyboardInterrupt raised anywhere in a command,
        # silently; an interrupted sweep returns it after its partial report.
        if code == 130 or signals.received() is not None:
            _say("interrupted")
            code = signals.exit_code()
        if stdout.failed:
            # What could not be written is dropped: the interpreter's last flush
            # would otherwise fail again on the way out.
            with contextlib.suppress(OSError, ValueError):
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, stdout.stream.fileno())
                os.close(devnull)
        sys.stdout = stdout.stream
    sys.exit(code)


@app.command("servo-thresholds")
def servo_thresholds_command(
    robot: str | None = opt.RobotArg,
    frame: str | None = typer.Option(
        None, "--frame", help="The move group's tip link (default: the spec's, or the last frame)."
    ),
    joints: str | None = opt.JointsOpt,
    stop_deg: float = typer.Option(
        2.0, "--stop-deg", help="Halt within this joint-space distance (°) of a singularity."
    ),
    slow_deg: float = typer.Option(
        10.0, "--slow-deg", help="Start slowing within this distance (°); above --stop-deg."
    ),
    quantile: float = typer.Option(
        0.05,
        "--quantile",
        help="Share of the sampled approaches allowed to react later than asked.",
    ),
    starts: str = typer.Option(
        "48", "--starts", help="Random configurations projected onto the singular set."
    ),
    samples: str = typer.Option(
        "20000", "--samples", help="Uniform samples for the share of joint space slowed/stopped."
    ),
    seed: int = typer.Option(0, "--seed", help="Same seed, same thresholds."),
    plot_file: str | None = typer.Option(
        None, "--plot", help="Draw the κ distributions and thresholds to FILE.png or FILE.svg."
    ),
    json: bool = opt.JsonOpt,
) -> None:
    """MoveIt Servo singularity thresholds (lower / hard stop) for this arm, as a YAML snippet.

    κ = σ_1/σ_6 of the unscaled 6 × n Jacobian of --frame (m, rad), as moveit_servo
    computes it, sampled at --stop-deg and --slow-deg from each singular family.
    """
    from .report import dumps
    from .servo import plot_servo, servo_thresholds

    if plot_file is not None:
        from . import plot

        plot.require_matplotlib()
        check_writable(plot_file, "plot", (".png", ".svg"))
    r = robot_from_options(robot, frame, "full", joints, None)
    res = servo_thresholds(
        r,
        stop_deg,
        slow_deg,
        quantile,
        parse_count(starts, "--starts"),
        parse_count(samples, "--samples"),
        seed,
    )
    if plot_file is not None:
        plot_servo(res, plot_file)
    if json:
        print(dumps(res.to_json()))
    else:
        command = "singscan " + " ".join(sys.argv[1:]) if sys.argv[1:] else ""
        print(res.to_yaml(command), end="")
        if plot_file is not None:
            print(f"# wrote {plot_file}")


@app.command("report")
def report_command(
    robot: str | None = opt.RobotArg,
    out_file: str = typer.Option(..., "--out", help="The report: FILE.html (self-contained)."),
    samples: str | None = typer.Option(
        None, "--samples", help="Sweep samples (default as `singscan sweep`)."
    ),
    seed: int = typer.Option(0, "--seed", help="Same seed, same report (but its date)."),
    frame: str | None = opt.FrameOpt,
    task: str | None = opt.TaskOpt,
    joints: str | None = opt.JointsOpt,
    length_scale: float | None = opt.ScaleOpt,
    tol: float = opt.TolOpt,
    kappa: float = opt.KappaOpt,
    euler: str = opt.EulerOpt,
    gimbal_tol: float = opt.GimbalOpt,
) -> None:
    """Write a self-contained HTML singularity report (families, pictures, statistics)."""
    from . import plot
    from .html_report import build_report

    target = check_writable(out_file, "out", (".html", ".htm"), ignore_case=True)
    plot.require_matplotlib()
    settings = settings_from(tol, kappa, euler, gimbal_tol)
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    r = robot_from_options(robot, frame, task, joints, length_scale)
    rep = build_report(r, settings, n_samples, seed, "singscan " + " ".join(sys.argv[1:]))
    target.write_text(rep.html)
    print(f"wrote {out_file} ({rep.families} families, {rep.samples:,} samples)")
    if rep.partial:
        raise typer.Exit(130)


def _radians(value: float | None, what: str) -> float | None:
    """A positive number of degrees as radians, or ``None``."""
    if value is None:
        return None
    import math

    if not math.isfinite(value) or value <= 0:
        raise OptionError(f"{what} must be a positive number of degrees, got {value:g}")
    return math.radians(value)


def _print_margin(margin_deg: float | None, kept: bool) -> None:
    out.print(
        f"margin {margin_deg:g}°: " + ("certified" if kept else "NOT CERTIFIED"),
        style="green" if kept else "bold red",
        highlight=False,
    )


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

    from .poses import check_poses, render_poses
    from .report import dumps

    res = check_poses(r, q_file, settings, nearest=nearest, deg=deg)
    kept = margin is None or res.closest().clearance.radius >= margin
    if json:
        print(dumps(res.to_json()))
    else:
        render_poses(res, out, deg)
        if margin is not None:
            _print_margin(math.degrees(margin), kept)
    if conditions & set(res.flags) or not kept:
        raise typer.Exit(1)


if __name__ == "__main__":
    main()
