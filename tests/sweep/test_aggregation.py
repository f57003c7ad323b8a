"""The classification pool handed to the aggregation: a sweep's classification
shared out among processes gives the classes of one process, and the known
classes of the 2R."""

from __future__ import annotations

import math
import signal

import numpy as np

import singscan.engines.pools as pools
from singscan.classify.analysis import Settings
from singscan.classify.classification import classify_many
from singscan.engines.pools import SHARED_CLASSIFY_MIN, ClassifyPool
from singscan.measures.metrics import numerical_rank


def _points(robot, qs):
    out = []
    for q in qs:
        q = np.asarray(q, dtype=float)
        U, s, Vt = np.linalg.svd(robot.jacobian(q))
        out.append((q, U, Vt, int(numerical_rank(s, Settings().tol)), s))
    return out


def test_shared_classification_equals_one_process_and_the_2r_classes(robot_2r, monkeypatch):
    """Equal links: θ2 = 0 puts the hand on the outer circle |p| = 2ℓ (boundary);
    θ2 = π at the origin, inside the disk the arm reaches (interior)."""
    rng = np.random.default_rng(11)
    t1 = rng.uniform(-math.pi, math.pi, 12)
    qs = [(a, 0.0) for a in t1[:5]] + [(a, math.pi) for a in t1[5:10]] + [(t1[10], 1.0)]
    points = _points(robot_2r, qs)
    assert len(points) >= SHARED_CLASSIFY_MIN
    probe = Settings().probe
    want = classify_many(robot_2r, points, 2, probe)
    # Two cores even on a one-core runner, so that a helper is forked.
    monkeypatch.setattr(pools, "cores", lambda: 2)
    got = ClassifyPool(2)(robot_2r, points, 2, probe)
    assert [c.kind for c in got] == ["boundary"] * 5 + ["interior"] * 5 + ["regular"]
    assert [repr(c) for c in got] == [repr(c) for c in want]

    # One worker, or too few points to repay a helper: no process is started.
    import multiprocessing

    def no_pool(*args, **kwargs):
        raise AssertionError("a helper process was started")

    monkeypatch.setattr(multiprocessing, "get_context", no_pool)
    assert [repr(c) for c in ClassifyPool(1)(robot_2r, points, 2, probe)] == list(map(repr, want))
    few = points[: SHARED_CLASSIFY_MIN - 1]
    assert [c.kind for c in ClassifyPool(2)(robot_2r, few, 2, probe)] == [
        c.kind for c in want[: len(few)]
    ]


def test_a_one_worker_sweep_may_share_its_classification(robot_2r, monkeypatch):
    """run_sweep(workers=1, classify_workers=2) (``--workers auto`` on a sweep too small
    for a chunk pool) forks a classification helper, and its families and counts are
    those of one process: θ2 = 0 a boundary, θ2 = ±π interior (equal links)."""
    import multiprocessing

    from singscan.engines.driver import run_sweep
    from singscan.sampling.plan import make_plan

    plan = make_plan(robot_2r.limits, "grid", None, [61, 61], 0)
    alone = run_sweep(robot_2r, plan)
    # Verdicts read from the cache would need no helper: this is about the pool.
    monkeypatch.setenv("SINGSCAN_CACHE", "0")
    monkeypatch.setattr(pools, "cores", lambda: 2)
    started = []
    real = multiprocessing.get_context

    def watched(method=None):
        started.append(method)
        return real(method)

    monkeypatch.setattr(multiprocessing, "get_context", watched)
    shared = run_sweep(robot_2r, plan, classify_workers=2)
    assert started == ["fork"]  # the chunks ran here; one helper classified
    assert shared.counts == alone.counts
    kinds = [(f.key.sort_text(), f.classes) for f in shared.families]
    assert kinds == [(f.key.sort_text(), f.classes) for f in alone.families]
    by_value = {round(abs(f.key.value), 6): set(f.classes) for f in shared.families}
    assert by_value == {0.0: {"boundary"}, round(math.pi, 6): {"interior"}}


def test_an_interrupt_while_the_helpers_stop_keeps_the_finished_classes(robot_2r, monkeypatch):
    """Every point classified, then an interrupt while the helper processes stop
    (recorded by the teardown, not raised): the sweep is partial, its families keep
    their classes (a finished computation is not thrown away)."""
    import time

    import singscan._util.signals as signals
    from singscan.engines.driver import run_sweep
    from singscan.sampling.plan import make_plan

    monkeypatch.setenv("SINGSCAN_CACHE", "0")  # probed, not read from the cache
    monkeypatch.setattr(pools, "cores", lambda: 2)
    real = pools.teardown

    def interrupted_teardown(pool):
        real(pool)
        signals._first[:] = [(signal.SIGINT, time.monotonic())]  # what the handler records
        return True

    monkeypatch.setattr(pools, "teardown", interrupted_teardown)
    monkeypatch.setattr(signals, "_first", [])
    plan = make_plan(robot_2r.limits, "grid", None, [61, 61], 0)
    res = run_sweep(robot_2r, plan, classify_workers=2)
    assert res.partial
    by_value = {round(abs(f.key.value), 6): set(f.classes) for f in res.families}
    assert by_value == {0.0: {"boundary"}, round(math.pi, 6): {"interior"}}
