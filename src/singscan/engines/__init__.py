"""Where a sweep's chunks run: the one driver, the local pool, Dask, checkpoints, shards, several
limbs.

``singscan.engines`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.engines`` held as a module.
_HOMES = {
    "DaskEngine": "singscan.engines.driver",
    "Engine": "singscan.engines.driver",
    "INSTALL_HINT": "singscan.engines.driver",
    "LocalEngine": "singscan.engines.driver",
    "Progress": "singscan.engines.driver",
    "TASK_SAMPLES": "singscan.engines.driver",
    "WORKER_PRELOAD": "singscan.engines.driver",
    "batches": "singscan.engines.driver",
    "open_engine": "singscan.engines.driver",
    "run_chunks": "singscan.engines.driver",
    "run_sweep": "singscan.engines.driver",
    "sweep_on": "singscan.engines.driver",
}

__getattr__ = served(__name__, _HOMES)
