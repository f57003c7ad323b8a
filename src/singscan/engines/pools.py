"""Local process pools: the one way singscan starts, feeds and stops worker processes.

Two pools share it: the chunk pool of :class:`singscan.engines.driver.LocalEngine`
and the classification pool :class:`ClassifyPool`, which the sweep driver
(:func:`singscan.engines.driver.run_sweep`) builds and hands to the aggregation.  Both

* choose the start method in one place (:func:`singscan.engines.workers.start_method`:
  ``fork`` where the platform has it, so that workers inherit the loaded robot and its
  compiled kernels, else ``spawn``);
* are built inside ``singscan._util.signals.held`` and start each worker with
  ``singscan._util.signals.worker_init`` (its own process group, SIGINT
  ignored): a signal to the command's group reaches only singscan;
* are stopped by ``singscan._util.signals.teardown``; an interrupt that arrives
  while the workers stop is recorded (:attr:`LocalPool.interrupted`) and
  reported by the caller, never lost.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from singscan._util.signals import held, teardown, worker_init
from singscan.classify.classification import (
    Classification,
    ProbeSettings,
    probe_many,
    recall,
    remember,
)
from singscan.engines.workers import cores, start_method
from singscan.model.robot import Robot

#: Points to classify below which a sweep with several workers still classifies
#: in this process alone (a forked helper costs ~20 ms; a point's probe ~10 ms).
SHARED_CLASSIFY_MIN = 8

Point = tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]


class LocalPool:
    """A pool of local worker processes, started on demand and stopped by :meth:`close`.

    Attributes:
        workers: worker processes asked for (≥ 1).
        interrupted: whether an interrupt arrived while the workers were last
            stopped (recorded, not raised: see ``singscan._util.signals.teardown``).
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.interrupted = False
        self._pool: Any = None

    def start(
        self,
        processes: int,
        initializer: Callable[..., None],
        initargs: tuple[Any, ...],
        method: str | None = None,
    ) -> Any:
        """Start ``processes`` workers, each running ``initializer(*initargs)`` first."""
        self.interrupted = False
        # An interrupt is held until the pool exists (see singscan._util.signals).
        with held():
            self._pool = mp.get_context(method or start_method()).Pool(
                processes, initializer=initializer, initargs=initargs
            )
        return self._pool

    def close(self) -> None:
        """Stop the worker processes, if any are running."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            self.interrupted = teardown(pool) or self.interrupted

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- helpers that work for one robot ------------------------------------------------
#: The robot of a helper process (set once, in the helper only).
_HELPER_ROBOT: list[Robot] = []


def helper_init(robot: Robot) -> None:
    """Initializer of a forked helper that works for ``robot``: its signals
    (``singscan._util.signals.worker_init``) and the robot, which arrives with
    the process (and what was built of its kernels), not pickled."""
    worker_init()
    _HELPER_ROBOT[:] = [robot]


def helper_robot() -> Robot:
    """The robot of this helper process (:func:`helper_init`)."""
    return _HELPER_ROBOT[0]


# -- the classification pool --------------------------------------------------------
def _classify_part(points: list[Point], rg: int, probe: ProbeSettings) -> list[Classification]:
    return probe_many(helper_robot(), points, rg, probe)


class ClassifyPool(LocalPool):
    """:func:`singscan.classify.classification.classify_many`, with the points shared out among
    up to ``workers`` processes (this one and forked helpers) when there are
    enough of them (:data:`SHARED_CLASSIFY_MIN`).

    A point's classification does not depend on the points classified with it
    (``classify_many``'s rows never interact), so the results are those of one
    process.  The points are dealt out in turn (point i to process i mod w):
    neighbours in the list (a family's picks) cost alike, so the shares do too.
    Helpers are forked for one call and stopped at its end (a spawned helper
    would cost more than it saves: only ``fork`` shares the work).

    Args:
        workers: processes that may share a call (≥ 1); 1 classifies here only.
    """

    def __call__(
        self, robot: Robot, points: Sequence[Point], rg: int, probe: ProbeSettings
    ) -> list[Classification]:
        # The verdicts known already (regular points, the on-disk cache) are
        # read here; only the others are probed, and shared out.
        known, keys = recall(robot, points, rg, probe)
        todo = [i for i, c in enumerate(known) if c is None]
        fresh = self._probe(robot, [points[i] for i in todo], rg, probe)
        remember([keys[i] for i in todo], fresh)
        for i, c in zip(todo, fresh):
            known[i] = c
        return known  # type: ignore[return-value]

    def _probe(
        self, robot: Robot, points: Sequence[Point], rg: int, probe: ProbeSettings
    ) -> list[Classification]:
        w = min(self.workers, cores(), len(points) // (SHARED_CLASSIFY_MIN // 2))
        if w < 2 or len(points) < SHARED_CLASSIFY_MIN or start_method() != "fork":
            return probe_many(robot, points, rg, probe)
        parts = [list(points[k::w]) for k in range(w)]
        try:
            pool = self.start(w - 1, helper_init, (robot,), "fork")
            theirs = pool.starmap_async(_classify_part, [(p, rg, probe) for p in parts[1:]])
            results = [probe_many(robot, parts[0], rg, probe), *theirs.get()]
        finally:
            # An interrupt while the helpers stop, every point classified, is
            # recorded (signals.received) and the classes are kept.
            self.close()
        out: list[Classification] = [None] * len(points)  # type: ignore[list-item]
        for k, part in enumerate(results):
            out[k::w] = part
        return out
