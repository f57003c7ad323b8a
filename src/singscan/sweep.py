"""Sweeps: cover joint space, measure every sample, find and name the singular families.

Pipeline (one way): sample (:mod:`singscan.sampling`) → evaluate in chunks
(:mod:`singscan.kernels`) → refine and group band samples
(:mod:`singscan.families`) → classify a bounded number of points per family
(:mod:`singscan.classify`, the same test as ``check``) → aggregate
(:mod:`singscan.sweep_result`).

Per-sample definitions are those of :mod:`singscan.metrics`: rank against the
generic rank, σ_min = σ_{r_g}, κ = σ_1/σ_{r_g}, manipulability, gimbal lock
(|det T| < gimbal_tol) and ill-conditioning (κ > kappa).  A sample whose
Jacobian is rank-deficient is singular; its class (boundary/interior) is the
class of the family it belongs to, computed exactly for up to
``classify_per_family`` members chosen to cover the family, and inherited by
every other member from the nearest classified one.

Memory is bounded: a chunk of samples is evaluated at a time and only
counters, fixed-size histograms, the worst few samples and the (capped) refined
points are kept — unless per-sample output (``--out``) is asked for.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from .analysis import Settings, generic_rank
from .euler import abs_det_T
from .exceptions import OptionError
from .families import Refined, normal_magnitudes, refine
from .kernels import evaluate, prepare
from .metrics import condition_numbers, floored_ratio
from .robot import Robot
from .sampling import Plan, chunk
from .sweep_result import (  # noqa: F401 (sweep API)
    DEFAULT_BAND,
    DEFAULT_CLASSIFY_PER_FAMILY,
    DEFAULT_REFINE_MAX,
    HIST_EDGES,
    WORST,
    Accumulator,
    ChunkResult,
    SweepResult,
    SweepSettings,
    aggregate,
)


def _hist(values: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        logs = np.log10(np.maximum(values, 1e-300))
    return np.histogram(np.clip(logs, HIST_EDGES[0], HIST_EDGES[-1]), bins=HIST_EDGES)[0]


def run_chunk(
    robot: Robot, plan: Plan, index: int, settings: Settings, sweep: SweepSettings, rg: int
) -> ChunkResult:
    """Evaluate one chunk of the plan.

    Args:
        robot: the robot.
        plan: the coverage.
        index: the chunk, in ``[0, plan.chunks)``.
        settings: per-configuration settings.
        sweep: band threshold, refinement budget, whether arrays are kept.
        rg: the generic rank.

    Returns:
        The chunk's counters, histograms, worst samples and refined points.
    """
    Q = chunk(plan, index)
    b = evaluate(robot, Q, rg, settings.tol, backend=settings.backend)
    ratio = b.ratio
    singular = b.rank < rg
    kappa = condition_numbers(b.sigma_max, b.sigma_min, singular)
    ill = ~(kappa <= settings.kappa)
    det_t = abs_det_T(settings.euler, b.rotation)
    gimbal = det_t < settings.gimbal_tol
    # The floored ratio, so that a one-row or one-joint Jacobian has a band too.
    in_band_mask = floored_ratio(b.sigma_min, b.sigma_max) < sweep.band
    order = np.argsort(ratio, kind="stable")[:WORST]
    worst = [
        (float(ratio[i]), float(b.sigma_min[i]), float(kappa[i]), Q[i].tolist()) for i in order
    ]
    start = index * plan.chunk
    refined: list[Refined] = []
    # Chunk i refines its share of refine_max: the shares add up to refine_max.
    share = (index + 1) * sweep.refine_max // plan.chunks - index * sweep.refine_max // plan.chunks
    # Singular samples (a grid can hold millions) are represented by at most
    # `quota` of them; each other one counts for its nearest representative.
    sing = np.flatnonzero(singular)
    quota = max(1, share)
    reps = (
        sing
        if sing.size <= quota
        else sing[np.linspace(0, sing.size - 1, quota).round().astype(int)]
    )
    owner = np.arange(sing.size)
    if reps.size < sing.size:
        owner = np.empty(sing.size, dtype=int)
        for lo in range(0, sing.size, 4096):
            d = ((Q[sing[lo : lo + 4096], None, :] - Q[None, reps, :]) ** 2).sum(-1)
            owner[lo : lo + 4096] = np.argmin(d, axis=1)
    for k, i in enumerate(reps):
        mine = sing[owner == k]
        refined.append(
            Refined(
                Q[i].copy(),
                normal_magnitudes(robot, Q[i], rg, settings.tol, settings.backend),
                start + int(i),
                True,
                weight=int(mine.size),
                represents=start + mine if sweep.keep_samples else None,
            )
        )
    near = np.flatnonzero(in_band_mask & ~singular)
    if near.size > share:
        near = near[np.linspace(0, near.size - 1, share).round().astype(int)] if share else near[:0]
    for i in near:
        q = refine(robot, Q[i], rg, settings.tol, plan.axes, settings.backend)
        if q is not None:
            refined.append(
                Refined(
                    q,
                    normal_magnitudes(robot, q, rg, settings.tol, settings.backend),
                    start + int(i),
                    False,
                )
            )
    arrays = None
    if sweep.keep_samples:
        arrays = {
            "q": Q,
            "sigma_min": b.sigma_min,
            "sigma_ratio": ratio,
            "condition_number": kappa,
            "manipulability": b.manipulability,
            "singular": singular,
            "ill_conditioned": ill,
            "gimbal_lock": gimbal,
            "abs_det_T": det_t,
            "position": b.position,
        }
    # Singular samples (σ ratio 0 up to rounding) are counted apart from the
    # histograms: their σ_min is noise and their κ is ∞.
    regular = ~singular
    return ChunkResult(
        index,
        len(Q),
        int(singular.sum()),
        int(ill.sum()),
        int(gimbal.sum()),
        int(in_band_mask.sum()),
        _hist(ratio[regular]),
        _hist(b.sigma_min[regular]),
        worst,
        refined,
        arrays,
    )


# -- parallel workers -------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _worker_init(
    robot: Robot | None,
    settings: Settings,
    sweep: SweepSettings,
    plan: Plan,
    rg: int,
) -> None:
    # Ctrl-C is the parent's to handle: it stops the pool and reports what was covered.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if robot is None:
        return  # forked: the parent's robot and kernel are already in _WORKER
    # Spawned: the robot arrived pickled, rebuilt from its recipe (model and choices).
    _WORKER.update(robot=robot, settings=settings, sweep=sweep, plan=plan, rg=rg)


def _worker_run(index: int) -> ChunkResult:
    w = _WORKER
    return run_chunk(w["robot"], w["plan"], index, w["settings"], w["sweep"], w["rg"])


def resolve_workers(value: str | int | None) -> int:
    """The number of worker processes.

    Args:
        value: a positive integer, its text, ``"auto"`` (the cores this process
            may run on) or ``None`` (1).

    Returns:
        A positive integer.

    Raises:
        OptionError: anything else.
    """
    if value is None:
        return 1
    if isinstance(value, str):
        if value.strip().lower() == "auto":
            return max(
                1,
                len(os.sched_getaffinity(0))
                if hasattr(os, "sched_getaffinity")
                else (os.cpu_count() or 1),
            )
        try:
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


def run_sweep(
    robot: Robot,
    plan: Plan,
    settings: Settings | None = None,
    sweep: SweepSettings | None = None,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Cover joint space, measure every sample and find the singular families.

    Ctrl-C (KeyboardInterrupt) stops the sweep and returns what was covered,
    marked ``partial``; the result never depends on ``workers``.

    Args:
        robot: the robot.
        plan: the coverage (:func:`singscan.sampling.make_plan`).
        settings: rank tolerance, κ threshold, Euler convention, gimbal tolerance, probe.
        sweep: band threshold on σ_min/σ_max, refinement and classification
            budgets, whether per-sample arrays are kept.
        workers: processes evaluating chunks (≥ 1).
        progress: called with (chunks done, chunks in all) after each chunk.

    Returns:
        The :class:`SweepResult` (counts, statistics, families, worst samples).
    """
    settings = settings or Settings()
    sweep = sweep or SweepSettings()
    rg = generic_rank(robot, settings.tol)
    t0 = time.perf_counter()
    acc = Accumulator(sweep.keep_samples)
    partial = False
    pool = None
    try:
        # Build the kernel (and load compiled code) once, before forking, so
        # that workers inherit it instead of each compiling their own.
        prepare(robot, backend=settings.backend)
        iterator: Iterator[ChunkResult]
        initargs: tuple[Any, ...]
        if workers > 1 and plan.chunks > 1:
            import multiprocessing as mp

            fork = "fork" in mp.get_all_start_methods()
            ctx = mp.get_context("fork" if fork else "spawn")
            if fork:
                _WORKER.update(robot=robot, settings=settings, sweep=sweep, plan=plan, rg=rg)
                initargs = (None, settings, sweep, plan, rg)
            else:
                initargs = (robot, settings, sweep, plan, rg)
            pool = ctx.Pool(workers, initializer=_worker_init, initargs=initargs)
            # Ordered results keep the merge, and so the output, independent of workers.
            iterator = pool.imap(_worker_run, range(plan.chunks))
        else:
            iterator = (run_chunk(robot, plan, i, settings, sweep, rg) for i in range(plan.chunks))
        for res in iterator:
            acc.add(res)
            if progress:
                progress(acc.chunks, plan.chunks)
    except KeyboardInterrupt:
        partial = True
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
    elapsed = time.perf_counter() - t0
    return aggregate(robot, plan, settings, sweep, rg, acc, elapsed, partial, workers)
