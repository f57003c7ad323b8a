"""singscan: find and classify the singularities of robot manipulators.

>>> import singscan
>>> robot = singscan.load_robot()            # built-in planar 2R
>>> singscan.analyze(robot, [0.3, 0.0]).classification.kind
'boundary'

Every command of the CLI has its Python counterpart here: ``check`` is
:func:`analyze`, ``sweep`` is :func:`make_plan` + :func:`run_sweep`, ``path``
is :func:`check_path` (:func:`read_trajectory` for files), ``plot`` is
:func:`plan_maps` + :func:`run_sweep` + :func:`singscan.plot.plot_maps`,
``info`` is :func:`info_json`, and :func:`dumps` prints what ``--json`` prints.
A robot with several limbs is :func:`load_limbs` + :func:`sweep_limbs` (``sweep``)
or :func:`singscan.limb_report.info_limbs_json` (``info``).
The distance to the nearest singularity of ``check`` is
:func:`singscan.distance.clearance` (``path``'s: :func:`singscan.path_clearance.path_clearance`),
``check --q-file`` is :func:`singscan.poses.check_poses`, ``servo-thresholds`` is
:func:`singscan.servo.servo_thresholds` and ``report`` is
:func:`singscan.html_report.build_report`.
"""

# The names below are imported on first use (PEP 562): `import singscan` (and
# the CLI's --help) then costs no numpy or Pinocchio.  Type checkers and the API
# reference read the TYPE_CHECKING block; `TYPE_CHECKING = False` rather than
# typing's, whose import would cost a few ms before the CLI can install its
# interrupt handlers.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from .analysis import Analysis, Settings, analyze, generic_rank
    from .builders import build_robot
    from .engines import run_sweep
    from .exceptions import SingscanError
    from .loading import available_robots, load_limbs, load_robot
    from .maps import plan_maps
    from .multilimb import LimbSweeps, sweep_limbs
    from .path import PathResult, check_path
    from .report import dumps, info_json, write_samples
    from .robot import Robot
    from .sampling import Plan, make_plan
    from .sweep import SweepResult, SweepSettings
    from .trajectory import Trajectory, read_trajectory
    from .version import __version__

#: The module that defines each name of :data:`__all__`.
_HOMES = {
    "Analysis": "analysis",
    "Settings": "analysis",
    "analyze": "analysis",
    "generic_rank": "analysis",
    "build_robot": "builders",
    "SingscanError": "exceptions",
    "available_robots": "loading",
    "load_limbs": "loading",
    "load_robot": "loading",
    "plan_maps": "maps",
    "LimbSweeps": "multilimb",
    "sweep_limbs": "multilimb",
    "PathResult": "path",
    "check_path": "path",
    "dumps": "report",
    "info_json": "report",
    "write_samples": "report",
    "Robot": "robot",
    "Plan": "sampling",
    "make_plan": "sampling",
    "SweepResult": "sweep",
    "SweepSettings": "sweep",
    "run_sweep": "engines",
    "Trajectory": "trajectory",
    "read_trajectory": "trajectory",
    "__version__": "version",
}

__all__ = [
    "Analysis",
    "LimbSweeps",
    "PathResult",
    "Plan",
    "Robot",
    "Settings",
    "SingscanError",
    "SweepResult",
    "SweepSettings",
    "Trajectory",
    "analyze",
    "available_robots",
    "build_robot",
    "check_path",
    "dumps",
    "generic_rank",
    "info_json",
    "load_limbs",
    "load_robot",
    "make_plan",
    "plan_maps",
    "read_trajectory",
    "run_sweep",
    "sweep_limbs",
    "write_samples",
    "__version__",
]


def __getattr__(name: str) -> object:
    """Import the module that defines ``name`` on first use (PEP 562)."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value  # later lookups do not come back here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
