"""Checking a joint path: waypoints and the segments between them, events, certified clearance,
many trajectories.

``singscan.path`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.path`` held as a module.
_HOMES = {
    "check_path": "singscan.path.check",
    "validate_margin": "singscan.path.check",
    "validate_step": "singscan.path.check",
}

__getattr__ = served(__name__, _HOMES)
