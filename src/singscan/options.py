"""Command-line options: their shared declarations, the parsing of their values,
and how the CLI spells each library parameter as a flag.

The library names the parameter at fault in its errors (``band must be in
(0, 1)``, with ``SingscanError.parameter == "band"``); :func:`error_message`
renders such an error with flags (``--band must be in (0, 1)``) through the
one table :data:`FLAGS`.  The values parsed here are the CLI's own syntax
(``--q -1.57 0.3``, ``--grid 11 21``, ``--fail-on singular,gimbal-lock``).
"""

from __future__ import annotations

import math
import re

import numpy as np
import typer

from .analysis import Settings
from .exceptions import OptionError, SingscanError
from .maps import DEFAULT_DPI, DEFAULT_GRID, DEFAULT_SAMPLES, PANEL_SIZE
from .path import DEFAULT_STEP, NEAR_SINGULAR
from .robot import Robot
from .sweep import SweepSettings
from .units import from_degrees

#: Options that take several values: `--q -1.57 0.3 0` is rewritten to `--q=-1.57,0.3,0`.
MULTI_VALUE = ("--q", "--grid", "--joints")
FAIL_ON = ("singular", "ill-conditioned", "gimbal-lock")
# ASCII digits only: float() also reads "1_0" as 10 and Arabic-Indic digits,
# which on a command line are more likely a mistake than a number.
_NUMBER = re.compile(
    r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(inf|infinity|nan)$", re.I | re.ASCII
)
_INTEGER = re.compile(r"^[-+]?\d+$", re.ASCII)

#: How the CLI spells a library parameter: ``SingscanError.parameter`` -> flag.
FLAGS = {
    "tol": "--tol",
    "kappa": "--kappa",
    "euler": "--euler",
    "gimbal_tol": "--gimbal-tol",
    "band": "--band",
    "workers": "--workers",
    "samples": "--samples",
    "grid": "--grid",
    "method": "--method",
    "seed": "--seed",
    "joints": "--joints",
    "limb": "--limb",
    "step": "--step",
    "margin": "--margin",
    "out": "--out",
    "plot": "--plot",
    "size": "--size",
    "metric": "--metric",
    "kind": "--kind",
    "projection": "--projection",
    "dpi": "--dpi",
    "scheduler": "--scheduler",
    "shard": "--shard",
    "checkpoint_dir": "--checkpoint",
    "stop_deg": "--stop-deg",
    "slow_deg": "--slow-deg",
    "quantile": "--quantile",
    "starts": "--starts",
}
#: Parameters a command spells its own way (``plot --from`` is ``load_arrays(path)``).
COMMAND_FLAGS = {"plot": {"path": "--from"}}

# Typer's public API exposes BadParameter, not its base UsageError (click's,
# vendored by typer >= 0.20); every command-line usage error derives from it.
USAGE_ERROR: type[Exception] = next(
    c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError"
)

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


def refuse_repeated_options(argv: list[str]) -> None:
    """Refuse an option given twice (Click would silently keep the last one).

    Args:
        argv: the arguments, after :func:`gather_multi_values`.

    Raises:
        OptionError: an option appears more than once (before any ``--``).
    """
    seen: set[str] = set()
    for tok in argv:
        if tok == "--":
            break
        if not tok.startswith("--") or _NUMBER.match(tok):
            continue
        name = tok.split("=", 1)[0]
        if name in seen and name != "--help":
            raise OptionError(f"{name} is given more than once: give it once")
        seen.add(name)


def split_items(text: str, what: str) -> list[str]:
    """The items of a comma- or space-separated option value, none empty.

    Args:
        text: the option value (``--q -1 0.3`` arrives as ``-1,0.3``).
        what: the flag, for the message.

    Returns:
        The items, in order.

    Raises:
        OptionError: no item, or an empty one between commas (``0.3,,1``).
    """
    parts = [p.strip() for p in text.split(",")]
    if len(parts) > 1 and not all(parts):
        raise OptionError(f"{what} has an empty value in {text!r}")
    items = [t for p in parts for t in p.split()]
    if not items:
        raise OptionError(f"{what} needs at least one value")
    return items


