"""The singular set around a point (singscan.singular_set.refinement): Newton refinement onto
it, its normal and its normal space, against closed-form facts of the 2R, 3R and UR5."""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan.classify.analysis import generic_rank
from singscan.model.loading import load_robot
from singscan.singular_set.refinement import (
    normal_magnitudes,
    normal_space,
    normals,
    refine,
    refine_many,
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
