"""Coverage of joint space: sampling plans, Sobol points.

``singscan.sampling`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.sampling`` held as a module.
_HOMES = {
    "MAX_GRID_POINTS": "singscan.sampling.plan",
    "METHODS": "singscan.sampling.plan",
    "Plan": "singscan.sampling.plan",
    "TIE": "singscan.sampling.plan",
    "chunk": "singscan.sampling.plan",
    "chunks": "singscan.sampling.plan",
    "grid_minima": "singscan.sampling.plan",
    "make_plan": "singscan.sampling.plan",
}

__getattr__ = served(__name__, _HOMES)
