"""Grouping refined points into families (singscan.singular_set.grouping), against the planar 3R's
and the UR5's singular sets derived by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import PUMA_A2, PUMA_A3, PUMA_D4, PUMA_DH, dh_fk, puma_rho
from singscan import analyze
from singscan.engines.driver import run_sweep
from singscan.sampling.plan import make_plan
from singscan.singular_set.grouping import family_key, fixed_value, fixed_values
from singscan.singular_set.refinement import Refined, normals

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


# -- UR5 and PUMA 560: every family is one factor of det J ----------------------
#
# UR5 (standard DH: d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915,
# d5 = 0.09465, d6 = 0.0823; example-robot-data's joint angles are the DH angles):
#   det J = a2 a3 · sin q3 · sin q5 · (a2 cos q2 + a3 cos(q2 + q3) + d5 sin(q2 + q3 + q4)),
# checked against an independent DH Jacobian below.  Over one turn per joint the
# singular families are exactly: elbow q3 ∈ {0, ±π}, wrist q5 ∈ {0, ±π} (wrist 1 ∥
# wrist 3) and the shoulder surface (the third factor: it depends on q2, q3, q4).
# Where two of them meet (q3 = π and q5 = 0, say) the rank drops by one only and σ6
# behaves like the product of two factors: the gradient there is no normal.
UR5_A2, UR5_A3, UR5_D5 = -0.425, -0.39225, 0.09465
UR5_DH = [  # (a, alpha, d, theta offset)
    (0.0, math.pi / 2, 0.089159, 0.0),
    (UR5_A2, 0.0, 0.0, 0.0),
    (UR5_A3, 0.0, 0.0, 0.0),
    (0.0, math.pi / 2, 0.10915, 0.0),
    (0.0, -math.pi / 2, UR5_D5, 0.0),
    (0.0, 0.0, 0.0823, 0.0),
]
UR5_ELBOW, UR5_WRIST = "elbow_joint", "wrist_2_joint"
UR5_SURFACE = {"shoulder_lift_joint", "elbow_joint", "wrist_1_joint"}


def ur5_shoulder(q) -> float:
    return (
        UR5_A2 * math.cos(q[1])
        + UR5_A3 * math.cos(q[1] + q[2])
        + UR5_D5 * math.sin(q[1] + q[2] + q[3])
    )


def geometric_jacobian(rows, q) -> np.ndarray:
    """6 x n geometric Jacobian (base frame, at the last frame's origin) of a DH chain."""
    frames = dh_fk(rows, q)
    p = frames[-1][:3, 3]
    cols = [np.concatenate([np.cross(T[:3, 2], p - T[:3, 3]), T[:3, 2]]) for T in frames[:-1]]
    return np.column_stack(cols)


def test_ur5_det_j_factors_as_derived():
    rng = np.random.default_rng(1)
    for q in rng.uniform(-3, 3, (5, 6)):
        det = np.linalg.det(geometric_jacobian(UR5_DH, q))
        expected = UR5_A2 * UR5_A3 * math.sin(q[2]) * math.sin(q[4]) * ur5_shoulder(q)
        assert det == pytest.approx(expected, abs=1e-12)


def _blurred(robot, q):
    n = normals(robot, np.array([q]), 6, 1e-6)[0]
    return Refined(q=np.array(q), normal=n, sample=0, singular_sample=True)


def test_ur5_sample_where_elbow_and_wrist_meet_joins_the_elbow_family(ur5):
    """A sample singular by the rank test 8e-4 rad from the folded elbow (q3 = π) and
    7.6e-3 rad from the wrist (q5 = 0): its normal is blurred by the wrist factor
    (σ6 ∝ |q3 − π| |q5|), so the normal alone calls it a surface of q3 and q5.  The
    set through it is q3 = π."""
    q = np.array([2.5571, 1.5446, math.pi - 8e-4, 0.4873, -0.0076, -1.3159])
    assert np.linalg.svd(ur5.jacobian(q), compute_uv=False)[-1] < 1e-6 * 2.1  # singular
    r = _blurred(ur5, q)
    assert np.sort(r.normal)[-2] > 0.05  # blurred: q5's component is no noise
    assert family_key(ur5, r)[0].kind == "surface"  # the normal alone is misled
    key, fixed, names = family_key(ur5, r, 6, 1e-6)
    assert key.kind == "fixed" and key.joints == (2,) and names == [UR5_ELBOW]
    assert abs(abs(fixed[0].value) - math.pi) < 1e-6


def test_shoulder_surface_points_stay_a_surface(ur5):
    """On the shoulder surface (third factor = 0, solved for q4 by hand) the slope
    test must not call the set q_j = c, whichever joint dominates its normal."""
    rng = np.random.default_rng(4)
    found = 0
    for _ in range(40):
        q = rng.uniform(-3, 3, 6)
        # a2 c2 + a3 c23 + d5 sin(q2 + q3 + q4) = 0  →  q4
        x = -(UR5_A2 * math.cos(q[1]) + UR5_A3 * math.cos(q[1] + q[2])) / UR5_D5
        if abs(x) > 0.95 or abs(math.sin(q[2])) < 0.2 or abs(math.sin(q[4])) < 0.2:
            continue
        q[3] = math.asin(x) - q[1] - q[2]
        assert abs(ur5_shoulder(q)) < 1e-12
        key, _, names = family_key(ur5, _blurred(ur5, q), 6, 1e-6)
        assert key.kind == "surface" and set(names) <= UR5_SURFACE
        found += 1
    assert found >= 5


def _is_angle(v, target, tol=0.05):
    return abs(math.atan2(math.sin(v - target), math.cos(v - target))) < tol


def test_ur5_sweep_reports_only_the_derived_families(ur5):
    """10⁴ Sobol samples, seed 2, reported a one-point 'surface depending on
    shoulder_lift_joint, elbow_joint, wrist_2_joint' (points where two families
    meet).  Every family must be one of the five derived sets, and every member must
    lie on it."""
    res = run_sweep(ur5, make_plan(ur5.limits, "sobol", 10000, None, 2))
    fixed, surfaces = set(), []
    for f in res.families:
        Q = np.array([m.q for m in f.members])
        if f.key.kind == "surface":
            assert set(f.depends_on) == UR5_SURFACE
            assert np.abs([ur5_shoulder(q) for q in Q]).max() < 2e-3
            surfaces.append(f)
            continue
        assert len(f.fixed) == 1
        x = f.fixed[0]
        assert x.joint in (UR5_ELBOW, UR5_WRIST)
        target = 0.0 if _is_angle(x.value, 0.0) else math.pi
        assert _is_angle(x.value, target)
        assert np.abs(np.sin(Q[:, x.index])).max() < 2e-3
        fixed.add((x.joint, target))
    assert len(surfaces) == 1
    assert fixed == {(j, v) for j in (UR5_ELBOW, UR5_WRIST) for v in (0.0, math.pi)}
    # The wrist singularity is interior (another wrist branch reaches all around).
    for f in res.families:
        if f.fixed and f.fixed[0].joint == UR5_WRIST:
            assert f.classification == "interior"


def test_puma_sweep_reports_only_the_derived_families(puma):
    """PUMA 560 (Corke's standard DH; conftest's independent DH):
    |det J| = a2 |sin q5| |d4 cos q3 + a3 sin q3| |a2 cos q2 + a3 cos(q2+q3) − d4 sin(q2+q3)|.
    Within the limits: the wrist q5 = 0 (±π is outside ±100°), the elbow
    q3 = atan2(−d4, a3) ≈ −1.524 (the other root, 1.618, is outside) and the
    shoulder surface ρ(q2, q3) = 0.  10⁴ Sobol samples, seed 0, reported a spurious
    one-point 'surface depending on joint3, joint5'."""
    rng = np.random.default_rng(2)
    for q in rng.uniform(-2, 2, (4, 6)):
        det = np.linalg.det(geometric_jacobian(PUMA_DH, q))
        expected = (
            PUMA_A2
            * math.sin(q[4])
            * (PUMA_D4 * math.cos(q[2]) + PUMA_A3 * math.sin(q[2]))
            * puma_rho(q[1], q[2])
        )
        assert abs(det) == pytest.approx(abs(expected), abs=1e-12)
    elbow = math.atan2(-PUMA_D4, PUMA_A3)
    res = run_sweep(puma, make_plan(puma.limits, "sobol", 10000, None, 0))
    labels = set()
    for f in res.families:
        Q = np.array([m.q for m in f.members])
        if f.key.kind == "surface":
            assert f.depends_on == ["joint2", "joint3"]
            assert np.abs([puma_rho(q[1], q[2]) for q in Q]).max() < 2e-3
            labels.add("shoulder")
        else:
            (x,) = f.fixed
            if x.joint == "joint5":
                assert _is_angle(x.value, 0.0) and np.abs(Q[:, 4]).max() < 2e-3
                labels.add("wrist")
            else:
                assert x.joint == "joint3" and abs(x.value - elbow) < 1e-3
                assert np.abs(Q[:, 2] - elbow).max() < 2e-3
                labels.add("elbow")
    assert sorted(labels) == ["elbow", "shoulder", "wrist"] and len(res.families) == 3


def test_fixed_values_of_many_points_find_the_ur5_elbow_and_wrist(ur5):
    """det J ∝ sin q3 sin q5 · shoulder: next to q5 = 0 the set along q5 is q5 = 0
    (any other joint), next to q3 = π it is q3 = π; on the shoulder surface (solved
    for q4 by hand) no joint is held fixed.  One batched call says so for all, and
    with normals given (a surface rejected early) too."""
    rng = np.random.default_rng(7)
    Q = rng.uniform(-2.5, 2.5, (6, 6))
    Q[:3, 4] = [2e-3, -1e-3, 5e-4]  # next to the wrist
    Q[3:5, 2] = [math.pi - 1e-3, math.pi + 2e-3]  # next to the folded elbow
    Q[3:5, 4] = [1.0, -1.2]
    q = Q[5] = [0.5, 1.0, 1.0, 0.0, 1.1, -0.3]
    # a2 c2 + a3 c23 + d5 sin(q2 + q3 + q4) = 0  →  q4
    x = -(UR5_A2 * math.cos(q[1]) + UR5_A3 * math.cos(q[1] + q[2])) / UR5_D5
    q[3] = math.asin(x) - q[1] - q[2]
    assert abs(ur5_shoulder(q)) < 1e-12
    joints = [4, 4, 4, 2, 2, 1]
    for normals_given in (None, normals(ur5, Q, 6, 1e-6)):
        c = fixed_values(ur5, Q, joints, 6, 1e-6, normals=normals_given)
        assert all(abs(v) < 1e-6 for v in c[:3])
        assert all(_is_angle(v, math.pi, 1e-6) for v in c[3:5])
        assert c[5] is None
    assert fixed_value(ur5, Q[0], 4, 6, 1e-6) == pytest.approx(c[0], abs=1e-9)
    assert fixed_values(ur5, np.zeros((0, 6)), [], 6, 1e-6) == []
