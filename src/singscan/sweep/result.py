"""What a sweep produces: its settings, each chunk's contribution, their running
totals and the aggregated result with its ``singscan.sweep/1`` JSON.

Chunk results are merged by chunk index (:class:`singscan.sweep.tally.Tally`), so the
result does not depend on how many workers computed them nor in which order they
finished; :mod:`singscan.sweep.aggregation` turns the totals into the
:class:`SweepResult`.  Statistics of the σ ratio and σ_min come from fixed-size
log10 histograms (0.01-decade bins over the regular samples), so memory does not
grow with the sweep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from singscan._util.json_safe import finite
from singscan.classify.analysis import Settings
from singscan.defaults import DEFAULT_BAND, DEFAULT_CLASSIFY_MAX
from singscan.exceptions import OptionError
from singscan.model.robot import Robot
from singscan.sampling.plan import Plan
from singscan.singular_set.families import Family
from singscan.singular_set.refinement import Refined

#: Non-singular band samples refined per sweep (each chunk refines its share).
DEFAULT_REFINE_MAX = 1000
#: Members of each family classified exactly (chosen to cover the family).
DEFAULT_CLASSIFY_PER_FAMILY = 6
#: Histogram of log10(σ ratio) and log10 σ_min: bins over [-17, 1].
HIST_EDGES = np.linspace(-17.0, 1.0, 1801)
WORST = 10


@dataclass(frozen=True)
class SweepSettings:
    """How a sweep treats its samples (on top of the per-configuration Settings).

    Attributes:
        band: σ_min/σ_max threshold in (0, 1) below which a sample is
            near-singular and refined onto the singular set (unit-free).
        refine_max: near-singular samples refined per sweep.
        classify_per_family: members of each family classified exactly.
        classify_max: points classified per sweep at most (≥ 0), all families
            together; past it the first picks of every family come first and a
            family left with none is ``unclassified``
            (:func:`singscan.singular_set.families.classify_families`).
        keep_samples: keep per-sample arrays (``--out``, maps).
        structure: also say per family whether the set and its class are structural
            or accidental (:mod:`singscan.singular_set.structure`; costs a few classifications
            per family).
        tilt: also say per family whether the set survives tilting the joint axes
            by 1e-3 rad (:func:`singscan.singular_set.structure.axis_structure`): which families
            exist only because axes are exactly parallel or intersecting.

    Raises:
        OptionError: ``band`` outside (0, 1); ``classify_max`` not a
            non-negative integer.
    """

    band: float = DEFAULT_BAND
    refine_max: int = DEFAULT_REFINE_MAX
    classify_per_family: int = DEFAULT_CLASSIFY_PER_FAMILY
    classify_max: int = DEFAULT_CLASSIFY_MAX
    keep_samples: bool = False
    structure: bool = False
    tilt: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.band) and 0 < self.band < 1):
            raise OptionError(f"{{band}} must be in (0, 1), got {self.band!r}", parameter="band")
        m = self.classify_max
        if isinstance(m, bool) or not isinstance(m, int) or m < 0:
            raise OptionError(
                f"{{classify_max}} must be a non-negative integer, got {m!r}",
                parameter="classify_max",
            )


class SampleSink(Protocol):
    """Where per-sample arrays go as chunks finish (e.g.
    :class:`singscan.sweep.samples_file.SampleWriter`), in sample order."""

    def add(self, arrays: dict[str, np.ndarray]) -> None: ...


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

    # Pickled compactly (a worker's result crosses a pipe): each histogram as
    # its non-zero span in the smallest unsigned type that holds its counts,
    # ~1/20 of the two 1800-bin int64 arrays.
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        for key in _HISTS:
            state[key] = _pack(state[key])
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        for key in _HISTS:
            state[key] = _unpack(state[key])
        self.__dict__.update(state)


_HISTS = ("hist_ratio", "hist_smin")


def _pack(hist: np.ndarray) -> tuple[int, int, np.ndarray]:
    nz = np.flatnonzero(hist)
    if nz.size == 0:
        return len(hist), 0, np.zeros(0, dtype=np.uint8)
    span = hist[nz[0] : nz[-1] + 1]
    return len(hist), int(nz[0]), span.astype(np.min_scalar_type(int(span.max())))


def _unpack(packed: Any) -> np.ndarray:
    if isinstance(packed, np.ndarray):
        return packed
    size, start, span = packed
    hist = np.zeros(size, dtype=np.int64)
    hist[start : start + len(span)] = span
    return hist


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
    #: Whether ``classify_max`` stopped the classification before every family
    #: had its ``classify_per_family`` points (twice that when mixed).
    classification_cut: bool = False
    #: Wall time of the classification (s), after ``elapsed`` (which covers the
    #: evaluation); not in the JSON, whose only timings are elapsed_s and the rate.
    classification_s: float = 0.0
    #: Where the per-sample arrays were streamed, if anywhere.
    sample_sink: SampleSink | None = None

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
                "classify_max": self.sweep.classify_max,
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
                "classification_cut": self.classification_cut,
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
