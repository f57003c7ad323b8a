"""singscan.engines.workers: the worker-count model of ``--workers auto`` and the batches
chunks are dealt out in."""

from __future__ import annotations


def test_auto_workers_use_one_process_where_more_cannot_pay_off():
    from singscan.engines.workers import (
        POOL_START,
        REFINE_COST,
        WORKER_RATE,
        auto_workers,
        resolve_workers,
    )

    assert auto_workers(1000, "numba", 2) == 1
    assert auto_workers(0, "numba", 2) == 1
    assert auto_workers(10**7, "numba", 2) == 2
    assert auto_workers(10**7, "numba", 1) == 1
    # Many cores: t₁/w + w c is least near w = √(t₁/c) ≈ 14, not at 16.
    assert 8 < auto_workers(10**7, "numba", 16) < 16
    # One chunk, or a second one of a few samples, leaves nothing to share out.
    assert auto_workers(16_384, "numpy", 2) == 1
    assert auto_workers(16_384 + 100, "numpy", 2) == 1
    # Three chunks, the last nearly empty: the busiest of 2 workers still has 2 of them.
    assert auto_workers(2 * 16_384 + 100, "numpy", 2) == 1
    assert auto_workers(2 * 16_384 + 100, "numpy", 3) == 3
    # Two equal chunks: t₁/2 + 2c < 0.9 t₁  <=>  t₁ > 5c, which a numpy sweep's
    # refinement alone exceeds; a spawned pool (c > 1 s) does not pay off.
    rate, refine, cost = WORKER_RATE["numpy"], REFINE_COST["numpy"], POOL_START["fork"]
    assert refine + 2 * 16_384 / rate > 5 * cost
    assert auto_workers(2 * 16_384, "numpy", 2) == 2
    assert auto_workers(2 * 16_384, "numpy", 2, "spawn") == 1
    assert auto_workers(10**6, "numba", 2, "spawn") == 1  # spawning imports everything again
    assert auto_workers(10**5, "numpy", 2, chunk=10**5) == 1  # one chunk of the caller's size
    assert resolve_workers("auto", samples=500) == 1
    assert resolve_workers("3", samples=500) == 3  # an explicit count is obeyed


def test_schedule_covers_every_chunk_once_in_order_and_ends_with_single_chunks():
    from singscan.engines.workers import MAX_BATCH, schedule

    for n, w in ((0, 2), (1, 2), (7, 2), (611, 2), (611, 8), (100, 1)):
        got = schedule(range(n), w)
        assert [i for b in got for i in b] == list(range(n))
        assert all(1 <= len(b) <= MAX_BATCH for b in got)
        if n >= 4 * w:  # the last 4w chunks go one by one: workers finish within a chunk
            assert all(len(b) == 1 for b in got[-w:])
    assert len(schedule(range(611), 2)) < 611 / 4  # few messages from a long sweep
    assert schedule([5, 9, 12], 1, most=2) == [[5], [9], [12]]


def test_plan_workers_splits_auto_between_chunks_and_classification(monkeypatch):
    """``auto``: the chunk count from the cost model, every usable core for the
    classification; a count: that count for both."""
    import pytest

    import singscan.engines.workers as workers
    from singscan.exceptions import OptionError

    monkeypatch.setattr(workers, "cores", lambda: 4)
    assert workers.plan_workers("auto", 1000, "numpy") == (1, 4)  # one chunk
    from singscan.exceptions import MissingExtraError
    from singscan.kernels.backend import numba_module

    if numba_module() is not None:
        assert workers.plan_workers(" AUTO ", 10**7, "numba")[1] == 4
        assert workers.plan_workers("auto", 10**7, "numba")[0] > 1
    else:  # the suite on the numpy path: asking for numba names the extra
        with pytest.raises(MissingExtraError, match="singscan\\[fast\\]"):
            workers.plan_workers("auto", 10**7, "numba")
    assert workers.plan_workers(3, 1000, "numpy") == (3, None)
    assert workers.plan_workers("2", 1000, "numpy") == (2, None)
    with pytest.raises(OptionError):
        workers.plan_workers("0", 1000, "numpy")
