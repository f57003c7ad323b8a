"""The mathematics of a sweep (no processes): chunks, tasks, running totals, the aggregation, the
per-sample file.

``singscan.sweep`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.sweep`` held as a module.
_HOMES = {
    "ChunkResult": "singscan.sweep.result",
    "DEFAULT_BAND": "singscan.sweep.result",
    "DEFAULT_CLASSIFY_MAX": "singscan.sweep.result",
    "DEFAULT_CLASSIFY_PER_FAMILY": "singscan.sweep.result",
    "DEFAULT_REFINE_MAX": "singscan.sweep.result",
    "HIST_EDGES": "singscan.sweep.result",
    "MAX_BATCH": "singscan.engines.workers",
    "POOL_START": "singscan.engines.workers",
    "REFINE_COST": "singscan.engines.workers",
    "SampleSink": "singscan.sweep.result",
    "SweepResult": "singscan.sweep.result",
    "SweepSettings": "singscan.sweep.result",
    "WORKER_RATE": "singscan.engines.workers",
    "WORST": "singscan.sweep.result",
    "auto_workers": "singscan.engines.workers",
    "plan_workers": "singscan.engines.workers",
    "resolve_workers": "singscan.engines.workers",
    "run_chunk": "singscan.sweep.chunk",
    "schedule": "singscan.engines.workers",
}

__getattr__ = served(__name__, _HOMES)
