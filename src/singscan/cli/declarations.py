"""The options and arguments several commands share (Typer reads each default
of a command's signature as its declaration)."""

from __future__ import annotations

from typing import Any

import typer

from singscan.cli.bundles import Bundle, Field
from singscan.cli.common import ChainOptions, RobotSource, SettingsOptions
from singscan.cli.options import strict_float, strict_int
from singscan.defaults import (
    DEFAULT_BAND,
    DEFAULT_CLASSIFY_MAX,
    DEFAULT_DPI,
    DEFAULT_EULER,
    DEFAULT_GIMBAL_TOL,
    DEFAULT_KAPPA,
    DEFAULT_MAP_GRID,
    DEFAULT_MAP_SAMPLES,
    DEFAULT_STEP,
    DEFAULT_TOL,
    NEAR_SINGULAR,
    PANEL_SIZE,
)

# Typer before 0.29 names the metavar of an option with a parser after the function
# (``--tol <strict_float>``): these name the value instead.
FLOAT, INT = "<float>", "<int>"


def number(default: float | None, flag: str, help: str) -> Any:
    """An option taking one number (:func:`~singscan.cli.options.strict_float`), shown
    as ``<float>``."""
    return typer.Option(default, flag, help=help, parser=strict_float, metavar=FLOAT)


def integer(default: int, flag: str, help: str) -> Any:
    """An option taking one integer (:func:`~singscan.cli.options.strict_int`), shown
    as ``<int>``."""
    return typer.Option(default, flag, help=help, parser=strict_int, metavar=INT)


ROBOT_HELP = (
    "Robot: a .yaml spec, a .urdf, .xml (MJCF) or .xacro file, - (a URDF or MJCF on "
    "standard input), a built-in spec name, or an example-robot-data name (default: "
    "the built-in planar 2R, l1 = l2 = 1)."
)


# Shared option definitions (typer reads the defaults as declarations).
RobotArg = typer.Argument(None, help=ROBOT_HELP, show_default=False)
XacroArgOpt = typer.Option(
    None,
    "--xacro-arg",
    help="A xacro argument NAME:=VALUE for a .xacro ROBOT (repeatable).",
    show_default=False,
)
PackagePathOpt = typer.Option(
    None,
    "--package-path",
    help="NAME=DIR: where ROS package NAME is, for $(find NAME) in a xacro ROBOT "
    "(repeatable; then $ROS_PACKAGE_PATH and $AMENT_PREFIX_PATH/share/NAME).",
    show_default=False,
)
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
ScaleOpt = number(
    None,
    "--length-scale",
    help="Length per radian, in the robot's own length unit (m, or mm for a mm spec), "
    "used to make linear rows unit-free (default: the arm's reach).",
)
TolOpt = number(
    DEFAULT_TOL, "--tol", help="Relative rank tolerance: σ_i counts when σ_i > tol·max(σ_max, 1)."
)
KappaOpt = number(
    DEFAULT_KAPPA,
    "--kappa",
    help="Condition number above which pseudoinverse IK is flagged ill-conditioned.",
)
EulerOpt = typer.Option(
    DEFAULT_EULER,
    "--euler",
    help="Euler convention for the gimbal-lock check (XYZ…ZYX, XYX…ZYZ; lower case = extrinsic).",
)
GimbalOpt = number(
    DEFAULT_GIMBAL_TOL, "--gimbal-tol", help="Gimbal lock when |det T| is below this."
)
JsonOpt = typer.Option(False, "--json", help="Print one JSON object instead of tables.")
WithTorsoOpt = typer.Option(
    False,
    "--with-torso",
    help="Move the chain an arm shares with another limb (a torso) too; held by default.",
)
FailOpt = typer.Option(
    None,
    "--fail-on",
    help="Exit 1 when met: singular, ill-conditioned, gimbal-lock (comma-separated).",
)
DegOpt = typer.Option(False, "--deg", help="Joint values in degrees (revolute joints).")


def source(robot: object = RobotArg) -> Any:
    """``ROBOT`` (``robot``; None: the command reads ROBOT itself), ``--xacro-arg``
    and ``--package-path``, as a :class:`~singscan.cli.common.RobotSource`."""
    head = () if robot is None else (Field("robot", str | None, robot),)
    return Bundle(
        RobotSource,
        (
            *head,
            Field("xacro_arg", list[str] | None, XacroArgOpt, "xacro_args"),
            Field("package_path", list[str] | None, PackagePathOpt, "package_paths"),
        ),
    )


