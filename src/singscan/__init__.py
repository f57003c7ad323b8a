"""singscan: find and classify the singularities of robot manipulators.

>>> import singscan
>>> robot = singscan.load_robot()            # built-in planar 2R
>>> singscan.analyze(robot, [0.3, 0.0]).classification.kind
'boundary'
"""

from .analysis import Analysis, Settings, analyze, generic_rank
from .builders import build_robot
from .exceptions import SingscanError
from .loading import available_robots, load_robot
from .robot import Robot

__version__ = "0.1.0"
__all__ = [
    "Analysis",
    "Robot",
    "Settings",
    "SingscanError",
    "analyze",
    "available_robots",
    "build_robot",
    "generic_rank",
    "load_robot",
    "__version__",
]
