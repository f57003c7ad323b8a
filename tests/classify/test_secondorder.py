"""Second-order image of the lost directions (singscan.classify.secondorder): the search for
the most blocked direction on synthetic quadratic maps with known answers, and the
reduced Hessian of the planar 2R against its closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan.classify.secondorder import most_blocked, reduced_hessians


def _rotated(Ha, Hb, phi):
    """Hessians in the basis e1 = cos φ a + sin φ b, e2 = -sin φ a + cos φ b."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * Ha + s * Hb, -s * Ha + c * Hb])


def test_k2_each_basis_vector_indefinite_yet_a_combination_is_blocked():
    """H_u = α diag(3, -3) + β (-I) for u = α a + β b: eigenvalues -β ± 3α, so H_u is
    negative semidefinite iff β ≥ 3|α| and λ_max = 3|α| - β is smallest (-1) at u = b.
    In the basis rotated by 45° both basis Hessians are indefinite."""
    phi = math.pi / 4
    H = _rotated(np.diag([3.0, -3.0]), -np.eye(2), phi)
    for h in H:
        lam = np.linalg.eigvalsh(h)
        assert lam[0] < 0 < lam[-1]
    lost = np.eye(2)
    best = most_blocked(lost, H)[0]
    b = np.array([math.sin(phi), math.cos(phi)])  # b = sin φ e1 + cos φ e2
    np.testing.assert_allclose(best.u, b, atol=1e-8)
    assert best.lambda_max == pytest.approx(-1.0, abs=1e-9)
    assert best.local == "blocked" and best.flipped().local == "covered"


def test_k3_sampled_sphere_finds_the_blocked_direction():
    """H_u = [[3α - β, 3γ], [3γ, -3α - β]] for u = α a + β b + γ c: eigenvalues
    -β ± 3√(α² + γ²), minimum of λ_max = -1 at u = b, in a random orthonormal basis."""
    Ha, Hb, Hc = np.diag([3.0, -3.0]), -np.eye(2), np.array([[0.0, 3.0], [3.0, 0.0]])
    Q, _ = np.linalg.qr(np.random.default_rng(3).standard_normal((3, 3)))
    # Basis vector i is Σ_j Q[j, i] (a, b, c)_j.
    H = np.einsum("ji,jab->iab", Q, np.array([Ha, Hb, Hc]))
    best = most_blocked(np.eye(3), H)[0]
    np.testing.assert_allclose(best.u, Q[1], atol=1e-4)  # b in basis coordinates
    assert best.lambda_max == pytest.approx(-1.0, abs=1e-6)


def test_flat_semidefinite_arc_prefers_the_strongest_pull():
    """H_z = diag(0, -1), H_t = 0 (a self-motion that does not move the tip): λ_max = 0
    on the half-circle u_z ≥ 0; the tie is broken towards z, where the mean
    eigenvalue is most negative."""
    H = np.array([np.diag([0.0, -1.0]), np.zeros((2, 2))])
    best = most_blocked(np.eye(2), H)[0]
    np.testing.assert_allclose(best.u, [1.0, 0.0], atol=1e-3)
    assert best.local == "degenerate"


def test_k1_gives_the_more_blocked_sign_only():
    H = np.array([[[-0.5]]])
    found = most_blocked(np.array([[0.0, 1.0]]), H)
    assert len(found) == 1
    np.testing.assert_allclose(found[0].u, [0.0, 1.0])
    assert found[0].lambda_max == pytest.approx(-0.5)


@pytest.mark.parametrize("l1,l2", [(1.0, 1.0), (1.0, 0.5), (0.3, 2.0)])
def test_2r_stretched_reduced_hessian_matches_closed_form(planar_robot, l1, l2):
    """2R at θ2 = 0: null vector v = (l2, -(l1 + l2))/n, n² = l2² + (l1 + l2)²; along
    q = q* + t v the radial distance r² = l1² + l2² + 2 l1 l2 cos θ2 gives
    d²r/dt² = -l1 l2 (l1 + l2)/n² (first-order tip direction unchanged), and the
    unit-free H is that over the length scale L."""
    robot = planar_robot(l1, l2)
    q = np.array([0.7, 0.0])
    x = robot.placement(q)
    u = np.array([math.cos(0.7), math.sin(0.7)])
    v = np.array([l2, -(l1 + l2)])
    n2 = float(v @ v)
    H = reduced_hessians(robot, q, x, u[None, :], (v / math.sqrt(n2))[:, None])
    expected = -l1 * l2 * (l1 + l2) / n2 / robot.length_scale
    assert H.shape == (1, 1, 1)
    assert H[0, 0, 0] == pytest.approx(expected, rel=1e-5)
