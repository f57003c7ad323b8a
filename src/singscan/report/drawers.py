"""Drawing helpers of a report: forked processes that import matplotlib while the
report's sweep runs.

A report draws its pictures after its sweep, and importing matplotlib and
starting its fonts costs ~0.4 s of one core.  Helpers forked *before* the
sweep pay that on the other cores while this process sweeps; when the
families are known, the pictures are shared out among them.  Each picture is
a function of its job alone, so a helper draws the bytes this process would.

Helpers are started with the project's one pool (:class:`singscan.engines.pools.LocalPool`:
their own process group, SIGINT ignored, stopped by ``teardown``) and only
with ``fork`` and at least two cores; otherwise every job runs here, in order.
"""

from __future__ import annotations

import io
import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from singscan.engines.pools import LocalPool, helper_init, helper_robot
from singscan.engines.workers import cores, start_method
from singscan.model.robot import Robot

A = TypeVar("A")
R = TypeVar("R")


def _warm() -> None:
    """Import matplotlib and draw one empty PNG (fonts and the Agg canvas loaded)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1), dpi=10)
    fig.add_subplot().set_xlabel("0", fontsize=7)
    fig.savefig(io.BytesIO(), format="png")


def _helper_init(robot: Robot, gate: Any) -> None:
    helper_init(robot)
    # At most cores - 1 helpers import at once: the sweep they wait for keeps
    # its core (one helper per core would otherwise take CPU from it).
    with gate:
        try:
            _warm()
        except Exception:  # noqa: BLE001
            # Only a head start: a failing initializer would make the pool
            # restart the helper for ever.  A job that needs matplotlib says why.
            pass


def _helper_call(task: tuple[Callable[[Robot, Any], Any], Any]) -> Any:
    fn, arg = task
    return fn(helper_robot(), arg)


class Drawers:
    """Forked helpers that run ``fn(robot, job)`` for a report's pictures.

    Start them (:meth:`start`) before the work whose results they will draw,
    give them the jobs (:meth:`map`), stop them (:meth:`close`, or use the
    object as a context manager).

    Args:
        robot: the robot every job is drawn for (inherited by the helpers).
        workers: helper processes (default: one per core); fewer than 2, or a
            platform without ``fork``, runs every job in this process.

    Attributes:
        interrupted: an interrupt arrived while the helpers were stopped
            (recorded, not raised: see ``singscan._util.signals.teardown``).
    """

    def __init__(self, robot: Robot, workers: int | None = None) -> None:
        self.robot = robot
        self.workers = cores() if workers is None else workers
        self._pool = LocalPool(self.workers)
        self._helpers: Any = None

    @property
    def interrupted(self) -> bool:
        return self._pool.interrupted

    def start(self) -> Drawers:
        """Fork the helpers (each imports matplotlib at once), if they help.

        Build the robot's kernels (:func:`singscan.kernels.prepare`) first: the
        helpers then inherit them, and compute with what this process uses.
        """
        if self._helpers is None and self.workers >= 2 and start_method() == "fork":
            gate = mp.get_context("fork").Semaphore(max(1, cores() - 1))
            self._helpers = self._pool.start(self.workers, _helper_init, (self.robot, gate), "fork")
        return self

    def map(self, fn: Callable[[Robot, A], R], jobs: Sequence[A]) -> list[R]:
        """``fn(robot, job)`` of every job, in order: in the helpers, one job at a
        time as each finishes its last (the jobs cost alike), or here.

        Args:
            fn: a module-level function (sent to the helpers by name).
            jobs: its arguments (picklable).

        Returns:
            The results, in the order of ``jobs``.
        """
        if self._helpers is None or len(jobs) < 2:
            return [fn(self.robot, job) for job in jobs]
        out: list[R] = self._helpers.map(_helper_call, [(fn, job) for job in jobs], chunksize=1)
        return out

    def close(self) -> None:
        """Stop the helpers, if any are running."""
        self._helpers = None
        self._pool.close()

    def __enter__(self) -> Drawers:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
