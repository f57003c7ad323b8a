"""The singular set: projection onto it, its normal space, families, their certificates, grouping
and structure.

``singscan.singular_set`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.singular_set`` held as a module.
_HOMES = {
    "FD_STEP": "singscan.singular_set.refinement",
    "FIXED_TOL": "singscan.singular_set.refinement",
    "NEWTON_ITERATIONS": "singscan.singular_set.refinement",
    "POLISH_ITERATIONS": "singscan.singular_set.refinement",
    "POLISH_RATIO": "singscan.singular_set.refinement",
    "PROJECT_DONE": "singscan.singular_set.refinement",
    "PROJECT_ITERATIONS": "singscan.singular_set.refinement",
    "PROJECT_STEP": "singscan.singular_set.refinement",
    "Refined": "singscan.singular_set.refinement",
    "along_one_axis": "singscan.singular_set.refinement",
    "normal_magnitudes": "singscan.singular_set.refinement",
    "normals": "singscan.singular_set.refinement",
    "project_along": "singscan.singular_set.refinement",
    "ratio_and_sigma": "singscan.singular_set.refinement",
    "refine": "singscan.singular_set.refinement",
    "refine_many": "singscan.singular_set.refinement",
}

__getattr__ = served(__name__, _HOMES)
