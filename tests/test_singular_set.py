"""The singular set around a point (singscan.singular_set): Newton refinement onto
it, its normal and its normal space, against closed-form facts of the 2R, 3R and UR5."""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan.analysis import generic_rank
from singscan.kernels import evaluate
from singscan.loading import load_robot
from singscan.singular_set import (
    SVD_BLOCK,
    fixed_joints,
    fixed_joints_many,
    normal_magnitudes,
    normal_space,
    normal_spaces,
    normals,
    refine,
    refine_many,
    sigma_near_set,
)


def test_3r_collinear_postures_have_codimension_two(robot_3r):
    """Planar 3R, task xy: rank 1 needs all three links collinear, i.e. q2 ∈ {0, π} *and*
    q3 ∈ {0, π}: a set of codimension 2 whose normal space is spanned by the q2 and q3
    axes (q1 is free)."""
    rg = generic_rank(robot_3r)
    for q2, q3 in [(0, 0), (0, math.pi), (math.pi, 0), (math.pi, math.pi)]:
        N = normal_space(robot_3r, np.array([0.4, q2, q3]), rg, 1e-6)
        assert N.shape == (3, 2)
        np.testing.assert_allclose(np.einsum("jc,jc->j", N, N), [0, 1, 1], atol=1e-3)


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


def test_normal_spaces_of_the_3r_collinear_postures_in_one_batch(robot_3r):
    """The four collinear postures (q2, q3 ∈ {0, π}, any q1) in one call: each normal
    space is spanned by the q2 and q3 axes, so the set fixes joints 2 and 3."""
    rg = generic_rank(robot_3r)
    Q = np.array(
        [[0.4, 0, 0], [-1.2, 0, math.pi], [2.0, math.pi, 0], [0.0, math.pi, math.pi]], dtype=float
    )
    for N in normal_spaces(robot_3r, Q, rg, 1e-6):
        assert N.shape == (3, 2)
        np.testing.assert_allclose(np.einsum("jc,jc->j", N, N), [0, 1, 1], atol=1e-3)
    assert fixed_joints_many(robot_3r, Q, rg, 1e-6) == [(1, 2)] * 4


def test_2r_normal_space_is_theta2_alone_and_fixes_no_joints(r2):
    """det J = l1 l2 sin θ2: the set θ2 ∈ {0, π} has codimension 1 and normal e2 for
    any θ1; one fixed joint is no codimension ≥ 2 set."""
    Q = np.array([[0.3, 0.0], [-2.5, 0.0], [1.1, math.pi]])
    for N in normal_spaces(r2, Q, 2, 1e-6):
        assert N.shape == (2, 1)
        assert abs(abs(N[1, 0]) - 1) < 1e-6
    assert fixed_joints_many(r2, Q, 2, 1e-6) == [(), (), ()]
    assert normal_spaces(r2, np.zeros((0, 2)), 2, 1e-6) == []


def test_normal_spaces_batch_is_one_point_at_a_time(robot_3r):
    """With one backend for both (Pinocchio), the batch changes nothing but the call
    count: every basis is bit for bit the one-point basis."""
    rg = generic_rank(robot_3r)
    rng = np.random.default_rng(5)
    Q = np.column_stack([rng.uniform(-3, 3, 6), rng.choice([0, math.pi], (6, 2))])
    Q[:, 1:] += rng.uniform(-1e-7, 1e-7, (6, 2))
    many = normal_spaces(robot_3r, Q, rg, 1e-6, "pinocchio")
    for q, N in zip(Q, many):
        assert np.array_equal(N, normal_space(robot_3r, q, rg, 1e-6, "pinocchio"))
    one = [fixed_joints(robot_3r, q, rg, 1e-6, "pinocchio") for q in Q]
    assert fixed_joints_many(robot_3r, Q, rg, 1e-6, "pinocchio") == one


def test_sigma_near_set_matches_the_2r_closed_form(r2):
    """Unit-free 2R Jacobian J/L (l1 = l2 = 1, L = the reach 2): σ1 σ2 = |sin θ2| / L²
    and σ1² + σ2² = F = (3 + 2 cos θ2) / L², so σ1² = (F + √(F² − 4D²)) / 2 and
    σ2 = D / σ1 (no cancellation where σ2 ≪ σ1), on and next to the set and away
    from it."""
    assert r2.length_scale == 2.0
    t2 = np.array([0.0, 1e-4, -3e-4, math.pi - 2e-4, 1.0, -2.0])
    Q = np.column_stack([np.linspace(-3, 3, len(t2)), t2])
    F, D = (3 + 2 * np.cos(t2)) / 4, np.abs(np.sin(t2)) / 4
    expected = D / np.sqrt((F + np.sqrt(F**2 - 4 * D**2)) / 2)
    np.testing.assert_allclose(sigma_near_set(r2, Q, 2), expected, rtol=1e-9, atol=1e-15)
    assert np.array_equal(sigma_near_set(r2, Q, 0), np.zeros(len(Q)))


def test_sigma_near_set_is_the_evaluation_s_sigma_next_to_the_set():
    """Next to the set the Gram screen certifies nothing and evaluate takes a full SVD
    of the same Jacobians: σ agrees bit for bit, whatever the batch size (below the
    numpy kernel's minimum batch, and across two SVD blocks)."""
    ur5 = load_robot("ur5")
    Q = ur5.sample(np.random.default_rng(2), SVD_BLOCK + 1)
    Q[:, 4] = np.linspace(-1e-4, 1e-4, len(Q))  # next to the wrist set q5 = 0
    for n in (5, 200, len(Q)):
        b = evaluate(ur5, Q[:n], 6, 1e-6)
        assert np.array_equal(sigma_near_set(ur5, Q[:n], 6), b.sigma_min)