def strict_float(text: str | float) -> float:
    """A number as the CLI reads it: ASCII digits, no ``_`` separators.

    Args:
        text: the option value.

    Returns:
        The number (inf and nan included: the library refuses them by name).

    Raises:
        typer.BadParameter: not a number.
    """
    if not isinstance(text, str):  # a default value
        return float(text)
    t = text.strip()
    if not _NUMBER.match(t):
        raise typer.BadParameter(f"{text!r} is not a number")
    return float(t)


def strict_int(text: str | int) -> int:
    """An integer written in ASCII digits (``--seed``; its range is the library's).

    Args:
        text: the option value.

    Returns:
        The integer.

    Raises:
        typer.BadParameter: not an integer.
    """
    if not isinstance(text, str):  # a default value
        return int(text)
    t = text.strip()
    if not _INTEGER.match(t):
        raise typer.BadParameter(f"{text!r} is not an integer")
    return int(t)


def parse_numbers(text: str, what: str) -> list[float]:
    """Comma/space-separated finite numbers.

    Args:
        text: the option value.
        what: the flag, for the message (``--q``).

    Returns:
        The numbers, in the units given.

    Raises:
        OptionError: no value, an empty one, or one not a finite number
            written in ASCII digits (the message names it).
    """
    items = split_items(text, what)
    values = []
    for t in items:
        try:
            if not _NUMBER.match(t):
                raise ValueError(t)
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
    """``--q``: one value per moving joint.

    Args:
        text: the option value.
        robot: the robot whose moving joints the values are for.
        deg: revolute values are in degrees.

    Returns:
        The configuration in rad (revolute) and the length unit (prismatic).

    Raises:
        OptionError: a value is not a finite number.
        ConfigurationError: the count does not match the moving joints.
    """
    values = parse_numbers(text, "--q")
    if deg:
        head = values[: robot.n]
        values = (
            from_degrees(np.asarray(head), robot.prismatic[: len(head)]).tolist()
            + values[robot.n :]
        )
    return robot.check_q(values).tolist()


def parse_fail_on(text: str | None) -> set[str]:
    """``--fail-on``: conditions among :data:`FAIL_ON`, comma-separated.

    Args:
        text: the option value, or None.

    Returns:
        The conditions (empty without the option).

    Raises:
        OptionError: an unknown condition.
    """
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
    """A positive integer option value (``1e6`` is accepted when it is whole).

    Args:
        text: the option value.
        what: the flag, for the message.

    Returns:
        The integer.

    Raises:
        OptionError: not a positive whole number.
    """
    try:
        if not _NUMBER.match(text.strip()):
            raise ValueError(text)
        value = float(text)
    except ValueError:
        raise OptionError(f"{what} must be a positive integer, got {text!r}") from None
    if not math.isfinite(value) or value != int(value) or value <= 0:
        raise OptionError(f"{what} must be a positive integer, got {text!r}")
    return int(value)


def split_names(text: str, what: str = "--joints") -> list[str]:
    """Names given space- or comma-separated (``--joints A B`` arrives as ``A,B``).

    Args:
        text: the option value.
        what: the flag, for the message.

    Returns:
        The names, in order.

    Raises:
        OptionError: no name (``--joints ""``), or an empty one between commas.
    """
    return split_items(text, what)


def parse_grid(text: str | None) -> list[int] | None:
    """``--grid``: one positive integer, or one per joint.

    Args:
        text: the option value, or None.

    Returns:
        The grid counts, or None without the option.

    Raises:
        OptionError: no value, or one not a positive integer.
    """
    if text is None:
        return None
    return [parse_count(t, "--grid") for t in split_items(text, "--grid")]


