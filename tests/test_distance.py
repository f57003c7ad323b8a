"""Distance to the nearest singularity: the Lipschitz bound against finite differences,
the certified radius against configurations inside it, the 2R in closed form."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import ROBOTS, planar_2r_jacobian
from singscan.distance import (
    clearance,
    lipschitz_bound,
    lipschitz_bounds,
    nearest_singularity,
    radii,
)
from singscan.exceptions import OptionError
from singscan.robot import load_robot

STANFORD = """name: stanford
type: dh
dh:
  - {a: 0.0, alpha: -1.5707963267948966, d: 0.412, theta: 0.0}
  - {a: 0.0, alpha: 1.5707963267948966, d: 0.154, theta: 0.0}
  - {a: 0.0, alpha: 0.0, d: 0.0, theta: 0.0, joint: prismatic}
  - {a: 0.0, alpha: -1.5707963267948966, d: 0.0, theta: 0.0}
  - {a: 0.0, alpha: 1.5707963267948966, d: 0.0, theta: 0.0}
  - {a: 0.0, alpha: 0.0, d: 0.263, theta: 0.0}
limits:
  - [-3.14, 3.14]
  - [-3.14, 3.14]
  - [0.2, 0.9]
  - [-3.14, 3.14]
  - [-3.14, 3.14]
  - [-3.14, 3.14]
