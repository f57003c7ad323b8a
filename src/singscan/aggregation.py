"""Aggregation, the last stage before reporting: the running totals of a sweep's
chunks become its :class:`~singscan.sweep_result.SweepResult`.

The refined points are grouped into families (:mod:`singscan.grouping`) and
classified (:mod:`singscan.families`) within the sweep's classification budget;
each singular sample counts in the class of the family member that represents
it.  An interrupted sweep is grouped but not classified, so its partial report
comes promptly.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from .analysis import Settings
from .classify import Classification, ProbeSettings, classify_many
from .families import Family, classify_families
from .grouping import group
from .robot import Robot
from .sampling import Plan
from .signals import held, received, run_held, teardown, worker_init
from .sweep_result import Accumulator, SweepResult, SweepSettings
from .workers import cores

#: Points to classify below which a sweep with several workers still classifies
#: in this process alone (a forked helper costs ~20 ms; a point's probe ~10 ms).
SHARED_CLASSIFY_MIN = 8

Point = tuple[np.ndarray, np.ndarray, np.ndarray, int]
#: The robot of a classification helper process (set once, in the helper only).
_HELPER_ROBOT: list[Robot] = []


def _helper_init(robot: Robot) -> None:
    # Forked: the robot (and its kernels) arrive with the process, not pickled.
    worker_init()
    _HELPER_ROBOT[:] = [robot]


def _classify_part(points: list[Point], rg: int, probe: ProbeSettings) -> list[Classification]:
    return classify_many(_HELPER_ROBOT[0], points, rg, probe)


def shared_classifier(workers: int) -> Callable[..., list[Classification]]:
    """:func:`singscan.classify.classify_many`, with the points shared out among
    up to ``workers`` processes (this one and forked helpers) when there are
    enough of them.

    A point's classification does not depend on the points classified with it
    (``classify_many``'s rows never interact), so the results are those of one
    process.  The points are dealt out in turn (point i to process i mod w):
    neighbours in the list (a family's picks) cost alike, so the shares do too.

    Args:
        workers: the sweep's worker processes (≥ 1); 1 classifies here only.

    Returns:
        A function with ``classify_many``'s arguments and results.
    """

    def classify(
        robot: Robot, points: Sequence[Point], rg: int, probe: ProbeSettings
    ) -> list[Classification]:
        import multiprocessing as mp

        w = min(workers, cores(), len(points) // (SHARED_CLASSIFY_MIN // 2))
        if w < 2 or len(points) < SHARED_CLASSIFY_MIN or "fork" not in mp.get_all_start_methods():
            return classify_many(robot, points, rg, probe)
        parts = [list(points[k::w]) for k in range(w)]
        pool: Any = None
        try:
            with held():  # as the sweep's pool: see singscan.signals
                pool = mp.get_context("fork").Pool(
                    w - 1, initializer=_helper_init, initargs=(robot,)
                )
            theirs = pool.starmap_async(_classify_part, [(p, rg, probe) for p in parts[1:]])
            results = [classify_many(robot, parts[0], rg, probe), *theirs.get()]
        finally:
            # An interrupt while the helpers stop, every point classified, is
            # recorded (signals.received) and the classes are kept.
            if pool is not None:
                teardown(pool)
        out: list[Classification] = [None] * len(points)  # type: ignore[list-item]
        for k, part in enumerate(results):
            out[k::w] = part
        return out

    return classify


def aggregate(
    robot: Robot,
    plan: Plan,
    settings: Settings,
    sweep: SweepSettings,
    rg: int,
    acc: Accumulator,
    elapsed: float,
    partial: bool,
    workers: int,
    classify_workers: int | None = None,
) -> SweepResult:
    """Build and classify the families and count per-sample classes.

    Args:
        robot: the robot swept.
        plan: its coverage.
        settings: per-configuration settings.
        sweep: sweep settings.
        rg: the generic rank.
        acc: the merged chunk results.
        elapsed: wall time of the evaluation (s).
        partial: whether the sweep was interrupted (its families are then
            left unclassified).
        workers: processes that evaluated it.
        classify_workers: processes that may share the family classification
            (:func:`shared_classifier`; it forks helpers only for enough points);
            default ``workers``.  The result does not depend on it.

    Returns:
        The :class:`SweepResult`, ``partial`` too when an interrupt arrived
        while it was built.
    """
    # An interrupted sweep reports promptly: grouping is bounded and held; the
    # classification, which can take seconds, is skipped (or stopped by an
    # interrupt) and every family is then left unclassified, as a budget of 0
    # leaves it (a bookkeeping pass, no probe); the bookkeeping after it is held.
    families, stopped = run_held(
        lambda: group(robot, acc.refined, rg, settings.tol, settings.backend)
    )
    partial = partial or stopped
    t0 = time.perf_counter()
    per = sweep.classify_per_family
    classified = 0
    kept = False  # interrupted once every family was classified: classes kept
    if not partial:
        before = received()
        try:
            cw = workers if classify_workers is None else classify_workers
            shared = shared_classifier(cw) if cw > 1 else None
            classified = classify_families(
                robot, families, rg, settings, per, sweep.classify_max, classify=shared
            )
        except KeyboardInterrupt:
            partial = True
        else:
            # Recorded, not raised (by a pool's teardown): the classes are done.
            partial = kept = received() != before
    if partial and not kept:
        classified, _ = run_held(lambda: classify_families(robot, families, rg, settings, per, 0))
    classification_s = time.perf_counter() - t0
    # Without a bound every family gets per_family points (2x when mixed), or all
    # its members when it has fewer.
    cut = any(f.classified < min(len(f.members), per * (2 if f.mixed else 1)) for f in families)
    try:
        if sweep.structure and not partial:
            from .structure import family_structure

            for f, st in zip(families, family_structure(robot, families, rg, settings)):
                f.structure = st.to_json()
        if sweep.tilt and not partial:
            from .structure import axis_structure

            for f, t in zip(families, axis_structure(robot, families, rg, settings)):
                f.tilt = t.to_json()
    except KeyboardInterrupt:
        partial = True
        for f in families:  # all or none: a report does not describe half the families
            f.structure = f.tilt = None
    was_partial = partial

    def finish() -> SweepResult:
        return _assemble(
            robot,
            plan,
            settings,
            sweep,
            rg,
            acc,
            elapsed,
            was_partial,
            workers,
            families,
            classified,
            cut,
            classification_s,
        )

    res, stopped = run_held(finish)
    return replace(res, partial=True) if stopped else res


def _assemble(
    robot: Robot,
    plan: Plan,
    settings: Settings,
    sweep: SweepSettings,
    rg: int,
    acc: Accumulator,
    elapsed: float,
    partial: bool,
    workers: int,
    families: list[Family],
    classified: int,
    cut: bool,
    classification_s: float,
) -> SweepResult:
    """The :class:`SweepResult` of classified families: per-sample classes and counts."""
    for f in families:
        f.band_samples = int(round(sum(acc.share[m.sample // plan.chunk] for m in f.members)))
    counts = {"regular": acc.samples - acc.singular, "boundary": 0, "interior": 0}
    for f in families:
        for m, kind in zip(f.members, f.classes):
            if m.singular_sample:
                # A member whose SVD in classify_families finds it regular (a rank
                # disagreement right at the tolerance) counts as regular; one of a
                # family the budget left unclassified, as unclassified.
                counts[kind] = counts.get(kind, 0) + m.weight
    per_sample = None
    if acc.per_sample:
        per_sample = {k: np.concatenate([c[k] for c in acc.per_sample]) for k in acc.per_sample[0]}
        cls = np.full(acc.samples, "regular", dtype=object)
        for f in families:
            for m, kind in zip(f.members, f.classes):
                if m.singular_sample and m.represents is not None:
                    cls[m.represents] = kind
        per_sample["classification"] = cls.astype(str)
    return SweepResult(
        robot=robot,
        plan=plan,
        settings=settings,
        sweep=sweep,
        generic_rank=rg,
        workers=workers,
        samples=acc.samples,
        counts=counts,
        ill_conditioned=acc.ill,
        gimbal_lock=acc.gimbal,
        in_band=acc.in_band,
        hist_ratio=acc.hist_ratio,
        hist_smin=acc.hist_smin,
        families=families,
        worst=acc.worst,
        elapsed=elapsed,
        partial=partial,
        per_sample=per_sample,
        classified_points=classified,
        classification_cut=cut,
        classification_s=classification_s,
        sample_sink=acc.sink,
    )
