"""Command-line interface: a thin layer over the Python API.

Exit codes: 0 ran; 1 a ``--fail-on`` condition was met; 2 bad input.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import typer

try:  # typer >= 0.20 vendors click; older releases depend on it.
    from typer._click import exceptions as click_exc
except ImportError:  # pragma: no cover
    from click import exceptions as click_exc
from rich.console import Console

from . import __version__
from .analysis import Settings, analyze, generic_rank
from .exceptions import OptionError, SingscanError
from .robot import Robot, builtin_specs, load_robot
from .sweep import SweepSettings

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Find and classify the singularities of robot manipulators.",
)
out = Console()
err = Console(stderr=True)

#: Options that take several values: `--q -1.57 0.3 0` is rewritten to `--q=-1.57,0.3,0`.
MULTI_VALUE = ("--q", "--grid", "--joints")
FAIL_ON = ("singular", "ill-conditioned", "gimbal-lock")
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(inf|nan)$", re.I)

ROBOT_HELP = (
    "Robot: a .yaml spec, a .urdf or .xml (MJCF) file, a built-in spec name, or an "
    "example-robot-data name (default: the built-in planar 2R, l1 = l2 = 1)."
)


def gather_multi_values(argv: list[str]) -> list[str]:
    """Join the values after a multi-value option into one comma-separated value.

    Values run until the next option (a token starting with ``-`` that is not
    a number), so negative numbers are values, not option names.
    """
    result: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in MULTI_VALUE:
            values = []
            i += 1
            while i < len(argv) and not (argv[i].startswith("-") and not _NUMBER.match(argv[i])):
                values.append(argv[i])
                i += 1
            result.append(f"{tok}={','.join(values)}")
            continue
        result.append(tok)
        i += 1
    return result


def parse_numbers(text: str, what: str) -> list[float]:
    """Comma/space-separated finite numbers, or a one-line error naming the bad one."""
    items = [t for t in re.split(r"[,\s]+", text.strip()) if t]
    if not items:
        raise OptionError(f"{what} needs at least one value")
    values = []
    for t in items:
        try:
            v = float(t)
        except ValueError:
            raise OptionError(
                f"{what} value {t!r} is not a number"
                + (
                    " (give ROBOT before the option)"
                    if "/" in t or "." in t and not _NUMBER.match(t)
                    else ""
                )
            ) from None
        if not math.isfinite(v):
            raise OptionError(f"{what} value {t!r} is not finite")
        values.append(v)
    return values


def parse_q(text: str, robot: Robot, deg: bool) -> list[float]:
    values = parse_numbers(text, "--q")
    if deg:
        values = [
            math.radians(v) if not robot.prismatic[k] else v
            for k, v in enumerate(values[: robot.n])
        ] + values[robot.n :]
    return robot.check_q(values).tolist()


def parse_fail_on(text: str | None) -> set[str]:
    if not text:
        return set()
    items = {t.strip() for t in text.split(",") if t.strip()}
    bad = sorted(items - set(FAIL_ON))
    if bad:
        raise OptionError(
            f"--fail-on: unknown condition {', '.join(bad)} "
            f"(use {', '.join(FAIL_ON)}, comma-separated)"
        )
    return items


def parse_count(text: str, what: str) -> int:
    """A positive integer option value (``1e6`` is accepted when it is whole)."""
    try:
        value = float(text)
    except ValueError:
        raise OptionError(f"{what} must be a positive integer, got {text!r}") from None
    if not math.isfinite(value) or value != int(value) or value <= 0:
        raise OptionError(f"{what} must be a positive integer, got {text!r}")
    return int(value)


def split_names(text: str) -> list[str]:
    """Names given space- or comma-separated (``--joints A B`` arrives as ``A,B``)."""
    return [t for t in re.split(r"[,\s]+", text.strip()) if t]


def parse_grid(text: str | None) -> list[int] | None:
    """``--grid``: one positive integer, or one per joint."""
    if text is None:
        return None
    counts = [parse_count(t, "--grid") for t in split_names(text)]
    if not counts:
        raise OptionError("--grid needs at least one value")
    return counts


def robot_from_options(
    robot: str | None,
    frame: str | None,
    task: str | None,
    joints: str | None,
    length_scale: float | None,
) -> Robot:
    names = split_names(joints) if joints else None
    return load_robot(robot, frame=frame, task=task, joints=names, length_scale=length_scale)


# Shared option definitions (typer reads the defaults as declarations).
RobotArg = typer.Argument(None, help=ROBOT_HELP, show_default=False)
FrameOpt = typer.Option(
    None, "--frame", help="End-effector frame (default: the spec's, or the model's last frame)."
)
TaskOpt = typer.Option(
    None,
    "--task",
    help="Jacobian rows: planar (x y), position, orientation, full, or a list such as x,y,wz.",
)
JointsOpt = typer.Option(
    None,
    "--joints",
    help="Moving joints by name (space- or "
    "comma-separated); the others stay at the reference posture.",
)
ScaleOpt = typer.Option(
    None,
    "--length-scale",
    help="Metres per radian used to make linear rows unit-free (default: the arm's reach).",
)
TolOpt = typer.Option(
    Settings.tol, "--tol", help="Relative rank tolerance: σ_i counts when σ_i > tol·σ_max."
)
KappaOpt = typer.Option(
    Settings.kappa,
    "--kappa",
    help="Condition number above which pseudoinverse IK is flagged ill-conditioned.",
)
EulerOpt = typer.Option(
    Settings.euler,
    "--euler",
    help="Euler convention for the gimbal-lock check (XYZ…ZYX, XYX…ZYZ; lower case = extrinsic).",
)
GimbalOpt = typer.Option(
    Settings.gimbal_tol, "--gimbal-tol", help="Gimbal lock when |det T| is below this."
)
JsonOpt = typer.Option(False, "--json", help="Print one JSON object instead of tables.")
FailOpt = typer.Option(
    None,
    "--fail-on",
    help="Exit 1 when met: singular, ill-conditioned, gimbal-lock (comma-separated).",
)
DegOpt = typer.Option(False, "--deg", help="Joint values in degrees (revolute joints).")


def settings_from(tol: float, kappa: float, euler: str, gimbal_tol: float) -> Settings:
    return Settings(tol=tol, kappa=kappa, euler=euler, gimbal_tol=gimbal_tol)


@app.command()
def check(
    robot: str | None = RobotArg,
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
    deg: bool = DegOpt,
    frame: str | None = FrameOpt,
    task: str | None = TaskOpt,
    joints: str | None = JointsOpt,
    length_scale: float | None = ScaleOpt,
    tol: float = TolOpt,
    kappa: float = KappaOpt,
    euler: str = EulerOpt,
    gimbal_tol: float = GimbalOpt,
    json: bool = JsonOpt,
    fail_on: str | None = FailOpt,
) -> None:
    """Analyse one configuration: rank, classification, conditioning, gimbal lock,
    distance to the nearest singularity (certified radius and nearest found)."""
    from .distance import clearance
    from .report import dumps, render_check

    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    if q is None or q_file is not None:
        if (q is None) == (q_file is None):
            raise OptionError("check needs one of --q (one pose) or --q-file (many poses)")
        r = robot_from_options(robot, frame, task, joints, length_scale)
        _check_poses(r, str(q_file), deg, settings, bool(nearest), json, conditions)
        return
    r = robot_from_options(robot, frame, task, joints, length_scale)
    a = analyze(r, parse_q(q, r, deg), settings)
    c = clearance(r, a.q, settings, search=nearest is not False)
    if json:
        print(dumps({**a.to_json(), "clearance": c.to_json(r)}))
    else:
        render_check(a, out, deg)
        out.print(c.describe(r), markup=False, highlight=False)
    if conditions & set(a.flags):
        raise typer.Exit(1)


@app.command()
def sweep(
    robot: str | None = RobotArg,
    method: str | None = typer.Option(
        None,
        "--method",
        help="grid, random or sobol (default: grid for ≤ 3 moving joints, else sobol).",
    ),
    samples: str | None = typer.Option(
        None, "--samples", help="Total samples (default: 101 per joint on grids, 100000 otherwise)."
    ),
    grid: str | None = typer.Option(
        None, "--grid", help="Grid points per joint: one value, or one per moving joint."
    ),
    seed: int = typer.Option(0, "--seed", help="Same seed, same samples, same results."),
    band: float = typer.Option(
        SweepSettings.band,
        "--band",
        help="Samples with σ_min/σ_max below this are refined onto the singular set.",
    ),
    workers: str = typer.Option(
        "1", "--workers", help="Processes: a positive integer or auto (the machine's cores)."
    ),
    q: str | None = typer.Option(
        None,
        "--q",
        help="Values of all default moving joints; joints not in --joints are held there.",
    ),
    deg: bool = DegOpt,
    frame: str | None = FrameOpt,
    task: str | None = TaskOpt,
    joints: str | None = JointsOpt,
    length_scale: float | None = ScaleOpt,
    tol: float = TolOpt,
    kappa: float = KappaOpt,
    euler: str = EulerOpt,
    gimbal_tol: float = GimbalOpt,
    json: bool = JsonOpt,
    out_file: str | None = typer.Option(
        None, "--out", help="Write per-sample results to FILE.npz or FILE.csv."
    ),
    plot_file: str | None = typer.Option(
        None, "--plot", help="Draw the maps of this sweep to FILE.png or FILE.svg."
    ),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    fail_on: str | None = FailOpt,
) -> None:
    """Cover joint space; find, describe and classify every singular family."""
    from .report import dumps, render_sweep, write_samples
    from .sampling import make_plan
    from .sweep import resolve_workers, run_sweep

    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    counts = parse_grid(grid)
    n_workers = resolve_workers(workers)
    if out_file is not None and not out_file.endswith((".npz", ".csv")):
        raise OptionError(f"--out must end in .npz or .csv, got {out_file!r}")
    if out_file is not None and not Path(out_file).resolve().parent.is_dir():
        raise OptionError(
            f"cannot write {out_file}: directory {Path(out_file).parent} does not exist"
        )
    if plot_file is not None:
        from . import plot

        plot.require_matplotlib()
        plot.check_options(plot_file)
    r = robot_from_options(robot, frame, task, joints, length_scale)
    if q is not None:
        held = robot_from_options(robot, frame, task, None, length_scale)
        r.q_ref = held.to_pinocchio(parse_q(q, held, deg))
    plan = make_plan(r.limits, method, n_samples, counts, seed)
    sweep_settings = SweepSettings(
        band=band, keep_samples=out_file is not None or plot_file is not None
    )
    show = not quiet and err.is_terminal and plan.chunks > 1
    if show:
        from rich.progress import Progress

        with Progress(console=err, transient=True) as bar:
            task_id = bar.add_task("sweeping", total=plan.chunks)
            res = run_sweep(
                r,
                plan,
                settings,
                sweep_settings,
                n_workers,
                progress=lambda done, total: bar.update(task_id, completed=done),
            )
    else:
        res = run_sweep(r, plan, settings, sweep_settings, n_workers)
    if out_file is not None:
        write_samples(res, out_file)
    if plot_file is not None and res.per_sample is not None:
        plot.plot_maps(plot.sweep_arrays(res), plot_file, deg=deg)
    if json:
        print(dumps(res.to_json()))
    else:
        render_sweep(res, out, deg)
    if conditions & res.flags():
        raise typer.Exit(1)
    if res.partial:
        raise typer.Exit(130)


@app.command("plot")
def plot_command(
    robot: str | None = RobotArg,
    joints: str | None = typer.Option(
        None,
        "--joints",
        help="The two joints of the joint-plane map (space- or "
        "comma-separated); the others are held at --q or the reference posture.",
    ),
    q: str | None = typer.Option(
        None,
        "--q",
        help="Values of all default moving joints; joints not in --joints are held there.",
    ),
    grid: str | None = typer.Option(
        None, "--grid", help="Grid points per swept joint (default 201 for two joints)."
    ),
    samples: str | None = typer.Option(
        None,
        "--samples",
        help="Sobol samples of a workspace map over more than two joints (default 20000).",
    ),
    metric: str = typer.Option(
        "ratio",
        "--metric",
        help="Colour by ratio (log10 σ_min/σ_max), manipulability or condition (log10 κ).",
    ),
    kind: str | None = typer.Option(
        None,
        "--kind",
        help="joint, workspace or both (default: both for two joints, else the workspace).",
    ),
    projection: str | None = typer.Option(
        None,
        "--projection",
        help="Workspace projection: xy, xz, yz or all (default: xy for planar arms, else all).",
    ),
    deg: bool = typer.Option(False, "--deg", help="Joint axes (and --q) in degrees."),
    out_file: str | None = typer.Option(
        None, "--out", help="FILE.png or FILE.svg (default: ROBOTNAME_map.png)."
    ),
    size: str | None = typer.Option(
        None, "--size", help="WIDTHxHEIGHT in pixels (default 700x580, wider for more panels)."
    ),
    dpi: float = typer.Option(
        100.0,
        "--dpi",
        help="Pixels per inch: scales the default size; with --size, it scales the text.",
    ),
    from_file: str | None = typer.Option(
        None,
        "--from",
        help="Draw a sweep saved by `singscan sweep --out FILE.npz` instead of sweeping.",
    ),
    frame: str | None = FrameOpt,
    task: str | None = TaskOpt,
    length_scale: float | None = ScaleOpt,
    tol: float = TolOpt,
    kappa: float = KappaOpt,
    euler: str = EulerOpt,
    gimbal_tol: float = GimbalOpt,
) -> None:
    """Draw singularity maps (PNG or SVG): joint plane and workspace, from a sweep."""
    from . import plot

    plot.require_matplotlib()
    plot.check_options(out_file, metric, kind, projection, dpi)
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
        from .sampling import make_plan
        from .sweep import run_sweep

        settings = settings_from(tol, kappa, euler, gimbal_tol)
        r = robot_from_options(robot, frame, task, None, length_scale)
        base = r.clip(np.array(parse_q(q, r, deg)) if q is not None else np.zeros(r.n))
        axes = None
        if joints is not None:
            names = split_names(joints)
            if len(set(names)) != len(names):
                raise OptionError(f"--joints: {', '.join(names)} names a joint twice")
            unknown = [n for n in names if n not in r.joints]
            if unknown:
                raise OptionError(
                    f"--joints: {', '.join(unknown)} is not a moving joint of "
                    f"{r.name} ({', '.join(r.joints)})"
                )
            # A slice of the whole arm: its full Jacobian, two coordinates varied.
            axes = [r.joints.index(n) for n in names]
        plot.resolve_kind(
            kind, [r.joints[a] for a in axes] if axes else r.joints, r.name
        )  # before sweeping: fail fast
        n_samples = parse_count(samples, "--samples") if samples is not None else None
        counts = parse_grid(grid)
        swept_n = len(axes) if axes else r.n
        if counts is None and n_samples is None:
            counts, n_samples = (
                ([plot.DEFAULT_GRID], None) if swept_n <= 2 else (None, plot.DEFAULT_SAMPLES)
            )
        method = "grid" if counts is not None or swept_n <= 2 else "sobol"
        res = run_sweep(
            r,
            make_plan(
                r.limits, method, n_samples, counts, 0, axes=axes, base=base if axes else None
            ),
            settings,
            SweepSettings(keep_samples=True),
        )
        if res.per_sample is None:  # interrupted before any chunk was done
            raise typer.Exit(130)
        data = plot.sweep_arrays(res)
        partial = res.partial
    target = out_file or re.sub(r"[^\w.-]+", "_", str(data["robot"])) + "_map.png"
    fig = plot.plot_maps(
        data, target, kind=kind, metric=metric, projection=projection, deg=deg, size=pixels, dpi=dpi
    )
    print(f"wrote {target} ({plot.describe(fig)})")
    if partial:
        raise typer.Exit(130)


@app.command()
def info(
    robot: str | None = RobotArg,
    frame: str | None = FrameOpt,
    task: str | None = TaskOpt,
    joints: str | None = JointsOpt,
    length_scale: float | None = ScaleOpt,
    tol: float = TolOpt,
    json: bool = JsonOpt,
) -> None:
    """Joints, limits, frames, task, generic rank and length scale of a robot."""
    from .report import dumps, info_json, render_info

    Settings(tol=tol)
    r = robot_from_options(robot, frame, task, joints, length_scale)
    rg = generic_rank(r, tol)
    if json:
        print(dumps(info_json(r, rg)))
    else:
        render_info(r, rg, out)


@app.command()
def robots(json: bool = JsonOpt) -> None:
    """The built-in robot specs and the example-robot-data names."""
    from .report import dumps, render_robots
    from .robot import _example_robot_data_names

    builtin = {}
    for name, path in builtin_specs().items():
        first = path.read_text().splitlines()[0].lstrip("# ").strip()
        builtin[name] = first
    erd = _example_robot_data_names()
    if json:
        print(dumps({"schema": "singscan.robots/1", "builtin": builtin, "example_robot_data": erd}))
    else:
        render_robots(builtin, erd, out)


# `path` and `schema` (issue 4).  The defaults come from singscan.path, which is
# light to import (scipy is imported only when a search runs).
from .path import DEFAULT_STEP, NEAR_SINGULAR  # noqa: E402


@app.command("path")
def path_command(
    first: str | None = typer.Argument(
        None,
        metavar="ROBOT",
        show_default=False,
        help=ROBOT_HELP + " With a single argument, that argument is TRAJECTORY.",
    ),
    second: str | None = typer.Argument(
        None,
        metavar="TRAJECTORY",
        show_default=False,
        help="Waypoints: .csv (header of joint names with an optional time/t column, or "
        "one column per moving joint), .json or .yaml (a list of lists, or "
        "{joint_names, points[, times]}).",
    ),
    step: float = typer.Option(
        DEFAULT_STEP,
        "--step",
        help="Largest joint move (rad, or m) between checked points along each straight segment.",
    ),
    margin: float | None = typer.Option(
        None,
        "--margin",
        help="Exit 1 when σ_min/σ_max drops below this anywhere on the "
        f"path; also the near-singular threshold (default {NEAR_SINGULAR:g}).",
    ),
    margin_deg: float | None = typer.Option(
        None,
        "--margin-deg",
        help="Exit 1 unless the whole path is certified to stay this many degrees "
        "(Euclidean joint distance) away from every singular configuration.",
    ),
    deg: bool = typer.Option(
        False, "--deg", help="Trajectory values in degrees (revolute joints)."
    ),
    frame: str | None = FrameOpt,
    task: str | None = TaskOpt,
    joints: str | None = JointsOpt,
    length_scale: float | None = ScaleOpt,
    tol: float = TolOpt,
    kappa: float = KappaOpt,
    euler: str = EulerOpt,
    gimbal_tol: float = GimbalOpt,
    json: bool = JsonOpt,
    fail_on: str | None = FailOpt,
) -> None:
    """Check a joint trajectory: waypoints and the straight segments between them.

    Usage: singscan path [ROBOT] TRAJECTORY.  Exit 1 when a --fail-on condition is met
    anywhere on the path, or σ_min/σ_max drops below --margin.
    """
    from .path import check_margin, check_path, check_step
    from .path_clearance import path_clearance
    from .report import dumps, render_path
    from .trajectory import read_trajectory

    if first is None:
        raise OptionError("path needs a TRAJECTORY file: singscan path [ROBOT] TRAJECTORY")
    robot, trajectory = (None, first) if second is None else (first, second)
    settings = settings_from(tol, kappa, euler, gimbal_tol)
    conditions = parse_fail_on(fail_on)
    check_step(step)
    check_margin(margin)
    r = robot_from_options(robot, frame, task, joints, length_scale)
    traj = read_trajectory(trajectory, r, deg)
    res = check_path(r, traj, settings, step=step, margin=margin)
    gap = path_clearance(
        r, traj.points, res.samples["s"], settings, _radians(margin_deg, "--margin-deg")
    )
    if json:
        print(dumps({**res.to_json(), "clearance": gap.to_json(r)}))
    else:
        render_path(res, out, deg)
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

    Exit codes: 0 ran, 1 a --fail-on condition was met, 2 bad input.
    """


