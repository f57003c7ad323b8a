"""Singular families (singscan.families): sets that fix several joints at once, and
mixed families, against closed-form facts of the planar 3R and the UR5."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import UR5_BASE_Q, with_joint
from singscan import analyze
from singscan.analysis import Settings, generic_rank
from singscan.families import (
    Family,
    FamilyKey,
    FixedJoint,
    Refined,
    classify_families,
    normal_magnitudes,
    normal_space,
    normals,
    refine,
    refine_many,
)
from singscan.loading import load_robot
from singscan.sampling import make_plan
from singscan.sweep import run_sweep

LINKS = (1.0, 0.8, 0.5)


def _angle_close(a, b, tol=0.05):
    return abs(math.atan2(math.sin(a - b), math.cos(a - b))) < tol


def test_3r_collinear_postures_have_codimension_two(robot_3r):
    """Planar 3R, task xy: rank 1 needs all three links collinear, i.e. q2 ∈ {0, π} *and*
    q3 ∈ {0, π}: a set of codimension 2 whose normal space is spanned by the q2 and q3
    axes (q1 is free)."""
    rg = generic_rank(robot_3r)
    for q2, q3 in [(0, 0), (0, math.pi), (math.pi, 0), (math.pi, math.pi)]:
        N = normal_space(robot_3r, np.array([0.4, q2, q3]), rg, 1e-6)
        assert N.shape == (3, 2)
        np.testing.assert_allclose(np.einsum("jc,jc->j", N, N), [0, 1, 1], atol=1e-3)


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


def _member(q):
    return Refined(
        q=np.asarray(q, dtype=float), normal=np.eye(6)[2], sample=0, singular_sample=True
    )


def test_a_family_whose_members_disagree_is_mixed(ur5):
    """The UR5 elbow = 0 family: at base (a) the pose is on the boundary, at base (b)
    another IK branch reaches past the stretched elbow (interior; both derived with
    independent IK in test_classify).  A family holding both is reported as mixed with
    the count of each class, one example per class and each class's joint ranges."""
    a = with_joint(UR5_BASE_Q, 2, 0.0)
    b = with_joint(np.array([-1.2, -2.0, 0.8, 1.3, -0.6, 2.0]), 2, 0.0)
    fam = Family(
        FamilyKey("fixed", (2,), 0.0),
        (FixedJoint(2, "elbow_joint", 0.0, True),),
        ["elbow_joint"],
        [_member(a), _member(b)],
    )
    n = classify_families(ur5, [fam], generic_rank(ur5), Settings(), per_family=2)
    assert n == 2
    assert fam.classification == "mixed" and fam.mixed
    assert fam.kinds == {"boundary": 1, "interior": 1}
    np.testing.assert_allclose(fam.examples["boundary"], a)
    np.testing.assert_allclose(fam.examples["interior"], b)
    assert fam.regions["boundary"]["shoulder_pan_joint"] == [pytest.approx(a[0])] * 2
    assert "elbow_joint" not in fam.regions["boundary"]
    doc = fam.to_json(ur5, 10)
    assert doc["classification"] == "mixed" and doc["majority"] in ("boundary", "interior")
    import json
    from importlib.resources import files

    import jsonschema

    schema = json.loads(files("singscan").joinpath("schemas/sweep.json").read_text())
    jsonschema.validate(doc, schema["properties"]["families"]["items"])


def test_sweep_table_says_mixed_with_counts(robot_3r):
    """The human table prints a mixed family as 'mixed — boundary 2 / interior 4'."""
    from io import StringIO

    from rich.console import Console

    from singscan.report import render_sweep

    res = run_sweep(robot_3r, make_plan(robot_3r.limits, "random", 3000, None, 0))
    f = res.families[0]
    f.kinds = {"boundary": 2, "interior": 4}
    buf = StringIO()
    render_sweep(res, Console(file=buf, width=200))
    assert "mixed — boundary 2 / interior 4" in buf.getvalue()


def test_separation_names_a_one_joint_threshold(robot_3r):
    from singscan.families import _separation

    P = np.array([[0.1, 0.0, 0.0], [0.4, 0.0, 0.0], [1.0, 0.0, 0.0], [1.6, 0.0, 0.0]])
    kinds = ["boundary", "boundary", "interior", "interior"]
    assert _separation(robot_3r, P, kinds) == "boundary where joint1 < 0.700, interior above"
    assert _separation(robot_3r, P, ["boundary", "interior", "boundary", "interior"]) == ""


# -- refinement onto the singular set, one point or many at once ----------------


@pytest.fixture(scope="module")
def r2():
    return load_robot()


def test_many_2r_samples_land_on_theta2_zero_or_pi(r2):
    rng = np.random.default_rng(3)
    Q0 = np.column_stack([rng.uniform(-3, 3, 40), rng.uniform(-0.01, 0.01, 40)])
    Q0[::2, 1] += np.pi - 0.02  # half of them near θ2 = π
    out = refine_many(r2, Q0, 2, 1e-6)
    assert all(q is not None for q in out)
    for q0, q in zip(Q0, out):
        target = 0.0 if abs(q0[1]) < 1 else np.pi
        assert abs(abs(q[1]) - target) < 1e-6
        assert abs(q[0] - q0[0]) < 1e-6  # σ_min does not depend on θ1: it barely moves


def test_batch_agrees_with_one_at_a_time_and_keeps_failures(r2):
    Q0 = np.array([[0.3, 0.004], [1.0, 1.5], [-2.0, np.pi - 0.003]])  # middle: far from the set
    many = refine_many(r2, Q0, 2, 1e-6)
    for q0, q in zip(Q0, many):
        one = refine(r2, q0, 2, 1e-6)
        assert (one is None) == (q is None)
        if q is not None:
            assert np.allclose(q, one, atol=1e-9)
    assert many[1] is None


def test_ur5_wrist_normal_is_theta5():
    ur5 = load_robot("ur5")
    rng = np.random.default_rng(0)
    Q0 = rng.uniform(-2, 2, (8, 6))
    Q0[:, 4] = rng.uniform(-1e-3, 1e-3, 8)
    out = refine_many(ur5, Q0, 6, 1e-6)
    pts = np.array([q for q in out if q is not None])
    assert len(pts) >= 6 and np.abs(pts[:, 4]).max() < 1e-6
    N = normals(ur5, pts, 6, 1e-6)
    # σ_min depends on θ5 alone near the wrist singularity: the normal is e5.
    assert np.all(N[:, 4] > 0.999)
    assert np.allclose(N[0], normal_magnitudes(ur5, pts[0], 6, 1e-6), atol=1e-6)
