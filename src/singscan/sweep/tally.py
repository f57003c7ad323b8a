"""Tallies: a sweep's running totals, chunk results merged in any order to the same totals.

A sweep's chunks can finish in any order (a pool, a cluster, shards on
different machines, a resumed checkpoint).  A :class:`Tally` keeps what each
chunk contributed keyed by its chunk index, so that merging is associative and
commutative, and hands the aggregation (:mod:`singscan.sweep.aggregation`) exactly
the state that adding the chunks in chunk order gives: counters and
histograms are sums; the worst samples are the first ``WORST`` by (σ ratio,
chunk, position), which is what a stable sort in chunk order keeps
(:attr:`Tally.worst_samples`); refined points (:attr:`Tally.refined_points`)
and per-sample arrays (:attr:`Tally.sample_arrays`) are listed in chunk order.
Only fixed-size state grows with the sweep; refined points are capped per
chunk; per-sample arrays are kept only when asked for, or handed to a sink
(``--out``) as each chunk is added (in the order added: the driver delivers
them in sample order).

A tally is also the unit of persistence: its JSON form (exact floats, sparse
histograms, ``null`` for κ = ∞) is a checkpoint chunk file and a shard's
partial result.  Per-sample arrays are kept in memory only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from singscan.singular_set.refinement import Refined
from singscan.sweep.result import HIST_EDGES, WORST, ChunkResult, SampleSink

BINS = len(HIST_EDGES) - 1
Worst = tuple[float, float, float, list[float]]


class Tally:
    """Chunk results merged by chunk index (see the module docstring).

    Args:
        keep_samples: keep each chunk's per-sample arrays (in memory).
        sink: hand each added chunk's per-sample arrays to it first (a chunk
            it has not taken, say on an interrupt, is not counted).

    Attributes:
        chunks: indices of the chunks merged so far.
    """

    def __init__(self, keep_samples: bool = False, sink: SampleSink | None = None) -> None:
        self.sink = sink
        self.chunks: set[int] = set()
        self.samples = self.singular = self.ill = self.gimbal = self.in_band = 0
        self.hist_ratio = np.zeros(BINS, dtype=np.int64)
        self.hist_smin = np.zeros(BINS, dtype=np.int64)
        # (σ ratio, chunk, position in the chunk's list, entry), sorted, at most WORST.
        self.worst: list[tuple[float, int, int, Worst]] = []
        self.refined: dict[int, list[Refined]] = {}
        self.share: dict[int, float] = {}
        self.per_sample: dict[int, dict[str, np.ndarray]] | None = {} if keep_samples else None

    def add(self, r: ChunkResult) -> None:
        """Merge one chunk result.

        Raises:
            ValueError: the chunk was merged already.
        """
        if r.index in self.chunks:
            raise ValueError(f"chunk {r.index} merged twice")
        if self.sink is not None and r.arrays is not None:
            self.sink.add(r.arrays)
        one = Tally(self.per_sample is not None)
        one.chunks = {r.index}
        one.samples, one.singular, one.ill = r.count, r.singular, r.ill
        one.gimbal, one.in_band = r.gimbal, r.in_band
        one.hist_ratio = np.asarray(r.hist_ratio, dtype=np.int64)
        one.hist_smin = np.asarray(r.hist_smin, dtype=np.int64)
        one.worst = [(w[0], r.index, k, w) for k, w in enumerate(r.worst)]
        one.refined = {r.index: list(r.refined)}
        if r.refined:
            # Each refined point stands for an equal share of its chunk's band samples.
            one.share = {r.index: r.in_band / len(r.refined)}
        if one.per_sample is not None and r.arrays is not None:
            one.per_sample[r.index] = r.arrays
        self.merge(one)

    def merge(self, other: Tally) -> None:
        """Merge another tally into this one (in place).

        Raises:
            ValueError: the two tallies share a chunk.
        """
        common = self.chunks & other.chunks
        if common:
            raise ValueError(f"chunk {min(common)} merged twice")
        self.chunks |= other.chunks
        self.samples += other.samples
        self.singular += other.singular
        self.ill += other.ill
        self.gimbal += other.gimbal
        self.in_band += other.in_band
        self.hist_ratio = self.hist_ratio + other.hist_ratio
        self.hist_smin = self.hist_smin + other.hist_smin
        self.worst = sorted(self.worst + other.worst, key=lambda w: w[:3])[:WORST]
        self.refined.update(other.refined)
        self.share.update(other.share)
        if self.per_sample is not None and other.per_sample is not None:
            self.per_sample.update(other.per_sample)

    @property
    def worst_samples(self) -> list[Worst]:
        """The ``WORST`` smallest-ratio samples (ratio, σ_min, κ, q), as a
        stable sort in chunk order lists them."""
        return [w[3] for w in self.worst]

    @property
    def refined_points(self) -> list[Refined]:
        """The refined points of every chunk, in chunk order."""
        return [p for i in sorted(self.refined) for p in self.refined[i]]

    @property
    def sample_arrays(self) -> list[dict[str, np.ndarray]] | None:
        """Each kept chunk's per-sample arrays, in chunk order (``None``: not kept)."""
        if self.per_sample is None:
            return None
        return [self.per_sample[i] for i in sorted(self.per_sample)]

    # -- JSON ------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """The ``tally`` object of partial results (``singscan schema partial``)."""
        return {
            "chunks": sorted(self.chunks),
            "samples": self.samples,
            "singular": self.singular,
            "ill_conditioned": self.ill,
            "gimbal_lock": self.gimbal,
            "in_band": self.in_band,
            "hist_sigma_ratio": _sparse(self.hist_ratio),
            "hist_sigma_min": _sparse(self.hist_smin),
            "worst": [
                {
                    "sigma_ratio": ratio,
                    "chunk": index,
                    "position": pos,
                    "sigma_min": w[1],
                    "condition_number": w[2] if math.isfinite(w[2]) else None,
                    "q": list(w[3]),
                }
                for ratio, index, pos, w in self.worst
            ],
            "refined": {
                str(i): [
                    {
                        "q": p.q.tolist(),
                        "normal": p.normal.tolist(),
                        "sample": p.sample,
                        "singular_sample": p.singular_sample,
                        "weight": p.weight,
                    }
                    for p in pts
                ]
                for i, pts in sorted(self.refined.items())
            },
            "share": {str(i): s for i, s in sorted(self.share.items())},
        }

    @classmethod
    def from_json(cls, obj: Any) -> Tally:
        """Inverse of :meth:`to_json` (without per-sample arrays).

        Raises:
            ValueError: ``obj`` is not a well-formed tally.
        """
        try:
            t = cls()
            t.chunks = {_int(i) for i in obj["chunks"]}
            if len(t.chunks) != len(obj["chunks"]):
                raise ValueError("repeated chunk")
            t.samples = _int(obj["samples"])
            t.singular = _int(obj["singular"])
            t.ill = _int(obj["ill_conditioned"])
            t.gimbal = _int(obj["gimbal_lock"])
            t.in_band = _int(obj["in_band"])
            t.hist_ratio = _dense(obj["hist_sigma_ratio"])
            t.hist_smin = _dense(obj["hist_sigma_min"])
            for w in obj["worst"]:
                kappa = math.inf if w["condition_number"] is None else float(w["condition_number"])
                entry = (float(w["sigma_ratio"]), float(w["sigma_min"]), kappa, _floats(w["q"]))
                t.worst.append((entry[0], _int(w["chunk"]), _int(w["position"]), entry))
            t.worst.sort(key=lambda w: w[:3])
            for key, pts in obj["refined"].items():
                t.refined[_int(key)] = [
                    Refined(
                        np.array(_floats(p["q"])),
                        np.array(_floats(p["normal"])),
                        _int(p["sample"]),
                        bool(p["singular_sample"]),
                        weight=_int(p["weight"]),
                    )
                    for p in pts
                ]
            t.share = {_int(k): float(v) for k, v in obj["share"].items()}
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"not a tally: {type(exc).__name__}: {exc}") from None
        if not (set(t.refined) <= t.chunks and set(t.share) <= t.chunks):
            raise ValueError("not a tally: refined points of chunks it does not cover")
        return t


def _int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise ValueError(f"expected an integer, got {value!r}")
    out = int(value)
    if out < 0:
        raise ValueError(f"expected a non-negative integer, got {out}")
    return out


def _floats(values: Any) -> list[float]:
    out = [float(v) for v in values]
    if not all(math.isfinite(v) for v in out):
        raise ValueError("non-finite value")
    return out


def _sparse(hist: np.ndarray) -> dict[str, list[int]]:
    bins = np.flatnonzero(hist)
    return {"bins": bins.tolist(), "counts": hist[bins].tolist()}


def _dense(obj: Any) -> np.ndarray:
    bins = [_int(b) for b in obj["bins"]]
    counts = [_int(c) for c in obj["counts"]]
    if len(bins) != len(counts) or any(b >= BINS for b in bins):
        raise ValueError("histogram bins out of range")
    hist = np.zeros(BINS, dtype=np.int64)
    np.add.at(hist, np.array(bins, dtype=int), np.array(counts, dtype=np.int64))
    return hist
