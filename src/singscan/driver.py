"""The sweep driver: one route from a plan to a :class:`~singscan.sweep_result.SweepResult`.

Every sweep — this process, ``--workers N`` local processes, a Dask cluster
(``--scheduler``), resumed from a ``--checkpoint`` — runs the same way: the
sweep's :class:`~singscan.tasks.SweepTask` is mapped over its chunks by an
engine (:mod:`singscan.engines`: a local pool of its own unless one is given),
the chunk results are merged into a :class:`~singscan.tally.Tally` (order does
not matter; a sample sink gets them in sample order, from an ordered pool),
and :func:`singscan.aggregation.aggregate` groups and classifies the families,
sharing the classification out over a :class:`~singscan.pools.ClassifyPool`
it is handed.  The result never depends on the engine or the worker counts.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

from .aggregation import aggregate
from .analysis import Settings, generic_rank
from .checkpoint import Checkpoint
from .engines import Engine, LocalEngine, open_engine, run_chunks
from .exceptions import OptionError
from .kernels import backend_for
from .pools import ClassifyPool
from .robot import Robot
from .sampling import Plan
from .signals import run_held
from .sweep_result import SampleSink, SweepResult, SweepSettings
from .tally import Tally
from .tasks import SweepTask, make_task
from .workers import plan_workers


def run_sweep(
    robot: Robot,
    plan: Plan,
    settings: Settings | None = None,
    sweep: SweepSettings | None = None,
    workers: int | str = 1,
    progress: Callable[[int, int], None] | None = None,
    sink: SampleSink | None = None,
    classify_workers: int | None = None,
    *,
    engine: Engine | None = None,
    scheduler: str | None = None,
    checkpoint_dir: str | None = None,
) -> SweepResult:
    """Cover joint space, measure every sample and find the singular families.

    Ctrl-C (KeyboardInterrupt, raised in the calling thread) stops the sweep
    and returns what was covered, marked ``partial``, promptly: its families
    are grouped but not classified (``unclassified``, ``classification_cut``),
    also when it arrives while a finished sweep's families are classified; the
    result never depends on ``workers`` nor on the engine.

    Args:
        robot: the robot.
        plan: the coverage (:func:`singscan.sampling.make_plan`).
        settings: rank tolerance, κ threshold, Euler convention, gimbal tolerance, probe.
        sweep: band threshold on σ_min/σ_max, refinement and classification
            budgets, whether per-sample arrays are kept.
        workers: processes evaluating chunks (≥ 1), or ``"auto"``
            (:func:`singscan.workers.plan_workers`: as many as pay off for the
            sweep's size, and the usable cores for its family classification).
            Ignored for the chunks when ``engine`` or ``scheduler`` is given.
        progress: called with (chunks done, chunks in all) as chunks finish.
        sink: receives each chunk's per-sample arrays as it finishes, in sample
            order (:class:`singscan.samples_file.SampleWriter` for ``--out``);
            they are kept in memory as well only with ``sweep.keep_samples``.
            Needs every chunk computed here, in order: not with a checkpoint,
            nor on an engine that delivers out of order (Dask).
        classify_workers: processes that may share the family classification
            (forked helpers only when there are enough points); default: as
            ``workers`` decides, or the engine's workers.
        engine: run the chunks there (:func:`singscan.engines.open_engine`);
            the caller keeps it open.  Default: a local pool of ``workers``
            processes, or ``scheduler``'s, started and stopped here.
        scheduler: a Dask scheduler address or ``local:N`` (``--scheduler``),
            when no ``engine`` is given.
        checkpoint_dir: resume from and write every finished chunk to this
            directory (:class:`singscan.checkpoint.Checkpoint`).

    Returns:
        The :class:`SweepResult` (counts, statistics, families, worst samples).

    Raises:
        OptionError: a bad ``workers``; a checkpoint of another robot, plan or
            settings; a ``sink`` with a checkpoint or an unordered engine.
        SchedulerError, MissingExtraError: ``scheduler`` cannot be used.
    """
    settings = settings or Settings()
    sweep = sweep or SweepSettings()
    if sink is not None and checkpoint_dir is not None:
        raise OptionError("a sample sink needs every chunk computed: not with a checkpoint")
    if sink is not None and engine is not None and not getattr(engine, "ordered", False):
        raise OptionError("a sample sink needs an engine that delivers chunks in order")
    # With a sink the chunks produce their arrays; the tally keeps them only if asked.
    chunks_sweep = replace(sweep, keep_samples=True) if sink is not None else sweep

    def prelude() -> tuple[SweepTask, int, int | None]:
        # One backend for the whole sweep, from its size (never from the chunk
        # or the worker), so that the result does not depend on how it ran.
        s = replace(settings, backend=backend_for(settings.backend, plan.total))
        n, share = plan_workers(workers, plan.total, s.backend, plan.chunk)
        return make_task(robot, plan, s, chunks_sweep, generic_rank(robot, s.tol)), n, share

    t0 = time.perf_counter()
    # Choosing the backend loads compiled code (~1 s): an interrupt meanwhile
    # waits for it, then the sweep reports, partial, with nothing covered.
    (task, chunk_workers, share), stopped = run_held(prelude)
    checkpoint = Checkpoint(checkpoint_dir, task) if checkpoint_dir else None
    tally = Tally(sweep.keep_samples, sink)
    own = engine is None
    dask = scheduler is not None and bool(scheduler.strip())
    if own and dask and sink is not None:
        raise OptionError("a sample sink needs chunks in order: not on a Dask scheduler")
    if engine is None:
        if dask and not stopped:
            engine = open_engine(scheduler)
        else:  # no process starts before the first batch
            engine = LocalEngine(chunk_workers, ordered=sink is not None)
    try:
        if stopped:
            partial = True
        else:
            tally, partial = run_chunks(robot, task, engine, None, checkpoint, progress, tally)
    finally:
        if own:
            engine.close()
    elapsed = time.perf_counter() - t0
    if classify_workers is None:
        classify_workers = engine.workers if share is None else share
    pool = ClassifyPool(classify_workers) if classify_workers > 1 else None
    return aggregate(robot, task, tally, elapsed, partial, engine.workers, pool)
