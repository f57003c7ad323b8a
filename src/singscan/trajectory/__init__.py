"""Joint trajectories: waypoints in memory or read from CSV, JSON and YAML files.

``singscan.trajectory`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.trajectory`` held as a module.
_HOMES = {
    "FORMATS": "singscan.trajectory.waypoints",
    "MAPPING_KEYS": "singscan.trajectory.waypoints",
    "MAX_DOCUMENT_BYTES": "singscan.trajectory.waypoints",
    "Trajectory": "singscan.trajectory.waypoints",
    "from_table": "singscan.trajectory.waypoints",
    "open_trajectory": "singscan.trajectory.waypoints",
    "read_trajectory": "singscan.trajectory.waypoints",
}

__getattr__ = served(__name__, _HOMES)
