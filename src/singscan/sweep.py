"""Sweeps: cover joint space, measure every sample, find and name the singular families.

Pipeline (one way): sample (:mod:`singscan.sampling`) → evaluate in chunks
(:mod:`singscan.jacobian`) → refine and group band samples
(:mod:`singscan.families`) → classify a bounded number of points per family
(:mod:`singscan.classify`, the same test as ``check``) → aggregate.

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

import math
import os
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import Settings, finite, generic_rank
from .euler import abs_det_T
from .exceptions import OptionError
from .families import (
    Family,
    Refined,
    classify_families,
    family_json,  # noqa: F401 (sweep API)
    group,
    normal_magnitudes,
    refine,
)
from .jacobian import evaluate, prepare
from .metrics import condition_numbers
from .robot import Robot, load_robot
from .sampling import Plan, chunk

#: σ_min/σ_max below this marks a sample for refinement onto the singular set.
DEFAULT_BAND = 1e-2
#: Non-singular band samples refined per sweep (each chunk refines its share).
DEFAULT_REFINE_MAX = 1000
#: Members of each family classified exactly (chosen to cover the family).
DEFAULT_CLASSIFY_PER_FAMILY = 6
#: Histogram of log10(σ ratio) and log10 σ_min: bins over [-17, 1].
HIST_EDGES = np.linspace(-17.0, 1.0, 1801)
WORST = 10


@dataclass(frozen=True)
class SweepSettings:
    """How a sweep treats its samples (on top of the per-configuration Settings)."""

    band: float = DEFAULT_BAND
    refine_max: int = DEFAULT_REFINE_MAX
    classify_per_family: int = DEFAULT_CLASSIFY_PER_FAMILY
    keep_samples: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.band) and 0 < self.band < 1):
            raise OptionError(f"--band must be in (0, 1), got {self.band!r}")


@dataclass
class ChunkResult:
    """What one chunk contributes; merged in chunk order, so results do not
    depend on how many workers computed them."""

    index: int
    count: int
    singular: int
    ill: int
    gimbal: int
    in_band: int  # samples with σ ratio below the band threshold
    hist_ratio: np.ndarray
    hist_smin: np.ndarray
    worst: list[tuple[float, float, float, list[float]]]  # (ratio, σ_min, κ, q)
    refined: list[Refined]
    arrays: dict[str, np.ndarray] | None = None  # per-sample arrays, when kept


def _hist(values: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        logs = np.log10(np.maximum(values, 1e-300))
    return np.histogram(np.clip(logs, HIST_EDGES[0], HIST_EDGES[-1]), bins=HIST_EDGES)[0]


def run_chunk(
    robot: Robot, plan: Plan, index: int, settings: Settings, sweep: SweepSettings, rg: int
) -> ChunkResult:
    """Evaluate one chunk: counters, histograms, worst samples, refined points."""
    Q = chunk(plan, index)
    b = evaluate(robot, Q, rg, settings.tol)
    ratio = b.ratio
    singular = b.rank < rg
    kappa = condition_numbers(b.sigma_max, b.sigma_min, singular)
    ill = ~(kappa <= settings.kappa)
    det_t = abs_det_T(settings.euler, b.rotation)
    gimbal = det_t < settings.gimbal_tol
    in_band_mask = ratio < sweep.band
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
                normal_magnitudes(robot, Q[i], rg, settings.tol),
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
        q = refine(robot, Q[i], rg, settings.tol, plan.axes)
        if q is not None:
            refined.append(
                Refined(q, normal_magnitudes(robot, q, rg, settings.tol), start + int(i), False)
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
    load_args: dict | None,
    q_ref: np.ndarray | None,
    settings: Settings,
    sweep: SweepSettings,
    plan: Plan,
    rg: int,
) -> None:
    # Ctrl-C is the parent's to handle: it stops the pool and reports what was covered.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if load_args is None:
        return  # forked: the parent's robot and kernel are already in _WORKER
    # Spawned: rebuild the robot (Pinocchio models are cheap to load).
    robot = load_robot(**load_args)
    robot.q_ref = q_ref
    robot.cache[("generic_rank", tuple(robot.rows), settings.tol, robot.q_ref.tobytes())] = rg
    _WORKER.update(robot=robot, settings=settings, sweep=sweep, plan=plan, rg=rg)


def _worker_run(index: int) -> ChunkResult:
    w = _WORKER
    return run_chunk(w["robot"], w["plan"], index, w["settings"], w["sweep"], w["rg"])


def resolve_workers(value: str | int | None) -> int:
    """``--workers``: a positive integer or ``auto`` (the machine's cores)."""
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
                f"--workers must be a positive integer or 'auto', got {value!r}"
            ) from None
    if value <= 0:
        raise OptionError(f"--workers must be a positive integer or 'auto', got {value!r}")
    return value


