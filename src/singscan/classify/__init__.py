"""One configuration: its classification (regular, boundary, interior) and its complete analysis.

``singscan.classify`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.classify`` held as a module.
_HOMES = {
    "BATCH_POINTS": "singscan.classify.classification",
    "Classification": "singscan.classify.classification",
    "NEARBY_STEP": "singscan.classify.classification",
    "Side": "singscan.classify.classification",
    "Tested": "singscan.classify.classification",
    "classify": "singscan.classify.classification",
    "classify_many": "singscan.classify.classification",
    "lost_directions": "singscan.classify.classification",
    "probe_epsilon": "singscan.classify.classification",
}

__getattr__ = served(__name__, _HOMES)
