"""Engines and the sweep driver: where a sweep's tasks run, and the one route from a
plan to its :class:`~singscan.sweep.result.SweepResult`.

Every sweep — this process, ``--workers N`` local processes, a Dask cluster
(``--scheduler``), resumed from a ``--checkpoint`` — runs through
:func:`run_sweep`: the sweep's :class:`~singscan.sweep.tasks.SweepTask` is mapped by
an engine over batches of chunk indices (:class:`LocalEngine`: this process or
a :class:`~singscan.engines.pools.LocalPool` of workers, in order when a sample sink
needs it; :class:`DaskEngine`); :func:`run_chunks` merges the results into a
:class:`~singscan.sweep.tally.Tally` (so the order does not matter), writes them to a
checkpoint, reports progress, and on Ctrl-C stops the engine (Dask futures are
cancelled) and returns what was covered; :func:`singscan.sweep.aggregation.aggregate`
then groups and classifies the families, sharing the classification out over
a :class:`~singscan.engines.pools.ClassifyPool` it is handed.  The result never
depends on the engine or the worker counts.

Dask (``pip install 'singscan[distributed]'``) is imported only when a
scheduler is asked for.  Tasks carry the robot's recipe: a worker that dies
has its task re-run elsewhere by the scheduler, with the same result.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import signal
import time
import uuid
from collections.abc import Callable, Generator, Sequence
from dataclasses import replace
from typing import Any, Protocol

from singscan._util.signals import held, received, run_held, worker_init
from singscan.classify.analysis import Settings, generic_rank
from singscan.engines.checkpoint import Checkpoint
from singscan.engines.dask_contact import (
    CONNECT_TIMEOUT,
    SchedulerError,
    probe_scheduler,
    quiet_spawn,
)
from singscan.engines.pools import ClassifyPool, LocalPool
from singscan.engines.workers import plan_workers, schedule
from singscan.exceptions import MissingExtraError, OptionError
from singscan.kernels import backend_for, prepare
from singscan.model.robot import Robot, check_serialisable
from singscan.sampling.plan import Plan
from singscan.sweep.aggregation import aggregate
from singscan.sweep.result import ChunkResult, SampleSink, SweepResult, SweepSettings
from singscan.sweep.tally import Tally
from singscan.sweep.tasks import SweepTask, make_task, remember, run_task

#: Samples per Dask task: ≳ 1 s of work at ~1.6 M samples/s per core, so that the
#: scheduler's few milliseconds per task stay under 1 %.
TASK_SAMPLES = 2**21
INSTALL_HINT = "pip install 'singscan[distributed]'"

Progress = Callable[[int, int], None]


class Engine(Protocol):
    """Runs batches of a task's chunks; yields each batch's results as it completes."""

    workers: int

    def map(
        self, task: SweepTask, batches: list[list[int]]
    ) -> Generator[list[ChunkResult], None, None]: ...

    def close(self) -> None: ...


def batches(indices: Sequence[int], chunk: int, workers: int, task_samples: int) -> list[list[int]]:
    """Group chunk indices into tasks of about ``task_samples`` samples, but
    into at least ``2 × workers`` tasks when there are enough chunks (balance)."""
    if not indices:
        return []
    per = max(1, task_samples // max(1, chunk))
    per = min(per, max(1, math.ceil(len(indices) / (2 * max(1, workers)))))
    return [list(indices[i : i + per]) for i in range(0, len(indices), per)]


# -- local processes ---------------------------------------------------------------
_POOL_TASK: list[SweepTask] = []


def _pool_init(task: SweepTask) -> None:
    # Interrupts are the parent's to handle: it stops the pool and reports what was covered.
    worker_init()
    _POOL_TASK[:] = [task]


def _pool_run(batch: list[int]) -> list[ChunkResult]:
    return run_task(_POOL_TASK[0], batch)


class LocalEngine(LocalPool):
    """This process (``workers=1``) or a pool of local worker processes
    (:class:`singscan.engines.pools.LocalPool`).

    Args:
        workers: processes (≥ 1).
        ordered: deliver the batches in the order given (a sink that takes
            per-sample arrays in sample order needs it); by default as they finish.
    """

    def __init__(self, workers: int = 1, ordered: bool = False) -> None:
        if workers < 1:
            raise OptionError(f"workers must be a positive integer, got {workers!r}")
        super().__init__(workers)
        self.ordered = ordered

    def map(
        self, task: SweepTask, batches: list[list[int]]
    ) -> Generator[list[ChunkResult], None, None]:
        self.interrupted = False
        if self.workers == 1 or len(batches) < 2:
            for b in batches:
                for i in b:  # chunk by chunk: an interrupt loses at most one
                    yield run_task(task, [i])
            return
        # Forked workers inherit the robot (and its kernel) remembered by the caller.
        pool = self.start(self.workers, _pool_init, (task,))
        try:
            run = pool.imap if self.ordered else pool.imap_unordered
            yield from run(_pool_run, batches)
        finally:
            self.close()

    def __enter__(self) -> LocalEngine:
        return self


# -- Dask --------------------------------------------------------------------------
#: A Dask preload (the text of a module: see ``distributed.preloading``) run in
#: each worker process of a ``local:N`` cluster: ``singscan._util.signals.worker_init``.
WORKER_PRELOAD = (
    "import threading\n"
    "from singscan._util.signals import worker_init\n"
    "def dask_setup(worker):\n"
    "    if threading.current_thread() is threading.main_thread():\n"
    "        worker_init()\n"
)


class DaskEngine:
    """A Dask cluster: a running scheduler's address, or ``local:N`` for a
    ``LocalCluster`` of N worker processes started (and stopped) here."""

    def __init__(self, scheduler: str, task_samples: int = TASK_SAMPLES) -> None:
        try:
            import distributed
        except ImportError:
            raise MissingExtraError(
                f"{{scheduler}} needs Dask: {INSTALL_HINT}", parameter="scheduler"
            ) from None
        self.task_samples = task_samples
        self._futures: list[Any] = []
        self._cluster: Any = None
        self._spawn: Callable[[], None] | None = None
        address = scheduler.strip()
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        if address.lower().startswith("local:"):
            n = _positive(address[6:], scheduler)
            # As a local pool's: the cluster starts with interrupts held (its
            # threads, and so the worker processes they start, inherit the
            # block) and each worker leaves interrupts to this process
            # (WORKER_PRELOAD); a signal to the command's group reaches only
            # singscan, which stops the cluster.
            # The workers start ignoring SIGINT (see quiet_spawn): until their
            # preload has run they are still in the command's process group.
            self._spawn = quiet_spawn()
            try:
                with held():
                    self._cluster = distributed.LocalCluster(
                        n_workers=n,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        # Without a dashboard the scheduler still serves its
                        # health routes, on port 8787 by default: a random
                        # local port, not a warning when 8787 is taken.
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                        silence_logs=logging.CRITICAL,
                        preload=[WORKER_PRELOAD],
                    )
                    self.client = distributed.Client(self._cluster)
            except KeyboardInterrupt:
                self.close()
                raise
        else:
            # Dask itself waits for ever for a handshake that does not come (an
            # HTTP server, a silent listener) and trusts the length a stranger
            # announces: what answers is checked first, within seconds.
            probe_scheduler(address)
            try:
                self.client = distributed.Client(address, timeout=CONNECT_TIMEOUT)
            except Exception as exc:  # noqa: BLE001 (whatever the remote end made of it)
                raise SchedulerError(
                    f"cannot reach the Dask scheduler at {address}: "
                    f"{_first_line(exc) or type(exc).__name__}"
                ) from None
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def map(
        self, task: SweepTask, batches: list[list[int]]
    ) -> Generator[list[ChunkResult], None, None]:
        from distributed import KilledWorker, as_completed

        check_serialisable(task.recipe.model)  # before Dask's pickling wraps the refusal
        # Keys name the chunks; the run token keeps a re-run apart from a cancelled one.
        run = f"singscan-{task.fingerprint[:12]}-{uuid.uuid4().hex[:8]}"
        self._futures = [
            self.client.submit(run_task, task, b, key=f"{run}-{b[0]}-{b[-1]}", pure=False)
            for b in batches
        ]
        try:
            for future in as_completed(self._futures):
                try:
                    result = future.result()
                except KilledWorker as exc:
                    raise SchedulerError(
                        f"chunks {future.key.split('-', 3)[-1]} killed every worker that "
                        f"ran them ({_first_line(exc)})"
                    ) from None
                yield result
        finally:
            self.client.cancel(self._futures)
            self._futures = []

    def close(self) -> None:
        """Cancel what is still queued, disconnect, and stop a ``local:N`` cluster."""
        if self._futures:
            self.client.cancel(self._futures)
            self._futures = []
        if getattr(self, "client", None) is not None:
            self.client.close()
        if self._cluster is not None:
            if received() is not None:
                # Interrupted: the workers' running chunks are not waited for
                # (up to seconds each); they die of SIGTERM (see WORKER_PRELOAD).
                for nanny in list(self._cluster.workers.values()):
                    pid = getattr(getattr(nanny, "process", None), "pid", None)
                    if pid:
                        with contextlib.suppress(OSError):
                            os.kill(pid, signal.SIGTERM)
            self._cluster.close()
            self._cluster = None
        if self._spawn is not None:
            self._spawn()
            self._spawn = None

    def __enter__(self) -> DaskEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_engine(scheduler: str | None, workers: int = 1) -> LocalEngine | DaskEngine:
    """The engine for ``--scheduler`` (Dask) or, without it, ``--workers`` local processes.

    Raises:
        MissingExtraError: a scheduler is asked for and Dask is not installed.
        SchedulerError: the scheduler cannot be reached within ``CONNECT_TIMEOUT``.
        OptionError: ``local:N`` with N not a positive integer.
    """
    if scheduler is not None and scheduler.strip():
        return DaskEngine(scheduler)
    return LocalEngine(workers)


def _positive(text: str, scheduler: str) -> int:
    # ASCII digits only: int() also reads full-width and other Unicode digits.
    n = int(text) if re.fullmatch(r"\s*\d+\s*", text, re.ASCII) else 0
    if n < 1:
        raise OptionError(
            f"{{scheduler}} local:N needs a positive N, got {scheduler!r}", parameter="scheduler"
        )
    return n


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [""])[0]


# -- running -----------------------------------------------------------------------
def run_chunks(
    robot: Robot,
    task: SweepTask,
    engine: Engine,
    indices: Sequence[int] | None = None,
    checkpoint: Checkpoint | None = None,
    progress: Progress | None = None,
    tally: Tally | None = None,
) -> tuple[Tally, bool]:
    """Run chunks ``indices`` (default: all) of ``task`` on ``engine``.

    Args:
        robot: the task's robot in this process (reused by local workers).
        task: the sweep's task.
        engine: where to run.
        indices: chunk indices to cover.
        checkpoint: read done chunks from it and write every finished one to it.
        progress: called with (chunks done, chunks to cover).
        tally: merge into this tally (one with a sample sink, say); default a
            new one that keeps per-sample arrays as ``task.sweep`` says.

    Returns:
        The tally of the chunks covered and whether Ctrl-C stopped the run early
        (also when it arrived while the engine's workers stopped).
    """
    todo = list(range(task.plan.chunks) if indices is None else indices)
    if tally is None:
        tally = Tally(task.sweep.keep_samples)
    if checkpoint is not None:
        tally.merge(checkpoint.load(todo))
        todo = [i for i in todo if i not in tally.chunks]
    total = len(todo) + len(tally.chunks)
    if progress:
        progress(len(tally.chunks), total)
    remember(task, robot)
    task_samples = getattr(engine, "task_samples", 0)
    if task_samples:
        work = batches(todo, task.plan.chunk, engine.workers, task_samples)
    elif checkpoint is not None:  # every chunk saved as it finishes: an interrupt loses one
        work = schedule(todo, engine.workers, most=1)
    else:  # local processes: guided batches (few messages, an even finish)
        work = schedule(todo, engine.workers)
    partial = False
    try:
        if isinstance(engine, LocalEngine):
            # Build the kernel (and load compiled code) once, before forking, so
            # that workers inherit it instead of each compiling their own.
            prepare(robot, backend=task.settings.backend)
        with contextlib.closing(engine.map(task, work)) as results:
            for batch in results:
                for r in batch:
                    with held():  # an interrupt cannot count half a chunk
                        tally.add(r)
                        if checkpoint is not None:
                            checkpoint.save(r)
                if progress:
                    progress(len(tally.chunks), total)
    except KeyboardInterrupt:
        partial = True
    # Interrupted while the workers stopped: stop as if in the loop.
    return tally, partial or getattr(engine, "interrupted", False)


def sweep_on(
    engine: Engine,
    robot: Robot,
    plan: Plan,
    settings: Settings | None = None,
    sweep: SweepSettings | None = None,
    checkpoint_dir: str | None = None,
    progress: Progress | None = None,
) -> SweepResult:
    """:func:`run_sweep` on ``engine``.

    Args:
        engine: :class:`LocalEngine` or :class:`DaskEngine` (see :func:`open_engine`).
        robot, plan, settings, sweep: as for ``run_sweep``.
        checkpoint_dir: resume from and write to this checkpoint directory.
        progress: called with (chunks done, chunks total).

    Returns:
        The sweep result, ``partial`` when Ctrl-C stopped it.

    Raises:
        OptionError: the checkpoint belongs to another robot, plan or settings.
    """
    return run_sweep(
        robot,
        plan,
        settings,
        sweep,
        engine.workers,
        progress,
        engine=engine,
        checkpoint_dir=checkpoint_dir,
    )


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
        plan: the coverage (:func:`singscan.sampling.plan.make_plan`).
        settings: rank tolerance, κ threshold, Euler convention, gimbal tolerance, probe.
        sweep: band threshold on σ_min/σ_max, refinement and classification
            budgets, whether per-sample arrays are kept.
        workers: processes evaluating chunks (≥ 1), or ``"auto"``
            (:func:`singscan.engines.workers.plan_workers`: as many as pay off for the
            sweep's size, and the usable cores for its family classification).
            Ignored for the chunks when ``engine`` or ``scheduler`` is given.
        progress: called with (chunks done, chunks in all) as chunks finish.
        sink: receives each chunk's per-sample arrays as it finishes, in sample
            order (:class:`singscan.sweep.samples_file.SampleWriter` for ``--out``);
            they are kept in memory as well only with ``sweep.keep_samples``.
            Needs every chunk computed here, in order: not with a checkpoint,
            nor on an engine that delivers out of order (Dask).
        classify_workers: processes that may share the family classification
            (forked helpers only when there are enough points); default: as
            ``workers`` decides, or the engine's workers.
        engine: run the chunks there (:func:`singscan.engines.driver.open_engine`);
            the caller keeps it open.  Default: a local pool of ``workers``
            processes, or ``scheduler``'s, started and stopped here.
        scheduler: a Dask scheduler address or ``local:N`` (``--scheduler``),
            when no ``engine`` is given.
        checkpoint_dir: resume from and write every finished chunk to this
            directory (:class:`singscan.engines.checkpoint.Checkpoint`).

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
