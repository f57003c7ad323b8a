"""sweep_result: what crosses a pipe from a worker comes back the same."""

from __future__ import annotations

import pickle

import numpy as np

from singscan.singular_set.refinement import Refined
from singscan.sweep.result import HIST_EDGES, ChunkResult

BINS = len(HIST_EDGES) - 1


def _result(hist_ratio: np.ndarray, hist_smin: np.ndarray) -> ChunkResult:
    refined = [Refined(np.array([0.1, 0.2]), np.array([1.0, 0.0]), 3, True, weight=2)]
    worst = [(1e-9, 1e-9, 1e9, [0.1, 0.2])]
    return ChunkResult(4, 100, 2, 1, 0, 5, hist_ratio, hist_smin, worst, refined)


def test_a_pickled_chunk_result_has_the_same_histograms_and_fields():
    rng = np.random.default_rng(3)
    sparse = np.zeros(BINS, dtype=np.int64)
    sparse[[7, 900, 1799]] = [1, 70_000, 5 * 2**32]  # counts beyond 16 and 32 bits
    cases = [
        (np.zeros(BINS, dtype=np.int64), np.zeros(BINS, dtype=np.int64)),
        (sparse, np.bincount(rng.integers(600, 700, 16_384), minlength=BINS)),
        (np.ones(BINS, dtype=np.int64), sparse[::-1].copy()),
    ]
    for ratio, smin in cases:
        r = _result(ratio, smin)
        back = pickle.loads(pickle.dumps(r, protocol=pickle.HIGHEST_PROTOCOL))
        for got, want in ((back.hist_ratio, ratio), (back.hist_smin, smin)):
            assert got.dtype == np.int64 and np.array_equal(got, want)
        assert (back.index, back.count, back.singular, back.ill, back.gimbal, back.in_band) == (
            4,
            100,
            2,
            1,
            0,
            5,
        )
        assert back.worst == r.worst and back.arrays is None
        assert np.array_equal(back.refined[0].q, r.refined[0].q)
        assert back.refined[0].weight == 2
        assert r.hist_ratio is ratio  # pickling leaves the original alone


def test_a_typical_chunk_result_pickles_to_a_few_kilobytes():
    """Two 1800-bin int64 histograms are 28.8 kB; a chunk's counts span a few
    hundred bins and fit 16 bits."""
    rng = np.random.default_rng(4)
    ratio = np.bincount(rng.integers(1100, 1700, 16_384), minlength=BINS)
    smin = np.bincount(rng.integers(1000, 1700, 16_384), minlength=BINS)
    assert len(pickle.dumps(_result(ratio, smin))) < 4000
