"""The certified radius: the Lipschitz bound of the Jacobian against finite differences on
random configurations of several arms (and by hand for the 2R), configurations inside the
radius against an independent SVD."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import ROBOTS, planar_2r_jacobian
from singscan.clearance.radius import invariant_joint, lipschitz_bound, lipschitz_bounds, radii
from singscan.model.loading import load_robot


def scaled_jacobian(robot, x):
    """The unit-free Jacobian straight from Pinocchio (x: unit-free joint coordinates)."""
    return robot.jacobian(x * robot.joint_scale)


# ---------------------------------------------------------------------------
# The Lipschitz bound
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("links", [(1.0, 1.0), (1.0, 0.5), (0.3, 2.0)])
def test_2r_lipschitz_bound_by_hand(tmp_path, links):
    from conftest import write_planar_spec

    l1, l2 = links
    r = load_robot(write_planar_spec(tmp_path, links))
    ell = l1 + l2  # the default length scale: the reach
    M = np.sqrt([((l1 + l2) ** 2 + l2**2) / ell**2, 2 * l2**2 / ell**2])
    assert lipschitz_bounds(r) == pytest.approx(M, rel=1e-12)
    # θ1 turns the whole 2R and changes no singular value: only M2 counts.
    assert invariant_joint(r) == 0
    assert lipschitz_bound(r) == pytest.approx(math.sqrt(2) * l2 / ell, rel=1e-12)
    # Attained at θ2 = 0: ‖∂J/∂θ_k‖_F from the closed-form 2R Jacobian.
    h = 1e-6
    for k in range(2):
        e = np.eye(2)[k] * h
        dJ = (
            planar_2r_jacobian([0.3, 0.0] + e, l1, l2) - planar_2r_jacobian([0.3, 0.0] - e, l1, l2)
        ) / (2 * h)
        assert np.linalg.norm(dJ / ell) == pytest.approx(M[k], rel=1e-6)


@pytest.mark.parametrize("name", ["planar_3r", "puma560_dh", "ur5", "panda", "stanford"])
def test_lipschitz_bound_holds_on_random_configurations(name, stanford):
    r = stanford if name == "stanford" else load_robot(ROBOTS / f"{name}.yaml")
    M, L = lipschitz_bounds(r), lipschitz_bound(r)
    k0 = invariant_joint(r)
    assert k0 == 0  # the base joint of each of these arms
    rng = np.random.default_rng(7)
    h = 1e-6
    worst = 0.0
    for q in r.sample(rng, 40):
        x = q / r.joint_scale
        s = np.linalg.svd(scaled_jacobian(r, x), compute_uv=False)
        for k in range(r.n):
            e = np.eye(r.n)[k] * h
            dJ = (scaled_jacobian(r, x + e) - scaled_jacobian(r, x - e)) / (2 * h)
            assert np.linalg.norm(dJ) <= M[k] * (1 + 1e-6) + 1e-9
        # The base joint changes no singular value.
        turned = x + rng.uniform(-3, 3) * np.eye(r.n)[k0]
        s0 = np.linalg.svd(scaled_jacobian(r, turned), compute_uv=False)
        assert s0 == pytest.approx(s, abs=1e-12)
        for step in (1e-3, 0.1, 1.0):
            d = rng.standard_normal(r.n)
            d *= step / np.linalg.norm(d)
            sd = np.linalg.svd(scaled_jacobian(r, x + d), compute_uv=False)
            assert np.max(np.abs(sd - s)) <= L * step * (1 + 1e-9) + 1e-15
            d[k0] = 0.0  # and the Jacobian itself with the base joint held
            change = np.linalg.norm(scaled_jacobian(r, x + d) - scaled_jacobian(r, x), 2)
            assert change <= L * np.linalg.norm(d) * (1 + 1e-9)
            worst = max(worst, change / (L * np.linalg.norm(d)))
    assert worst > 0.05  # the bound is not vacuous


def test_no_invariant_joint_for_a_partial_task(tmp_path):
    from conftest import write_planar_spec

    # Task x alone: turning θ1 moves the x row into y, so the singular values change.
    r = load_robot(write_planar_spec(tmp_path, (1.0, 1.0)), task="x")
    assert invariant_joint(r) is None
    assert lipschitz_bound(r) == pytest.approx(float(np.linalg.norm(lipschitz_bounds(r))))
    s = [np.linalg.svd(r.jacobian([t, 0.5]), compute_uv=False)[0] for t in (0.0, 1.0)]
    assert abs(s[0] - s[1]) > 0.1


def test_lipschitz_bound_does_not_depend_on_units(puma, puma_mm):
    assert lipschitz_bound(puma_mm) == pytest.approx(lipschitz_bound(puma), rel=1e-9)
    q = [0.2, 0.7, -0.4, 0.5, 0.9, 0.1]
    assert radii(puma_mm, [q], 1e-6)[0] == pytest.approx(radii(puma, [q], 1e-6)[0], rel=1e-6)


# ---------------------------------------------------------------------------
# The certified radius
# ---------------------------------------------------------------------------
def test_certified_radius_is_free_of_singularities(ur5):
    rng = np.random.default_rng(3)
    for q in ur5.sample(rng, 5):
        r = float(radii(ur5, [q], 1e-6)[0])
        assert r > 0
        for _ in range(20):
            d = rng.standard_normal(ur5.n)
            qq = q + 0.999 * r * d / np.linalg.norm(d)
            J = pin.computeFrameJacobian(
                ur5.model,
                ur5.model.createData(),
                ur5.to_pinocchio(qq),
                ur5.frame_id,
                pin.LOCAL_WORLD_ALIGNED,
            )
            assert np.linalg.svd(J, compute_uv=False)[-1] > 1e-9


def test_2r_certified_radius_in_closed_form(robot_2r):
    # σ_2 of the closed-form Jacobian over L by hand (ℓ = 2, L = √2 ℓ2/ℓ = √0.5).
    for t2 in (0.1, 1.0, 2.0):
        s = np.linalg.svd(planar_2r_jacobian([0.0, t2], 1.0, 1.0) / 2.0, compute_uv=False)
        expected = (s[1] - 1e-6 * max(s[0], 1.0)) / ((1 + 1e-6) * math.sqrt(0.5))
        assert radii(robot_2r, [[0.0, t2]], 1e-6)[0] == pytest.approx(expected, rel=1e-9)