@dataclass
class SweepResult:
    """Aggregated sweep: counts, statistics, families, worst samples."""

    robot: Robot
    plan: Plan
    settings: Settings
    sweep: SweepSettings
    generic_rank: int
    workers: int
    samples: int
    counts: dict[str, int]
    ill_conditioned: int
    gimbal_lock: int
    in_band: int
    hist_ratio: np.ndarray
    hist_smin: np.ndarray
    families: list[Family]
    worst: list[tuple[float, float, float, list[float]]]
    elapsed: float
    partial: bool
    per_sample: dict[str, np.ndarray] | None = None
    classified_points: int = 0

    def quantiles(self, hist: np.ndarray, probs=(0.0, 0.01, 0.05, 0.5, 0.95, 0.99, 1.0)) -> dict:
        """Quantiles of a measure from its log10 histogram (0.01-decade bins) over
        the regular samples, with the singular samples as a mass at 0."""
        zeros = self.samples - self.counts["regular"]
        total = int(hist.sum()) + zeros
        names = [{0.0: "min", 1.0: "max"}.get(p, f"p{int(round(p * 100))}") for p in probs]
        if total == 0:
            return {name: None for name in names}
        cdf = (zeros + np.cumsum(hist)) / total
        centers = 0.5 * (HIST_EDGES[:-1] + HIST_EDGES[1:])
        out: dict = {}
        for name, p in zip(names, probs):
            rank = max(p, 1e-12)
            if zeros and rank <= zeros / total:
                out[name] = 0.0
                continue
            k = min(int(np.searchsorted(cdf, rank)), len(centers) - 1)
            out[name] = float(10.0 ** centers[k])
        return out

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.sweep/1`` object (see ``singscan schema sweep``)."""
        r = self.robot
        cps = self.samples / self.elapsed if self.elapsed > 0 else None
        ratio_q = self.quantiles(self.hist_ratio)
        return {
            "schema": "singscan.sweep/1",
            "robot": r.summary(),
            "settings": {
                "method": self.plan.method,
                "samples": self.plan.total,
                "seed": self.plan.seed,
                "grid": list(self.plan.grid) or None,
                "tol": self.settings.tol,
                "band": self.sweep.band,
                "kappa": self.settings.kappa,
                "euler": self.settings.euler,
                "gimbal_tol": self.settings.gimbal_tol,
                "refine_max": self.sweep.refine_max,
                "classify_per_family": self.sweep.classify_per_family,
                "workers": self.workers,
                "limits": r.limits.tolist(),
                # A slice: the joints that vary; the others are held at `held_q`.
                "axes": [r.joints[a] for a in self.plan.axes] or None,
                "held_q": list(self.plan.base) or None,
            },
            "summary": {
                "samples": self.samples,
                "partial": self.partial,
                "generic_rank": self.generic_rank,
                "counts": dict(self.counts),
                "singular": self.samples - self.counts["regular"],
                "ill_conditioned": self.ill_conditioned,
                "gimbal_lock": self.gimbal_lock,
                "in_band": self.in_band,
                "classified_points": self.classified_points,
                "elapsed_s": self.elapsed,
                "configs_per_s": cps,
                "sigma_ratio_quantiles": ratio_q,
                "sigma_min_quantiles": self.quantiles(self.hist_smin),
                # κ = 1/ratio: its p-quantile is the (1-p)-quantile of the ratio.
                # (null where the quantile falls among the singular samples: κ = ∞).
                "condition_number_quantiles": {
                    k: (1.0 / ratio_q[m] if ratio_q[m] else None)
                    for k, m in zip(ratio_q, reversed(list(ratio_q)))
                },
            },
            "families": [f.to_json(r, self.samples) for f in self.families],
            "worst": [
                {"q": q, "sigma_min": smin, "condition_number": finite(kappa), "sigma_ratio": ratio}
                for ratio, smin, kappa, q in self.worst
            ],
        }

    def flags(self) -> set[str]:
        """Conditions met anywhere in the sweep (for ``--fail-on``)."""
        out = set()
        if self.families or self.counts["regular"] < self.samples:
            out.add("singular")
        if self.ill_conditioned:
            out.add("ill-conditioned")
        if self.gimbal_lock:
            out.add("gimbal-lock")
        return out


class Accumulator:
    """Running totals of chunk results, merged in chunk order.

    Only fixed-size state grows with the sweep (counters, histograms, the
    worst samples); refined points are capped per chunk.
    """

    def __init__(self, keep_samples: bool) -> None:
        self.chunks = 0
        self.samples = 0
        self.singular = self.ill = self.gimbal = self.in_band = 0
        self.hist_ratio = np.zeros(len(HIST_EDGES) - 1, dtype=np.int64)
        self.hist_smin = np.zeros(len(HIST_EDGES) - 1, dtype=np.int64)
        self.worst: list[tuple[float, float, float, list[float]]] = []
        self.refined: list[Refined] = []
        self.share: dict[int, float] = {}
        self.per_sample: list[dict[str, np.ndarray]] | None = [] if keep_samples else None

    def add(self, r: ChunkResult) -> None:
        self.chunks += 1
        self.samples += r.count
        self.singular += r.singular
        self.ill += r.ill
        self.gimbal += r.gimbal
        self.in_band += r.in_band
        self.hist_ratio += r.hist_ratio
        self.hist_smin += r.hist_smin
        self.worst = sorted(self.worst + r.worst, key=lambda w: w[0])[:WORST]
        self.refined.extend(r.refined)
        if r.refined:
            # Refinement is capped per chunk: each refined point stands for an
            # equal share of its chunk's band samples.
            self.share[r.index] = r.in_band / len(r.refined)
        if self.per_sample is not None and r.arrays is not None:
            self.per_sample.append(r.arrays)


def run_sweep(
    robot: Robot,
    plan: Plan,
    settings: Settings | None = None,
    sweep: SweepSettings | None = None,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run a sweep; Ctrl-C stops it and returns what was covered, marked partial."""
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
        prepare(robot)
        iterator: Iterator[ChunkResult]
        initargs: tuple[Any, ...]
        if workers > 1 and plan.chunks > 1:
            import multiprocessing as mp

            fork = "fork" in mp.get_all_start_methods()
            ctx = mp.get_context("fork" if fork else "spawn")
            if fork:
                _WORKER.update(robot=robot, settings=settings, sweep=sweep, plan=plan, rg=rg)
                initargs = (None, None, settings, sweep, plan, rg)
            else:
                initargs = (robot.cache["load_args"], robot.q_ref, settings, sweep, plan, rg)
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
) -> SweepResult:
    """Build and classify the families; count per-sample classes."""
    families = group(robot, acc.refined)
    classified = classify_families(robot, families, rg, settings, sweep.classify_per_family)
    for f in families:
        f.band_samples = int(round(sum(acc.share[m.sample // plan.chunk] for m in f.members)))
    counts = {"regular": acc.samples - acc.singular, "boundary": 0, "interior": 0}
    for f in families:
        for m, kind in zip(f.members, f.classes):
            if m.singular_sample:
                # A member whose SVD in classify_families finds it regular (a rank
                # disagreement right at the tolerance) counts as regular.
                counts[kind] += m.weight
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
    )