"""


@pytest.fixture(scope="module")
def stanford(tmp_path_factory):
    path = tmp_path_factory.mktemp("specs") / "stanford.yaml"
    path.write_text(STANFORD)
    return load_robot(path)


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
    assert lipschitz_bound(r) == pytest.approx(float(np.linalg.norm(M)), rel=1e-12)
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
    rng = np.random.default_rng(7)
    h = 1e-6
    worst_ratio = 0.0
    for q in r.sample(rng, 40):
        x = q / r.joint_scale
        for k in range(r.n):
            e = np.eye(r.n)[k] * h
            dJ = (scaled_jacobian(r, x + e) - scaled_jacobian(r, x - e)) / (2 * h)
            assert np.linalg.norm(dJ) <= M[k] * (1 + 1e-6) + 1e-9
        for step in (1e-3, 0.1, 1.0):
            d = rng.standard_normal(r.n)
            d *= step / np.linalg.norm(d)
            change = np.linalg.norm(scaled_jacobian(r, x + d) - scaled_jacobian(r, x), 2)
            assert change <= L * step * (1 + 1e-9)
            worst_ratio = max(worst_ratio, change / (L * step))
    assert worst_ratio > 0.05  # the bound is not vacuous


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
                ur5.model, ur5.data, ur5.to_pinocchio(qq), ur5.frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            assert np.linalg.svd(J, compute_uv=False)[-1] > 1e-9


@pytest.mark.parametrize("theta2", [0.2, 0.9, -1.1, 2.2, -2.8, 3.0, 0.05, -0.4])
def test_2r_distance_to_the_nearest_singularity(robot_2r, theta2):
    q = [0.7, theta2]
    truth = min(abs(theta2), math.pi - abs(theta2))
    c = clearance(robot_2r, q)
    assert 0 < c.radius <= truth
    n = c.nearest
    assert n is not None
    assert n.distance == pytest.approx(truth, abs=1e-6)
    # θ1 stays (the singular set is θ2 = 0 or ±π whatever θ1 is).
    assert abs(n.delta[0]) < 1e-5
    assert abs(math.sin(n.q[1])) < 1e-6
    assert math.degrees(n.distance) == pytest.approx(c.to_json(robot_2r)["nearest"]["distance_deg"])
    expected = "boundary" if abs(theta2) < math.pi / 2 else "interior"
    assert n.classification == expected
    assert n.family == ("joint2 = 0.000" if expected == "boundary" else "joint2 = ±π")


def test_2r_certified_radius_in_closed_form(robot_2r):
    # σ_2 of the closed-form Jacobian over L by hand (ℓ = 2, L = √1.75).
    for t2 in (0.1, 1.0, 2.0):
        s = np.linalg.svd(planar_2r_jacobian([0.0, t2], 1.0, 1.0) / 2.0, compute_uv=False)
        expected = (s[1] - 1e-6 * s[0]) / ((1 + 1e-6) * math.sqrt(1.75))
        assert radii(robot_2r, [[0.0, t2]], 1e-6)[0] == pytest.approx(expected, rel=1e-9)


def test_ur5_wrist_singularity_found(ur5):
    # wrist_2_joint = 0 is singular whatever the other joints are: it is within 0.12 rad.
    q = np.array([0.3, -1.1, 1.4, -0.6, 0.12, 0.4])
    n = nearest_singularity(ur5, q)
    assert n is not None
    assert n.distance <= 0.12 + 1e-9
    assert n.distance >= float(radii(ur5, [q], 1e-6)[0])
    J = pin.computeFrameJacobian(
        ur5.model, ur5.data, ur5.to_pinocchio(n.q), ur5.frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    s = np.linalg.svd(J, compute_uv=False)
    assert s[-1] < 1e-6 * s[0]
    assert n.family == "wrist_2_joint = 0.000"
    assert n.moves(ur5)[0]["joint"] == "wrist_2_joint"


def test_singular_pose_is_at_distance_zero(robot_2r):
    c = clearance(robot_2r, [0.4, 0.0])
    assert c.radius == 0.0
    assert c.nearest is not None and c.nearest.distance == 0.0
    assert "singular here" in c.describe(robot_2r)


def test_prismatic_robot_has_no_degrees(stanford):
    c = clearance(stanford, [0.3, 0.8, 0.5, 0.4, 0.6, 0.1], search=False)
    data = c.to_json(stanford)
    assert data["certified_radius"] > 0 and data["certified_radius_deg"] is None
    assert data["nearest"] is None and data["searched"] is False


def test_bad_starts(robot_2r):
    with pytest.raises(OptionError, match="starts"):
        nearest_singularity(robot_2r, [0.1, 0.5], starts=-1)


# ---------------------------------------------------------------------------
# Paths
# ---------------------------------------------------------------------------
def test_2r_path_clearance(robot_2r):
    from singscan.distance import path_clearance

    # θ2 from 0.5 to 1.0 while θ1 turns: σ_2 depends on θ2 only and grows on
    # [0, π/2], so the lowest certified radius is at the first waypoint.
    P = np.array([[0.0, 0.5], [1.0, 1.0], [-0.5, 0.8]])
    S = np.linspace(0, 2, 101)
    c = path_clearance(robot_2r, P, S, margin=0.05)
    s = np.linalg.svd(planar_2r_jacobian([0.0, 0.5], 1.0, 1.0) / 2.0, compute_uv=False)
    expected = (s[1] - 1e-6 * s[0]) / ((1 + 1e-6) * math.sqrt(1.75))
    # A lower bound over the continuous path: at most half the last interval
    # (0.02 · √1.25 / 2⁶) below the radius at the waypoint.
    assert expected - 0.02 * math.sqrt(1.25) / 2**6 / 2 <= c.radius <= expected
    assert c.s == pytest.approx(0.0, abs=1e-3)
    assert c.nearest is not None and c.nearest.distance == pytest.approx(0.5, abs=1e-6)
    assert not c.below_margin  # 0.05 rad < 0.0845
    assert path_clearance(robot_2r, P, S, margin=0.1, search=False).below_margin


def test_2r_path_through_a_singularity(robot_2r):
    from singscan.distance import path_clearance

    P = np.array([[0.2, -0.3], [0.2, 0.4]])
    c = path_clearance(robot_2r, P, np.linspace(0, 1, 8), search=False)
    assert 0.0 <= c.radius < 1e-3
    # The lowest point is where θ2 crosses 0 (θ2 = -0.3 + 0.7 t).
    assert c.t == pytest.approx(0.3 / 0.7, abs=0.01)


def test_redundant_arm_singular_set_of_higher_codimension(panda):
    # The Panda stretched upright (q = 0) is singular: axes 1, 3, 5, 7 line up.  Its
    # singular sets have codimension 2 (6 x 7 Jacobian), where σ_min is a cone.
    rng = np.random.default_rng(11)
    d = rng.standard_normal(7)
    q = 0.05 * d / np.linalg.norm(d)
    n = nearest_singularity(panda, q)
    assert n is not None
    assert float(radii(panda, [q], 1e-6)[0]) <= n.distance <= 0.05 + 1e-9
    J = pin.computeFrameJacobian(
        panda.model, panda.data, panda.to_pinocchio(n.q), panda.frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    s = np.linalg.svd(J, compute_uv=False)
    assert s[5] < 1e-6 * s[0]
