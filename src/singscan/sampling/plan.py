"""Coverage of joint space: grid, uniform random and Sobol samples, in chunks.

Every chunk is a pure function of ``(method, seed, chunk index)``, so a sweep
gives the same samples whatever the chunk order or the number of workers.
Samples lie within the joint limits (continuous and unlimited revolute joints
were given [-π, π] by the loader).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from singscan.exceptions import OptionError

METHODS = ("grid", "random", "sobol")
#: Relative difference below which two grid values tie (:func:`grid_minima`).
TIE = 1e-9
#: Largest grid a sweep accepts (points); beyond it, suggest --samples.
MAX_GRID_POINTS = 10**10


@dataclass(frozen=True)
class Plan:
    """What to sample: ``total`` points by ``method``, in chunks of ``chunk``."""

    method: str
    total: int
    seed: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    grid: tuple[int, ...] = ()
    chunk: int = 16_384
    # A slice: only the joints `axes` vary (within lower/upper, which are theirs);
    # every sample holds the others at `base` (one value per moving joint).
    axes: tuple[int, ...] = ()
    base: tuple[float, ...] = ()

    @property
    def chunks(self) -> int:
        return (self.total + self.chunk - 1) // self.chunk


def make_plan(
    limits: np.ndarray,
    method: str | None,
    samples: int | None,
    grid: Sequence[int] | None,
    seed: int,
    chunk: int = 16_384,
    axes: Sequence[int] | None = None,
    base: Sequence[float] | np.ndarray | None = None,
) -> Plan:
    """Validate the coverage options and fix the plan.

    Default method: scrambled Sobol for every joint count (grid when only ``grid``
    is given).  A grid of few joints (13³ points for ``samples=2048``) leaves gaps
    of a twelfth of each range that a thin band (a foot's hip-axis surface) passes
    through, where Sobol's points at the same budget land; so the families found
    do not depend on the method chosen by default.  Grid size: ``grid``
    points per joint (one value for all or one per joint), or the per-joint
    count that gives about ``samples`` points; default 101 per joint for grids
    of up to 3 joints, 10 per joint beyond (10⁶ points for 6 joints); default
    10⁵ samples for random and Sobol.  With ``axes``, only those joints are
    covered and the others are held at ``base`` (default: 0 clipped to the limits).

    Args:
        limits: ``(n, 2)`` joint limits (rad revolute, length unit prismatic).
        method: ``"grid"``, ``"random"``, ``"sobol"`` or ``None`` for the default.
        samples: about how many samples (a positive integer) or ``None``.
        grid: points per joint (one value or one per covered joint) or ``None``.
        seed: seed of the random and Sobol sequences (≥ 0).
        chunk: samples per chunk (memory bound of one evaluation).
        axes: indices of the joints covered, ``None`` for all.
        base: values of the held joints (rad / length unit), with ``axes``.

    Returns:
        The immutable :class:`Plan`.

    Raises:
        OptionError: an unknown method, non-positive ``samples`` or ``grid``
            values, a negative seed, a ``grid`` of the wrong length or with too
            many points, both ``grid`` and ``samples`` for a grid, or ``grid``
            with a random method (``parameter`` names the argument).
    """
    if axes is not None:
        axes = tuple(int(a) for a in axes)
        base = (
            tuple(float(b) for b in base)
            if base is not None
            else tuple(float(np.clip(0.0, lo, hi)) for lo, hi in limits)
        )
        limits = limits[list(axes)]
    else:
        axes, base = (), ()
    n = limits.shape[0]
    method = method or ("grid" if grid and not samples else "sobol")
    if method not in METHODS:
        raise OptionError(
            f"unknown {{method}} {method!r} (use {', '.join(METHODS)})", parameter="method"
        )
    if samples is not None and (not isinstance(samples, int) or samples <= 0):
        raise OptionError(
            f"{{samples}} must be a positive integer, got {samples!r}", parameter="samples"
        )
    if not isinstance(seed, int) or seed < 0:
        raise OptionError(
            f"{{seed}} must be a non-negative integer, got {seed!r}", parameter="seed"
        )
    lower = tuple(float(x) for x in limits[:, 0])
    upper = tuple(float(x) for x in limits[:, 1])
    if method == "grid":
        if grid is not None and samples is not None:
            raise OptionError(
                "{samples} and {grid} both set the size of a grid: give one of them",
                parameter="grid",
            )
        if grid is not None:
            counts = list(grid)
            if len(counts) == 1:
                counts = counts * n
            if len(counts) != n:
                raise OptionError(
                    f"{{grid}} takes one value or one per moving joint ({n}), got {len(counts)}",
                    parameter="grid",
                )
            for c in counts:
                if not isinstance(c, int) or c <= 0:
                    raise OptionError(
                        f"{{grid}} values must be positive integers, got {c!r}", parameter="grid"
                    )
        elif samples is not None:
            per = max(2, int(round(samples ** (1.0 / n))))
            counts = [per] * n
        else:
            counts = [101 if n <= 3 else 10] * n
        total = math.prod(counts)
        if total > MAX_GRID_POINTS:
            raise OptionError(
                f"a {'×'.join(map(str, counts))} grid has {total:.3g} points, "
                f"more than {MAX_GRID_POINTS:.0e}; use {{method}} sobol with "
                "{samples} instead",
                parameter="grid",
            )
        return Plan("grid", total, seed, lower, upper, tuple(counts), chunk, axes, base)
    if grid is not None:
        raise OptionError(
            "{grid} goes with {method} grid; use {samples} for random/sobol", parameter="grid"
        )
    total = samples if samples is not None else 100_000
    return Plan(method, total, seed, lower, upper, (), chunk, axes, base)


def chunk(plan: Plan, index: int) -> np.ndarray:
    """One chunk of the plan's samples.

    Args:
        plan: the plan.
        index: chunk index in ``[0, plan.chunks)``.

    Returns:
        Samples ``[index·chunk, (index+1)·chunk)``, ``(k, n)`` in rad / length
        unit: every joint of the robot, held joints at their base value.
    """
    Q = _coverage(plan, index)
    if not plan.axes:
        return Q
    full = np.tile(np.array(plan.base), (len(Q), 1))
    full[:, list(plan.axes)] = Q
    return full


def _coverage(plan: Plan, index: int) -> np.ndarray:
    start = index * plan.chunk
    stop = min(plan.total, start + plan.chunk)
    lo, hi = np.array(plan.lower), np.array(plan.upper)
    if plan.method == "grid":
        # Both endpoints of every range are on the grid (θ2 = 0 and ±π for the 2R).
        idx = np.unravel_index(np.arange(start, stop), plan.grid)
        # One point on a joint: the middle of its range.
        cols = [
            lo[j] + (hi[j] - lo[j]) * (idx[j] / (c - 1) if c > 1 else np.full(stop - start, 0.5))
            for j, c in enumerate(plan.grid)
        ]
        return np.stack(cols, axis=1)
    if plan.method == "random":
        rng = np.random.default_rng(np.random.SeedSequence([plan.seed, index]))
        return lo + (hi - lo) * rng.random((stop - start, len(lo)))
    from singscan.sampling.sobol import points

    # The scrambled sequence of scipy.stats.qmc.Sobol(seed=plan.seed), indexed directly.
    return lo + (hi - lo) * points(len(lo), plan.seed, start, stop)


def chunks(plan: Plan) -> Iterator[tuple[int, np.ndarray]]:
    """All chunks in order."""
    for i in range(plan.chunks):
        yield i, chunk(plan, i)


def grid_minima(plan: Plan, index: int, values: np.ndarray) -> np.ndarray:
    """Samples of a grid chunk at a local minimum of ``values`` along the grid axes.

    A sample is a minimum when its value is at most that of each of its axis
    neighbours within the chunk (``±1`` step along any joint, none across the grid's
    edges) and below at least one of them; plateaus are not minima.

    Args:
        plan: the plan (other methods have no neighbours: nothing is returned).
        index: chunk index.
        values: ``(k,)`` one value per sample of the chunk (e.g. the σ ratio).

    Returns:
        Indices into the chunk, ascending.
    """
    values = np.asarray(values, dtype=float)
    if plan.method != "grid" or values.size == 0:
        return np.zeros(0, dtype=int)
    start = index * plan.chunk
    flat = np.arange(start, start + values.size)
    idx = np.unravel_index(flat, plan.grid)
    lowest = np.ones(values.size, dtype=bool)
    lower_than_one = np.zeros(values.size, dtype=bool)
    stride = 1
    for axis in reversed(range(len(plan.grid))):
        count = plan.grid[axis]
        for sign in (1, -1):
            at = np.arange(values.size) + sign * stride
            ok = (at >= 0) & (at < values.size)
            ok &= (idx[axis] + sign >= 0) & (idx[axis] + sign < count)
            other = values[np.where(ok, at, 0)]
            # Ties within rounding: a joint the value does not depend on (q1 of a
            # planar arm) leaves a valley floor flat along it, not one minimum.
            lowest &= ~ok | (values <= other * (1 + TIE) + TIE)
            lower_than_one |= ok & (values < other)
        stride *= count
    return np.flatnonzero(lowest & lower_than_one)