def chain(
    frame: object = FrameOpt,
    torso: bool = True,
    task: bool = True,
    joints: bool = True,
    scale: bool = True,
) -> Any:
    """``--frame`` (or the command's own ``frame``), ``--limb`` and those of
    ``--with-torso``, ``--task``, ``--joints``, ``--length-scale`` asked for, in
    that order, as a :class:`~singscan.cli.common.ChainOptions`."""
    fields = [
        (True, Field("frame", str | None, frame)),
        (True, Field("limb", str | None, LimbOpt)),
        (torso, Field("with_torso", bool, WithTorsoOpt)),
        (task, Field("task", str | None, TaskOpt)),
        (joints, Field("joints", str | None, JointsOpt)),
        (scale, Field("length_scale", float | None, ScaleOpt)),
    ]
    return Bundle(ChainOptions, tuple(f for wanted, f in fields if wanted))


# Typed Any, as typer.Option is: a stand-in default of the type of what it builds.

#: ``ROBOT``, ``--xacro-arg``, ``--package-path``.
SOURCE: Any = source()
#: Every option of the chain.
CHAIN: Any = chain()
#: ``--tol``, ``--kappa``, ``--euler``, ``--gimbal-tol``.
SETTINGS: Any = Bundle(
    SettingsOptions,
    (
        Field("tol", float, TolOpt),
        Field("kappa", float, KappaOpt),
        Field("euler", str, EulerOpt),
        Field("gimbal_tol", float, GimbalOpt),
    ),
)

# Options of `sweep` (--q also of `plot`).
MethodOpt = typer.Option(
    None,
    "--method",
    help="grid, random or sobol (default: sobol; grid when only --grid is given).",
)
SweepSamplesOpt = typer.Option(
    None, "--samples", help="Total samples (default: 101 per joint on grids, 100000 otherwise)."
)
SweepGridOpt = typer.Option(
    None, "--grid", help="Grid points per joint: one value, or one per moving joint."
)
SeedOpt = integer(0, "--seed", help="Same seed, same samples, same results.")
StructureOpt = typer.Option(
    False,
    "--structure",
    help="Also say per family whether the singular set and its class are structural "
    "(they survive a 1e-3 change of the link lengths and offsets) or accidental.",
)
TiltOpt = typer.Option(
    False,
    "--tilt",
    help="Also say per family whether the singular set survives tilting every joint "
    "axis by 1e-3 rad (families that exist only because axes are exactly parallel or "
    "intersecting do not).",
)
BandOpt = number(
    DEFAULT_BAND,
    "--band",
    help="Samples with σ_min/σ_max below this are refined onto the singular set.",
)
ClassifyMaxOpt = integer(
    DEFAULT_CLASSIFY_MAX,
    "--classify-max",
    help="Classify at most this many family points in all (each costs a reachability "
    "probe); past it every family gets its first points first, and JSON says "
    "summary.classification_cut.",
)
WorkersOpt = typer.Option(
    "1",
    "--workers",
    help="Processes: a positive integer, or auto: for the chunks, as many cores as pay "
    "off for the sample count (1 for small sweeps); for the family classification, all "
    "cores once it has 8 points or more.",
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
    None, "--grid", help=f"Grid points per swept joint (default {DEFAULT_MAP_GRID} for two joints)."
)
PlotSamplesOpt = typer.Option(
    None,
    "--samples",
    help="Sobol samples of a workspace map over more than two joints "
    f"(default {DEFAULT_MAP_SAMPLES}).",
)
MetricOpt = typer.Option(
    "ratio",
    "--metric",
    help="Colour by ratio (log10 σ_min/σ_max), manipulability or condition (log10 κ).",
)
KindOpt = typer.Option(
    None,
    "--kind",
    help="joint, workspace or both (default: both for two joints, else the workspace); "
    "posture: the arm at --q as a 3-D stick figure, its lost direction and self-motion.",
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
DpiOpt = number(
    float(DEFAULT_DPI),
    "--dpi",
    help="Pixels per inch: scales the default size; with --size, it scales the text.",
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
StepOpt = number(
    DEFAULT_STEP,
    "--step",
    help="Largest joint move (rad, or m) between checked points along each straight segment.",
)
MarginOpt = number(
    None,
    "--margin",
    help="Exit 1 when σ_min/σ_max drops below this anywhere on the "
    f"path; also the near-singular threshold (default {NEAR_SINGULAR:g}).",
)
PathDegOpt = typer.Option(False, "--deg", help="Trajectory values in degrees (revolute joints).")
WaypointsOpt = typer.Option(
    False,
    "--waypoints",
    help="Also report every waypoint analysed (a table, or `waypoints` in the JSON), "
    "streamed; by default only the summary and the events.",
)