# Shared option definitions (typer reads the defaults as declarations).
RobotArg = typer.Argument(None, help=ROBOT_HELP, show_default=False)
FrameOpt = typer.Option(
    None,
    "--frame",
    help="End-effector frame (default: the spec's, or the end effector of each limb).",
)
LimbOpt = typer.Option(
    None,
    "--limb",
    help="One limb, named after its end-effector frame (`singscan info` lists them).",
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
    parser=strict_float,
)
TolOpt = typer.Option(
    Settings.tol,
    "--tol",
    help="Relative rank tolerance: σ_i counts when σ_i > tol·max(σ_max, 1).",
    parser=strict_float,
)
KappaOpt = typer.Option(
    Settings.kappa,
    "--kappa",
    help="Condition number above which pseudoinverse IK is flagged ill-conditioned.",
    parser=strict_float,
)
EulerOpt = typer.Option(
    Settings.euler,
    "--euler",
    help="Euler convention for the gimbal-lock check (XYZ…ZYX, XYX…ZYZ; lower case = extrinsic).",
)
GimbalOpt = typer.Option(
    Settings.gimbal_tol,
    "--gimbal-tol",
    help="Gimbal lock when |det T| is below this.",
    parser=strict_float,
)
JsonOpt = typer.Option(False, "--json", help="Print one JSON object instead of tables.")
FailOpt = typer.Option(
    None,
    "--fail-on",
    help="Exit 1 when met: singular, ill-conditioned, gimbal-lock (comma-separated).",
)
DegOpt = typer.Option(False, "--deg", help="Joint values in degrees (revolute joints).")


# Options of `sweep` (--q also of `plot`).
MethodOpt = typer.Option(
    None,
    "--method",
    help="grid, random or sobol (default: grid for ≤ 3 moving joints, else sobol).",
)
SweepSamplesOpt = typer.Option(
    None, "--samples", help="Total samples (default: 101 per joint on grids, 100000 otherwise)."
)
SweepGridOpt = typer.Option(
    None, "--grid", help="Grid points per joint: one value, or one per moving joint."
)
SeedOpt = typer.Option(
    0, "--seed", help="Same seed, same samples, same results.", parser=strict_int
)
StructureOpt = typer.Option(
    False,
    "--structure",
    help="Also say per family whether the singular set and its class are structural "
    "(they survive a 1e-3 change of the link lengths and offsets) or accidental.",
)
BandOpt = typer.Option(
    SweepSettings.band,
    "--band",
    help="Samples with σ_min/σ_max below this are refined onto the singular set.",
    parser=strict_float,
)
WorkersOpt = typer.Option(
    "1",
    "--workers",
    help="Processes: a positive integer, or auto (as many of the machine's cores as pay "
    "off for the sweep's size: 1 for small sweeps).",
)
HeldQOpt = typer.Option(
    None,
    "--q",
    help="Values of all default moving joints; joints not in --joints are held there.",
)
SweepOutOpt = typer.Option(None, "--out", help="Write per-sample results to FILE.npz or FILE.csv.")
PlotFileOpt = typer.Option(
    None, "--plot", help="Draw the maps of this sweep to FILE.png or FILE.svg."
)
QuietOpt = typer.Option(False, "--quiet", help="No progress bar.")
SchedulerOpt = typer.Option(
    None,
    "--scheduler",
    envvar="DASK_SCHEDULER_ADDRESS",
    help="Run the chunks on a Dask cluster: a scheduler address (tcp://host:8786; "
    "default $DASK_SCHEDULER_ADDRESS) or local:N for N local Dask workers. "
    "Needs singscan[distributed].",
)
ShardOpt = typer.Option(
    None,
    "--shard",
    help="Run only chunks k ≡ K (mod N) and write a partial result (JSON, or --out "
    "FILE.json); combine the N parts with `singscan merge`.",
)
CheckpointOpt = typer.Option(
    None,
    "--checkpoint",
    help="Write each finished chunk to DIR; the same command run again resumes from it.",
)