def main(argv: list[str] | None = None) -> None:
    """Entry point: maps bad input to one line on stderr and exit code 2."""
    args = gather_multi_values(list(sys.argv[1:] if argv is None else argv))
    command = typer.main.get_command(app)
    try:
        code = command.main(args, prog_name="singscan", standalone_mode=False)
    except SingscanError as exc:
        err.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)
    except click_exc.NoArgsIsHelpError as exc:
        print(exc.ctx.get_help() if exc.ctx else str(exc))
        sys.exit(0)
    except click_exc.UsageError as exc:
        hint = (
            f" (see `singscan {exc.ctx.info_name} --help`)"
            if exc.ctx and exc.ctx.info_name != "singscan"
            else " (see `singscan --help`)"
        )
        err.print(
            f"error: {exc.format_message()}{hint}", markup=False, highlight=False, soft_wrap=True
        )
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        err.print("aborted", markup=False)
        sys.exit(130)
    except KeyboardInterrupt:
        err.print("interrupted", markup=False)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)


@app.command("servo-thresholds")
def servo_thresholds_command(
    robot: str | None = RobotArg,
    frame: str | None = typer.Option(
        None, "--frame", help="The move group's tip link (default: the spec's, or the last frame)."
    ),
    joints: str | None = JointsOpt,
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
    json: bool = JsonOpt,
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
        plot.check_options(plot_file)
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
    robot: str | None = RobotArg,
    out_file: str = typer.Option(..., "--out", help="The report: FILE.html (self-contained)."),
    samples: str | None = typer.Option(
        None, "--samples", help="Sweep samples (default as `singscan sweep`)."
    ),
    seed: int = typer.Option(0, "--seed", help="Same seed, same report (but its date)."),
    frame: str | None = FrameOpt,
    task: str | None = TaskOpt,
    joints: str | None = JointsOpt,
    length_scale: float | None = ScaleOpt,
    tol: float = TolOpt,
    kappa: float = KappaOpt,
    euler: str = EulerOpt,
    gimbal_tol: float = GimbalOpt,
) -> None:
    """Write a self-contained HTML singularity report (families, pictures, statistics)."""
    from . import plot
    from .html_report import family_views, render_html
    from .sampling import make_plan
    from .sweep import run_sweep

    if not out_file.lower().endswith((".html", ".htm")):
        raise OptionError(f"--out must end in .html, got {out_file!r}")
    if not Path(out_file).resolve().parent.is_dir():
        raise OptionError(
            f"cannot write {out_file}: directory {Path(out_file).parent} does not exist"
        )
    plot.require_matplotlib()
    settings = settings_from(tol, kappa, euler, gimbal_tol)
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    r = robot_from_options(robot, frame, task, joints, length_scale)
    res = run_sweep(r, make_plan(r.limits, None, n_samples, None, seed), settings, SweepSettings())
    data = res.to_json()
    views = family_views(r, data, settings, seed)
    command = "singscan " + " ".join(sys.argv[1:])
    Path(out_file).write_text(render_html(r, data, views, command, __version__, settings))
    print(f"wrote {out_file} ({len(views)} families, {data['summary']['samples']:,} samples)")
    if res.partial:
        raise typer.Exit(130)


def _radians(value: float | None, what: str) -> float | None:
    """A positive number of degrees as radians, or ``None``."""
    if value is None:
        return None
    if not math.isfinite(value) or value <= 0:
        raise OptionError(f"{what} must be a positive number of degrees, got {value:g}")
    return math.radians(value)


def _check_poses(
    r: Robot,
    q_file: str,
    deg: bool,
    settings: Settings,
    nearest: bool,
    json: bool,
    conditions: set[str],
) -> None:
    """``check --q-file``: every pose of the file, one table or one JSON document."""
    from .poses import check_poses, render_poses
    from .report import dumps

    res = check_poses(r, q_file, settings, nearest=nearest, deg=deg)
    if json:
        print(dumps(res.to_json()))
    else:
        render_poses(res, out, deg)
    if conditions & set(res.flags):
        raise typer.Exit(1)


if __name__ == "__main__":
    main()
