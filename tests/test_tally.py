"""Tallies: chunk results merged in any order, or through JSON, give exactly the
accumulator of the chunks added in chunk order."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest

from singscan.analysis import Settings, generic_rank
from singscan.loading import load_robot
from singscan.sampling import make_plan
from singscan.sweep import Accumulator, SweepSettings, run_chunk
from singscan.tally import Tally


@pytest.fixture(scope="module")
def chunks():
    robot = load_robot("planar_2r")
    # A grid with singular lines in several chunks: ties in σ ratio (exact zeros) across chunks.
    plan = make_plan(robot.limits, "grid", None, [61], 0, chunk=500)
    rg = generic_rank(robot, Settings().tol)
    return [run_chunk(robot, plan, i, Settings(), SweepSettings(), rg) for i in range(plan.chunks)]


def state(acc: Accumulator) -> dict:
    return {
        "counts": (acc.chunks, acc.samples, acc.singular, acc.ill, acc.gimbal, acc.in_band),
        "hist": (acc.hist_ratio.tolist(), acc.hist_smin.tolist()),
        "worst": acc.worst,
        "refined": [(p.q.tolist(), p.normal.tolist(), p.sample, p.weight) for p in acc.refined],
        "share": acc.share,
    }


def in_order(chunks) -> Accumulator:
    acc = Accumulator(False)
    for r in chunks:
        acc.add(r)
    return acc


def test_any_order_gives_the_ordered_accumulator(chunks):
    expected = state(in_order(chunks))
    assert sum(1 for w in expected["worst"] if w[0] == 0.0) > 1  # ties to break
    shuffled = list(chunks)
    random.Random(3).shuffle(shuffled)
    tally = Tally()
    for r in shuffled:
        tally.add(r)
    assert state(tally.to_accumulator()) == expected


def test_merging_tallies_and_json_round_trip(chunks):
    expected = state(in_order(chunks))
    parts = [Tally() for _ in range(3)]
    for r in chunks:
        parts[r.index % 3].add(r)
    merged = Tally()
    for part in reversed(parts):
        text = json.dumps(part.to_json(), allow_nan=False)
        merged.merge(Tally.from_json(json.loads(text)))
    assert state(merged.to_accumulator()) == expected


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