# Options of `merge`.
PartsArg = typer.Argument(
    ..., metavar="PART...", help="Partial results of `singscan sweep --shard K/N`, all N."
)

# Options of `plot`.
PlotJointsOpt = typer.Option(
    None,
    "--joints",
    help="The two joints of the joint-plane map (space- or "
    "comma-separated); the others are held at --q or the reference posture.",
)
PlotGridOpt = typer.Option(
    None, "--grid", help=f"Grid points per swept joint (default {DEFAULT_GRID} for two joints)."
)
PlotSamplesOpt = typer.Option(
    None,
    "--samples",
    help=f"Sobol samples of a workspace map over more than two joints (default {DEFAULT_SAMPLES}).",
)
MetricOpt = typer.Option(
    "ratio",
    "--metric",
    help="Colour by ratio (log10 σ_min/σ_max), manipulability or condition (log10 κ).",
)
KindOpt = typer.Option(
    None,
    "--kind",
    help="joint, workspace or both (default: both for two joints, else the workspace).",
)
ProjectionOpt = typer.Option(
    None,
    "--projection",
    help="Workspace projection: xy, xz, yz or all (default: xy for planar arms, else all).",
)
PlotDegOpt = typer.Option(False, "--deg", help="Joint axes (and --q) in degrees.")
PlotOutOpt = typer.Option(None, "--out", help="FILE.png or FILE.svg (default: ROBOTNAME_map.png).")
SizeOpt = typer.Option(
    None,
    "--size",
    help=f"WIDTHxHEIGHT in pixels (default {PANEL_SIZE[0]}x{PANEL_SIZE[1]}, "
    "wider for more panels).",
)
DpiOpt = typer.Option(
    float(DEFAULT_DPI),
    "--dpi",
    help="Pixels per inch: scales the default size; with --size, it scales the text.",
    parser=strict_float,
)
FromOpt = typer.Option(
    None,
    "--from",
    help="Draw a sweep saved by `singscan sweep --out FILE.npz` instead of sweeping.",
)

# Options of `path`.
PathRobotArg = typer.Argument(
    None,
    metavar="ROBOT",
    show_default=False,
    help=ROBOT_HELP + " With a single argument, that argument is TRAJECTORY.",
)
TrajectoryArg = typer.Argument(
    None,
    metavar="TRAJECTORY",
    show_default=False,
    help="Waypoints: .csv (header of joint names with an optional time/t column, or "
    "one column per moving joint), .json or .yaml (a list of lists, or "
    "{joint_names, points[, times]}).",
)
StepOpt = typer.Option(
    DEFAULT_STEP,
    "--step",
    help="Largest joint move (rad, or m) between checked points along each straight segment.",
    parser=strict_float,
)
MarginOpt = typer.Option(
    None,
    "--margin",
    help="Exit 1 when σ_min/σ_max drops below this anywhere on the "
    f"path; also the near-singular threshold (default {NEAR_SINGULAR:g}).",
    parser=strict_float,
)
PathDegOpt = typer.Option(False, "--deg", help="Trajectory values in degrees (revolute joints).")
WaypointsOpt = typer.Option(
    False,
    "--waypoints",
    help="Also report every waypoint analysed (a table, or `waypoints` in the JSON), "
    "streamed; by default only the summary and the events.",
)


def error_message(exc: SingscanError, command: str | None = None) -> str:
    """The library error as the CLI shows it: parameters spelled as flags.

    Args:
        exc: the error (its ``parameter`` and ``{name}`` placeholders, if any).
        command: the subcommand that ran, for names it spells its own way.

    Returns:
        The message, e.g. ``--band must be in (0, 1), got 2.0``.
    """
    return exc.render({**FLAGS, **COMMAND_FLAGS.get(command or "", {})})
