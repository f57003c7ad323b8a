"""Grouping refined points into families (singscan.grouping), against the planar 3R's
and the UR5's singular sets derived by hand."""

from __future__ import annotations

import math

from singscan import analyze
from singscan.sampling import make_plan
from singscan.sweep import run_sweep

LINKS = (1.0, 0.8, 0.5)


def test_3r_sweep_finds_four_separate_sets_and_agrees_with_check(robot_3r):
    """The four sets (q2, q3) ∈ {0, ±π}², q1 free: the tip is at r = |1 ± 0.8 ± 0.5| from
    the base, i.e. 2.3 (the largest reach: boundary), 1.3, 0.7 and 0.3 while the reach
    is [0, 2.3] (inside: interior).  Every classified member's class is the one
    `check` gives at that configuration."""
    res = run_sweep(robot_3r, make_plan(robot_3r.limits, "grid", None, (61, 61, 61), 0))
    fams = [f for f in res.families if f.key.kind == "fixed"]
    found = {}
    for f in fams:
        assert [x.index for x in f.fixed] == [1, 2]
        v2, v3 = (x.value for x in f.fixed)
        r = abs(LINKS[0] + LINKS[1] * math.cos(v2) + LINKS[2] * math.cos(v2 + v3))
        found[round(r, 3)] = f.classification
    assert found == {2.3: "boundary", 1.3: "interior", 0.7: "interior", 0.3: "interior"}
    assert not [f for f in res.families if f.key.kind == "surface"]
    for f in fams:
        for kind, q in f.examples.items():
            assert analyze(robot_3r, q).classification.kind == kind
