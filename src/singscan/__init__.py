"""singscan: find and classify the singularities of robot manipulators.

>>> import singscan
>>> robot = singscan.load_robot()            # built-in planar 2R
>>> singscan.analyze(robot, [0.3, 0.0]).classification.kind
'boundary'

Every command of the CLI has its Python counterpart here: ``check`` is
:func:`analyze`, ``sweep`` is :func:`make_plan` + :func:`run_sweep`, ``path``
is :func:`check_path` (:func:`read_trajectory` for files), ``plot`` is
:func:`plan_maps` + :func:`run_sweep` + :func:`singscan.plot.draw.plot_maps`,
``info`` is :func:`info_json`, and :func:`dumps` prints what ``--json`` prints.
A robot with several limbs is :func:`load_limbs` + :func:`sweep_limbs` (``sweep``)
or :func:`singscan.report.limbs.info_limbs_json` (``info``).
The distance to the nearest singularity of ``check`` is
:func:`singscan.clearance.distance.clearance` (``path``'s:
:func:`singscan.path.clearance.path_clearance`),
``check --q-file`` is :func:`singscan.clearance.poses.check_poses`, ``servo-thresholds`` is
:func:`singscan.clearance.servo.servo_thresholds` and ``report`` is
:func:`singscan.report.html.build_report`.
"""

# The names below are imported on first use (PEP 562): `import singscan` (and
# the CLI's --help) then costs no numpy or Pinocchio.  Type checkers and the API
# reference read the TYPE_CHECKING block; `TYPE_CHECKING = False` rather than
# typing's, whose import would cost a few ms before the CLI can install its
# interrupt handlers.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from singscan.classify.analysis import Analysis, Settings, analyze, generic_rank
    from singscan.engines.driver import run_sweep
    from singscan.engines.multilimb import LimbSweeps, sweep_limbs
    from singscan.exceptions import SingscanError
    from singscan.model.builders import build_robot
    from singscan.model.loading import available_robots, load_limbs, load_robot
    from singscan.model.robot import Robot
    from singscan.path.check import PathResult, check_path
    from singscan.plot.plan import plan_maps
    from singscan.report import dumps, info_json, write_samples
    from singscan.sampling.plan import Plan, make_plan
    from singscan.sweep.result import SweepResult, SweepSettings
    from singscan.trajectory.waypoints import Trajectory, read_trajectory
    from singscan.version import __version__

from singscan._util.moved import install as _install_moved  # noqa: E402 (after the lazy names' list)
from singscan._util.moved import served as _served  # noqa: E402

_install_moved()  # the 0.1.0 module paths, for one release

#: The module that defines each name of :data:`__all__`.
_HOMES = {
    "Analysis": "singscan.classify.analysis",
    "Settings": "singscan.classify.analysis",
    "analyze": "singscan.classify.analysis",
    "generic_rank": "singscan.classify.analysis",
    "build_robot": "singscan.model.builders",
    "SingscanError": "singscan.exceptions",
    "available_robots": "singscan.model.loading",
    "load_limbs": "singscan.model.loading",
    "load_robot": "singscan.model.loading",
    "plan_maps": "singscan.plot.plan",
    "LimbSweeps": "singscan.engines.multilimb",
    "sweep_limbs": "singscan.engines.multilimb",
    "PathResult": "singscan.path.check",
    "check_path": "singscan.path.check",
    "dumps": "singscan.report",
    "info_json": "singscan.report",
    "write_samples": "singscan.report",
    "Robot": "singscan.model.robot",
    "Plan": "singscan.sampling.plan",
    "make_plan": "singscan.sampling.plan",
    "SweepResult": "singscan.sweep.result",
    "SweepSettings": "singscan.sweep.result",
    "run_sweep": "singscan.engines.driver",
    "Trajectory": "singscan.trajectory.waypoints",
    "read_trajectory": "singscan.trajectory.waypoints",
    "__version__": "singscan.version",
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


__getattr__ = _served(__name__, _HOMES)  # each name imported on first use (PEP 562)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
