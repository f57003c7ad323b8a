"""Aggregation, the last stage before reporting: the running totals of a sweep's
chunks become its :class:`~singscan.sweep.result.SweepResult`.

The refined points are grouped into families (:mod:`singscan.singular_set.grouping`) and
classified (:mod:`singscan.singular_set.families`) within the sweep's classification budget;
each singular sample counts in the class of the family member that represents
it.  An interrupted sweep is grouped but not classified, so its partial report
comes promptly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from singscan._util.signals import received, run_held
from singscan.classify.classification import Classification
from singscan.model.robot import Robot
from singscan.singular_set.families import Family, classify_families
from singscan.singular_set.grouping import group
from singscan.sweep.result import SweepResult
from singscan.sweep.tally import Tally

if TYPE_CHECKING:
    from singscan.sweep.tasks import SweepTask

#: A function with :func:`singscan.classify.classification.classify_many`'s arguments and
#: results, such as a :class:`singscan.engines.pools.ClassifyPool`.
Classifier = Callable[..., list[Classification]]


def aggregate(
    robot: Robot,
    task: SweepTask,
    tally: Tally,
    elapsed: float,
    partial: bool,
    workers: int,
    classify: Classifier | None = None,
) -> SweepResult:
    """Build and classify the families and count per-sample classes.

    Args:
        robot: the robot swept (the task's robot, built in this process).
        task: the sweep's task: plan, settings, sweep settings, generic rank.
        tally: the merged chunk results.
        elapsed: wall time of the evaluation (s).
        partial: whether the sweep was interrupted (its families are then
            left unclassified).
        workers: processes that evaluated it.
        classify: classifies the families' picked points
            (a :class:`singscan.engines.pools.ClassifyPool` shares them out among
            processes); default :func:`singscan.classify.classification.classify_many` here.
            The result does not depend on it.

    Returns:
        The :class:`SweepResult`, ``partial`` too when an interrupt arrived
        while it was built.
    """
    settings, sweep, rg = task.settings, task.sweep, task.generic_rank
    refined = tally.refined_points
    # An interrupted sweep reports promptly: grouping is bounded and held; the
    # classification, which can take seconds, is skipped (or stopped by an
    # interrupt) and every family is then left unclassified, as a budget of 0
    # leaves it (a bookkeeping pass, no probe); the bookkeeping after it is held.
    families, stopped = run_held(lambda: group(robot, refined, rg, settings.tol, settings.backend))
    partial = partial or stopped
    t0 = time.perf_counter()
    per = sweep.classify_per_family
    classified = 0
    kept = False  # interrupted once every family was classified: classes kept
    if not partial:
        before = received()
        try:
            classified = classify_families(
                robot, families, rg, settings, per, sweep.classify_max, classify=classify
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
            from singscan.singular_set.structure import family_structure

            for f, st in zip(families, family_structure(robot, families, rg, settings)):
                f.structure = st.to_json()
        if sweep.tilt and not partial:
            from singscan.singular_set.structure import axis_structure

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
            task,
            tally,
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
    task: SweepTask,
    acc: Tally,
    elapsed: float,
    partial: bool,
    workers: int,
    families: list[Family],
    classified: int,
    cut: bool,
    classification_s: float,
) -> SweepResult:
    """The :class:`SweepResult` of classified families: per-sample classes and counts."""
    plan = task.plan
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
    arrays = acc.sample_arrays
    if arrays:
        per_sample = {k: np.concatenate([c[k] for c in arrays]) for k in arrays[0]}
        cls = np.full(acc.samples, "regular", dtype=object)
        for f in families:
            for m, kind in zip(f.members, f.classes):
                if m.singular_sample and m.represents is not None:
                    cls[m.represents] = kind
        per_sample["classification"] = cls.astype(str)
    return SweepResult(
        robot=robot,
        plan=plan,
        settings=task.settings,
        sweep=task.sweep,
        generic_rank=task.generic_rank,
        workers=workers,
        samples=acc.samples,
        counts=counts,
        ill_conditioned=acc.ill,
        gimbal_lock=acc.gimbal,
        in_band=acc.in_band,
        hist_ratio=acc.hist_ratio,
        hist_smin=acc.hist_smin,
        families=families,
        worst=acc.worst_samples,
        elapsed=elapsed,
        partial=partial,
        per_sample=per_sample,
        classified_points=classified,
        classification_cut=cut,
        classification_s=classification_s,
        sample_sink=acc.sink,
    )
