"""Tallies: chunk results merged in any order, or through JSON, give exactly the
totals of the chunks added in chunk order (summed here, by hand)."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest

from singscan.classify.analysis import Settings, generic_rank
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan
from singscan.sweep.chunk import run_chunk
from singscan.sweep.result import WORST, SweepSettings
from singscan.sweep.tally import Tally


@pytest.fixture(scope="module")
def chunks():
    robot = load_robot("planar_2r")
    # A grid with singular lines in several chunks: ties in σ ratio (exact zeros) across chunks.
    plan = make_plan(robot.limits, "grid", None, [61], 0, chunk=500)
    rg = generic_rank(robot, Settings().tol)
    return [run_chunk(robot, plan, i, Settings(), SweepSettings(), rg) for i in range(plan.chunks)]


def state(t: Tally) -> dict:
    return {
        "counts": (len(t.chunks), t.samples, t.singular, t.ill, t.gimbal, t.in_band),
        "hist": (t.hist_ratio.tolist(), t.hist_smin.tolist()),
        "worst": t.worst_samples,
        "refined": [
            (p.q.tolist(), p.normal.tolist(), p.sample, p.weight) for p in t.refined_points
        ],
        "share": t.share,
    }


def in_order(chunks) -> dict:
    """The totals of the chunks taken in chunk order: sums, the first WORST samples
    of a stable sort by σ ratio, the refined points one chunk after another."""
    chunks = sorted(chunks, key=lambda r: r.index)
    worst = sorted([w for r in chunks for w in r.worst], key=lambda w: w[0])[:WORST]
    return {
        "counts": (
            len(chunks),
            *(sum(getattr(r, k) for r in chunks) for k in ("count", "singular", "ill")),
            *(sum(getattr(r, k) for r in chunks) for k in ("gimbal", "in_band")),
        ),
        "hist": (
            sum(np.asarray(r.hist_ratio, dtype=np.int64) for r in chunks).tolist(),
            sum(np.asarray(r.hist_smin, dtype=np.int64) for r in chunks).tolist(),
        ),
        "worst": worst,
        "refined": [
            (p.q.tolist(), p.normal.tolist(), p.sample, p.weight) for r in chunks for p in r.refined
        ],
        "share": {r.index: r.in_band / len(r.refined) for r in chunks if r.refined},
    }


def test_any_order_gives_the_ordered_accumulator(chunks):
    expected = in_order(chunks)
    assert sum(1 for w in expected["worst"] if w[0] == 0.0) > 1  # ties to break
    shuffled = list(chunks)
    random.Random(3).shuffle(shuffled)
    tally = Tally()
    for r in shuffled:
        tally.add(r)
    assert state(tally) == expected


def test_merging_tallies_and_json_round_trip(chunks):
    expected = in_order(chunks)
    parts = [Tally() for _ in range(3)]
    for r in chunks:
        parts[r.index % 3].add(r)
    merged = Tally()
    for part in reversed(parts):
        text = json.dumps(part.to_json(), allow_nan=False)
        merged.merge(Tally.from_json(json.loads(text)))
    assert state(merged) == expected


def test_a_chunk_counts_once(chunks):
    tally = Tally()
    tally.add(chunks[0])
    with pytest.raises(ValueError, match="chunk 0"):
        tally.add(chunks[0])


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d.pop("samples"),
        lambda d: d["hist_sigma_ratio"].update(bins=[5000], counts=[1]),
        lambda d: d.update(chunks=[0, 0]),
        lambda d: d.update(samples=-1),
        lambda d: d["worst"][0].update(q=["x"]),
    ],
)
def test_malformed_json_is_refused(chunks, edit):
    t = Tally()
    t.add(chunks[0])
    obj = t.to_json()
    edit(obj)
    with pytest.raises(ValueError, match="not a tally"):
        Tally.from_json(obj)


def test_infinite_condition_number_is_null_in_json(chunks):
    t = Tally()
    t.add(chunks[0])
    kappas = [w["condition_number"] for w in t.to_json()["worst"]]
    assert None in kappas  # singular samples: κ = ∞
    back = Tally.from_json(t.to_json())
    assert np.isinf([w[3][2] for w in back.worst]).any()


def test_a_sink_gets_each_chunks_arrays_first_and_a_refused_chunk_is_not_counted(chunks):
    class Sink:
        def __init__(self, refuse_at: int) -> None:
            self.got: list[int] = []
            self.refuse_at = refuse_at

        def add(self, arrays) -> None:
            if len(self.got) == self.refuse_at:
                raise KeyboardInterrupt  # e.g. an interrupt while the file is written
            self.got.append(int(arrays["index"][0]))

    sink = Sink(refuse_at=2)
    tally = Tally(keep_samples=False, sink=sink)
    with_arrays = [
        type(r)(**{**r.__dict__, "arrays": {"index": np.array([r.index])}}) for r in chunks[:3]
    ]
    for r in with_arrays[:2]:
        tally.add(r)
    with pytest.raises(KeyboardInterrupt):
        tally.add(with_arrays[2])
    assert sink.got == [0, 1]
    assert tally.chunks == {0, 1}  # the third chunk, not taken by the sink, is not counted
    assert tally.sample_arrays is None  # handed on, not kept
