"""The normal space of the singular set (singscan.singular_set.normal_space): codimension, the
joints a set fixes, and σ next to the set, against closed-form facts of the 2R and 3R
and the batched evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan.classify.analysis import generic_rank
from singscan.kernels import evaluate
from singscan.model.loading import load_robot
from singscan.singular_set.normal_space import (
    SVD_BLOCK,
    fixed_joints,
    fixed_joints_many,
    normal_space,
    normal_spaces,
    sigma_near_set,
)


@pytest.fixture(scope="module")
def r2():
    return load_robot()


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


@pytest.mark.parametrize("backend", [None, "numpy"])
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_batch_gives_each_point_its_own_normal_space_bit_for_bit(name, backend, request):
    """A point's 73 difference points are fewer rows than the numpy kernel takes
    for a batch, 8 points' 584 more; the stencils take the source of a full batch
    either way, and each point's basis must not depend on the others in the batch.
    The numpy backend named outright: the default is numba when an earlier test
    has loaded it, where no batch size falls back to Pinocchio."""
    from singscan.singular_set.normal_space import normal_space, normal_spaces

    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(5)
    Q = robot.sample(rng, 8)
    Q[:, 4 if name == "ur5" else 5] = 0.0  # on a wrist singular set
    together = normal_spaces(robot, Q, 6, 1e-6, backend)
    for q, basis in zip(Q, together):
        assert np.array_equal(normal_space(robot, q, 6, 1e-6, backend), basis)


def test_points_in_blocks_give_the_bases_of_one_batch(ur5, monkeypatch):
    """Blocks bound the memory (SVD_BLOCK difference points); the bases do not change."""
    import singscan.singular_set.normal_space as ns

    Q = ur5.sample(np.random.default_rng(9), 5)
    Q[:, 2] = 0.0  # elbow stretched: on the set
    whole = ns.normal_spaces(ur5, Q, 6, 1e-6, "numpy")
    monkeypatch.setattr(ns, "SVD_BLOCK", 2 * 73)  # two points per block
    blocked = ns.normal_spaces(ur5, Q, 6, 1e-6, "numpy")
    assert len(blocked) == 5
    assert all(np.array_equal(a, b) for a, b in zip(whole, blocked))
    assert all(b.shape == (6, 1) for b in blocked)  # q3 = 0: a surface, one normal
