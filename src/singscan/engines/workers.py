"""How many worker processes a sweep uses, and how its chunks are dealt out to them.

``--workers auto`` is decided from a cost model of the sweep (:func:`auto_workers`,
constants measured by ``bench/startup.py`` and ``bench/sweep_throughput.py``),
never from a guess; :func:`schedule` cuts the chunks into the batches workers
take, few messages while there is much left and single chunks at the end.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from singscan.exceptions import OptionError
from singscan.kernels import backend_for

#: Chunks a worker sends back in one message at most.  A multiprocessing pool's
#: worker-handler thread wakes for every message and polls until the result
#: thread has read it (CPU the parent takes from the workers): a few hundred
#: 16 k-sample messages cost it ~0.1 s idle, up to ~1 s on a loaded machine.
MAX_BATCH = 8


def schedule(indices: Sequence[int], workers: int, most: int = MAX_BATCH) -> list[list[int]]:
    """Chunk indices in consecutive batches for ``workers`` processes, guided:
    each batch is a quarter of the remaining chunks' share per worker, between
    1 and ``most`` chunks, so that batches are large while there is much left
    and single chunks at the end (the workers finish within one chunk).

    Args:
        indices: the chunks to run, in order.
        workers: processes taking batches (≥ 1).
        most: chunks per batch at most (≥ 1).

    Returns:
        The batches; concatenated, ``indices``.
    """
    out: list[list[int]] = []
    i, n = 0, len(indices)
    while i < n:
        k = max(1, min(most, (n - i) // (4 * max(1, workers))))
        out.append(list(indices[i : i + k]))
        i += k
    return out


#: Seconds to start a pool of worker processes, get their first result and
#: stop them, per worker (bench/startup.py measures the start): forked workers
#: inherit the loaded code; spawned ones import singscan (and numba) themselves.
POOL_START = {"fork": 0.04, "spawn": 1.2}
#: Configurations per second one worker evaluates (kernel, sampling and the
#: per-sample statistics), by backend; bench/sweep_throughput.py measures it.
WORKER_RATE = {"numba": 1.3e6, "numpy": 3.3e5, "pinocchio": 1.5e5}
#: Seconds one worker spends refining a sweep's band samples onto the singular
#: set at the default budget (``DEFAULT_REFINE_MAX`` points, shared out over
#: the chunks), by backend: the CPU of a 10⁵-sample UR5 sweep's chunks less its
#: share of the rate above.
REFINE_COST = {"numba": 0.2, "numpy": 0.3, "pinocchio": 0.3}


def start_method() -> str:
    """How worker processes start: ``"fork"`` where the platform can fork (a
    worker inherits the loaded robot and its compiled kernels), else ``"spawn"``."""
    import multiprocessing as mp

    return "fork" if "fork" in mp.get_all_start_methods() else "spawn"


def cores() -> int:
    """The processors this process may run on (its CPU affinity), at least 1."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def auto_workers(
    samples: int, backend: str, cores: int, start_method: str = "fork", chunk: int = 16_384
) -> int:
    """The number of workers that sweeps ``samples`` configurations fastest.

    One worker evaluates the sweep's chunks in ``t₁ = R + samples / r``
    (``r``: :data:`WORKER_RATE`, ``R``: :data:`REFINE_COST`); ``w`` workers
    share its ``k = ⌈samples / chunk⌉`` chunks, the busiest taking ``⌈k / w⌉``
    whole ones (that share of the work, at most all of it), and each costs
    ``c`` to start (:data:`POOL_START`):
    ``t_w = t₁ min(1, ⌈k / w⌉ chunk / samples) + w c``.  More workers are used
    only where they save at least 10 % of ``t₁``.

    Args:
        samples: configurations in the sweep (≥ 0).
        backend: ``numba``, ``numpy`` or ``pinocchio``.
        cores: processors available (≥ 1).
        start_method: ``fork`` or ``spawn``.
        chunk: samples per chunk (``Plan.chunk``).

    Returns:
        A worker count in ``[1, cores]``.
    """
    if samples <= 0:
        return 1
    key = backend if backend in WORKER_RATE else "numpy"
    serial = REFINE_COST[key] + samples / WORKER_RATE[key]
    cost = POOL_START.get(start_method, POOL_START["spawn"])
    k = -(-samples // max(1, chunk))
    best, best_time = 1, serial
    for w in range(2, min(max(1, cores), k) + 1):
        t = serial * min(1.0, -(-k // w) * chunk / samples) + w * cost
        if t < best_time and t < 0.9 * serial:
            best, best_time = w, t
    return best


def resolve_workers(
    value: str | int | None,
    samples: int | None = None,
    backend: str | None = None,
    chunk: int = 16_384,
) -> int:
    """The number of worker processes.

    Args:
        value: a positive integer, its text, ``"auto"`` or ``None`` (1).
            ``auto`` is the cores this process may run on, or, when ``samples``
            is given, as many of them as pay off for a sweep of that size
            (:func:`auto_workers`).
        samples: the sweep's configurations, for ``auto``.
        backend: the sweep's backend (as ``Settings.backend``), for ``auto``.
        chunk: the sweep's samples per chunk (``Plan.chunk``), for ``auto``.

    Returns:
        A positive integer.

    Raises:
        OptionError: anything else.
    """
    if value is None:
        return 1
    if isinstance(value, str):
        if value.strip().lower() == "auto":
            if samples is None:
                return cores()
            method = start_method()
            return auto_workers(samples, backend_for(backend, samples), cores(), method, chunk)
        try:
            if not value.strip().isascii():  # int() also reads full-width digits
                raise ValueError(value)
            value = int(value)
        except ValueError:
            raise OptionError(
                f"{{workers}} must be a positive integer or 'auto', got {value!r}",
                parameter="workers",
            ) from None
    if value <= 0:
        raise OptionError(
            f"{{workers}} must be a positive integer or 'auto', got {value!r}", parameter="workers"
        )
    return value


def plan_workers(
    value: str | int | None, samples: int, backend: str | None, chunk: int = 16_384
) -> tuple[int, int | None]:
    """The processes of one sweep: for its chunks, and for its family classification.

    Args:
        value: as :func:`resolve_workers` takes it.
        samples, backend, chunk: the sweep's size, backend and samples per chunk.

    Returns:
        ``(chunk workers, classification processes)``.  For ``auto`` the chunks
        get what pays off for ``samples`` (:func:`auto_workers`) and the
        classification the usable cores (it forks helpers only once it has
        enough points); otherwise both are the count given (``None``: the same).

    Raises:
        OptionError: a value :func:`resolve_workers` refuses.
    """
    if isinstance(value, str) and value.strip().lower() == "auto":
        return resolve_workers(value, samples, backend, chunk), cores()
    return resolve_workers(value), None
