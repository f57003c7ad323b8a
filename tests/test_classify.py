"""Regular / boundary / interior classification (singscan.classify) on arms whose
singular sets and workspace boundaries are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import (
    PUMA_A3,
    PUMA_D3,
    PUMA_D4,
    PUMA_DH,
    UR5_BASE_Q,
    dh_fk,
    displaced_pose,
    fd_jacobian,
    ik_reaches,
    planar_2r_fk,
    puma_rho,
    roots_on_grid,
    with_joint,
)
from singscan import analyze
from singscan.analysis import generic_rank
from singscan.classify import classify

THETA1 = [-2.5, -0.4, 0.0, 0.9, 2.2]


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def single_lost_direction(a):
    assert a.classification.lost_directions.shape == (1, a.robot.m)
    u = a.classification.lost_directions[0]
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-9)
    return u


def _assert_both_sides_reachable(robot, q, u, eps=2e-3):
    """Interior check with an independent IK: x* ± eps u are both reachable."""
    J = fd_jacobian(robot, q)  # full 6-D task
    J[:3] /= robot.length_scale
    assert np.linalg.norm(u @ J) < 1e-7  # u is a lost direction
    x = robot.placement(q)
    for sign in (1, -1):
        assert ik_reaches(robot, displaced_pose(robot, x, sign * u, eps), seed=2)


# ---------------------------------------------------------------------------
# Planar 2R
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("l1,l2", [(1.0, 1.0), (1.0, 0.5), (0.3, 2.0)])
@pytest.mark.parametrize("t1", THETA1)
def test_2r_stretched_is_boundary_and_loses_the_outward_radial_direction(planar_robot, l1, l2, t1):
    a = analyze(planar_robot(l1, l2), [t1, 0.0])
    assert a.rank == 1 and a.generic_rank == 2 and a.singular
    assert a.classification.kind == "boundary"
    # The lost direction is radial; the blocked side (reported as +u) is outward.
    u = single_lost_direction(a)
    np.testing.assert_allclose(u, unit(planar_2r_fk([t1, 0.0], l1, l2)), atol=1e-9)


@pytest.mark.parametrize("l1,l2", [(1.0, 0.5), (0.3, 2.0), (1.0, 0.9)])
@pytest.mark.parametrize("t1", THETA1)
def test_2r_unequal_folded_is_boundary_and_loses_the_inward_direction(planar_robot, l1, l2, t1):
    a = analyze(planar_robot(l1, l2), [t1, math.pi])
    assert a.rank == 1 and a.singular
    assert a.classification.kind == "boundary"
    # Folded onto the inner circle of radius |l1 - l2|: the blocked side points inward.
    u = single_lost_direction(a)
    np.testing.assert_allclose(u, -unit(planar_2r_fk([t1, math.pi], l1, l2)), atol=1e-9)


@pytest.mark.parametrize("t1", THETA1)
def test_2r_equal_folded_onto_base_is_interior(robot_2r, t1):
    # l1 = l2: theta2 = pi puts the tip on the base, the centre of the disc workspace.
    a = analyze(robot_2r, [t1, math.pi])
    assert a.rank == 1 and a.singular
    assert a.classification.kind == "interior"


@pytest.mark.parametrize("t1", THETA1)
def test_2r_equal_folded_at_negative_pi_is_interior(planar_robot, t1):
    a = analyze(planar_robot(0.7, 0.7), [t1, -math.pi])
    assert a.rank == 1 and a.classification.kind == "interior"


@pytest.mark.parametrize("l1,l2", [(1.0, 1.0), (1.0, 0.5)])
def test_2r_random_configurations_are_regular(planar_robot, l1, l2):
    robot = planar_robot(l1, l2)
    rng = np.random.default_rng(40)
    for q in rng.uniform(-math.pi, math.pi, (20, 2)):
        if abs(math.sin(q[1])) < 1e-3:  # pragma: no cover - measure zero
            continue
        a = analyze(robot, q)
        assert a.rank == 2 and not a.singular
        assert a.classification.kind == "regular"
        assert a.classification.lost_directions.shape == (0, 2)


def test_classify_directly_from_an_svd(robot_2r_unequal):
    q = np.array([0.6, 0.0])
    J = robot_2r_unequal.jacobian(q)
    U, s, Vt = np.linalg.svd(J)
    c = classify(robot_2r_unequal, q, U, Vt, rank=1, generic_rank=2)
    assert c.kind == "boundary" and c.singular
    c = classify(robot_2r_unequal, q, U, Vt, rank=2, generic_rank=2)
    assert c.kind == "regular" and not c.singular


# ---------------------------------------------------------------------------
# Planar 3R (links 1, 0.8, 0.5; task x, y; redundant)
# ---------------------------------------------------------------------------
def test_3r_generic_rank_is_two(robot_3r):
    assert generic_rank(robot_3r) == 2


def test_3r_stretched_is_boundary(robot_3r):
    a = analyze(robot_3r, [0.0, 0.0, 0.0])
    assert a.rank == 1 and a.generic_rank == 2
    assert a.classification.kind == "boundary"
    np.testing.assert_allclose(single_lost_direction(a), [1.0, 0.0], atol=1e-9)
    a = analyze(robot_3r, [1.1, 0.0, 0.0])
    assert a.classification.kind == "boundary"
    np.testing.assert_allclose(single_lost_direction(a), [math.cos(1.1), math.sin(1.1)], atol=1e-9)


@pytest.mark.parametrize("q", [(0.3, 0.0, math.pi), (0.3, math.pi, 0.0), (-1.0, math.pi, math.pi)])
def test_3r_folded_inside_reach_is_interior(robot_3r, q):
    # All joints and the tip collinear (rank 1), tip at distance 1.3, 0.3 or 0.7, while
    # the reach is [0, 2.3]: the tip is inside the workspace.
    links = np.array([1.0, 0.8, 0.5])
    tip = robot_3r.placement(np.array(q)).translation[:2]
    assert 0.0 < np.linalg.norm(tip) < links.sum() - 0.1
    a = analyze(robot_3r, q)
    assert a.rank == 1 and a.singular
    assert a.classification.kind == "interior"


def test_3r_random_configuration_is_regular(robot_3r):
    rng = np.random.default_rng(41)
    for q in rng.uniform(-math.pi, math.pi, (5, 3)):
        a = analyze(robot_3r, q)
        assert a.rank == 2 and a.classification.kind == "regular"
        assert a.null_space.shape == (3, 1)  # one self-motion direction


# ---------------------------------------------------------------------------
# UR5
# ---------------------------------------------------------------------------
UR5_GENERIC = [UR5_BASE_Q, np.array([-1.2, -2.0, 0.8, 1.3, -0.6, 2.0])]


@pytest.mark.parametrize("base", UR5_GENERIC, ids=["a", "b"])
def test_ur5_generic_is_regular(ur5, base):
    a = analyze(ur5, base)
    assert a.rank == 6 and a.generic_rank == 6 and a.classification.kind == "regular"


@pytest.mark.parametrize("base", UR5_GENERIC, ids=["a", "b"])
def test_ur5_wrist_singularity(ur5, base):
    # wrist_2 = 0: the wrist_1 and wrist_3 axes are parallel.
    q = with_joint(base, 4, 0.0)
    a = analyze(ur5, q)
    assert a.rank == 5 and a.singular
    assert a.classification.kind == "interior"
    _assert_both_sides_reachable(ur5, q, single_lost_direction(a))


@pytest.mark.parametrize(
    "base,kind", [(UR5_GENERIC[0], "boundary"), (UR5_GENERIC[1], "interior")], ids=["a", "b"]
)
def test_ur5_elbow_singularity(ur5, base, kind):
    """elbow = 0: upper arm and forearm aligned (rank 5).  The UR5 wrist is not
    spherical, so whether the pose is on the SE(3) workspace boundary depends on the
    other joints: at (b) another IK branch reaches both sides of the lost direction;
    at (a) the independent IK reaches one side and, from 80 random starts, never the
    other (evidence, not proof: a search that fails proves nothing by itself)."""
    q = with_joint(base, 2, 0.0)
    a = analyze(ur5, q)
    assert a.rank == 5 and a.singular
    u = single_lost_direction(a)
    assert a.classification.kind == kind
    if kind == "interior":
        _assert_both_sides_reachable(ur5, q, u)
    else:
        x = ur5.placement(q)
        reached = [
            ik_reaches(ur5, displaced_pose(ur5, x, sign * u, 2e-3), seed=3, starts=80)
            for sign in (1, -1)
        ]
        assert sorted(reached) == [False, True]


def _ur5_shoulder_offset(ur5):
    """Signed distance of the axis-5/axis-6 intersection from the plane through the
    base z axis parallel to the shoulder_lift axis (pinocchio FK, no singscan)."""
    model, data = ur5.model, ur5.model.createData()
    j1, j2, j5, j6 = (
        model.getJointId(n)
        for n in ("shoulder_pan_joint", "shoulder_lift_joint", "wrist_2_joint", "wrist_3_joint")
    )
    assert [model.joints[j].shortname() for j in (j1, j2, j5, j6)] == [
        "JointModelRZ",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRY",
    ]

    def offset(q):
        pin.forwardKinematics(model, data, ur5.to_pinocchio(q))
        p = data.oMi[j6].translation
        # The origin of wrist_3_joint is on axis 6 (its own axis) and on axis 5.
        o5, z5 = data.oMi[j5].translation, data.oMi[j5].rotation[:, 2]
        r = p - o5
        assert np.linalg.norm(r - (r @ z5) * z5) < 1e-12
        o1, z1 = data.oMi[j1].translation, data.oMi[j1].rotation[:, 2]
        y2 = data.oMi[j2].rotation[:, 1]
        return float((p - o1) @ np.cross(z1, y2))

    return offset


@pytest.mark.parametrize("base", UR5_GENERIC, ids=["a", "b"])
def test_ur5_shoulder_singularity(ur5, base):
    offset = _ur5_shoulder_offset(ur5)
    roots = roots_on_grid(lambda t: offset(with_joint(base, 1, t)), -math.pi, math.pi)
    assert roots, "the wrist point must cross the shoulder plane"
    for t2 in roots:
        q = with_joint(base, 1, t2)
        a = analyze(ur5, q)
        assert a.rank == 5 and a.singular
        assert a.classification.kind == "boundary"
        # And just off the plane the arm is regular again.
        assert analyze(ur5, with_joint(q, 1, t2 + 0.05)).rank == 6


# ---------------------------------------------------------------------------
# PUMA 560 (standard DH)
# ---------------------------------------------------------------------------
PUMA_GENERIC = [
    np.array([0.4, 0.8, -0.5, 0.5, 0.7, -0.3]),
    np.array([-1.3, 0.2, -2.4, -0.9, -1.1, 1.7]),
]


def _puma_frames(q):
    return dh_fk(PUMA_DH, q)


@pytest.mark.parametrize("base", PUMA_GENERIC, ids=["a", "b"])
def test_puma_generic_is_regular(puma, base):
    assert abs(puma_rho(base[1], base[2])) > 0.05
    a = analyze(puma, base)
    assert a.rank == 6 and a.generic_rank == 6 and a.classification.kind == "regular"


@pytest.mark.parametrize("base", PUMA_GENERIC, ids=["a", "b"])
def test_puma_wrist_singularity(puma, base):
    q = with_joint(base, 4, 0.0)
    F = _puma_frames(q)
    np.testing.assert_allclose(np.cross(F[3][:3, 2], F[5][:3, 2]), 0, atol=1e-12)  # z3 || z5
    a = analyze(puma, q)
    assert a.rank == 5 and a.singular
    assert a.classification.kind == "interior"
    _assert_both_sides_reachable(puma, q, single_lost_direction(a))


ELBOW_T3 = -math.pi / 2 + math.atan2(PUMA_A3, PUMA_D4)


@pytest.mark.parametrize("base", PUMA_GENERIC, ids=["a", "b"])
def test_puma_elbow_singularity_is_boundary(puma, base):
    assert PUMA_A3 * math.sin(ELBOW_T3) + PUMA_D4 * math.cos(ELBOW_T3) == pytest.approx(
        0, abs=1e-15
    )
    q = with_joint(base, 2, ELBOW_T3)
    F = _puma_frames(q)
    wc, o1, z1 = F[4][:3, 3], F[1][:3, 3], F[1][:3, 2]
    o2 = F[2][:3, 3]
    # Shoulder axis, elbow axis and wrist centre coplanar-collinear: (o2 - o1) || (wc - o1) ⊥ z1.
    d = (wc - o1) - ((wc - o1) @ z1) * z1
    np.testing.assert_allclose(np.cross(d, o2 - o1), 0, atol=1e-12)
    a = analyze(puma, q)
    assert a.rank == 5 and a.singular
    assert a.classification.kind == "boundary"
    # Lost direction: the wrist-centre (= tool origin) velocity that joints 1-3 cannot give,
    # normal to z1 x (wc - o1) (joints 2 and 3) and z0 x wc (joint 1); blocked side outward.
    v1 = np.cross([0.0, 0.0, 1.0], wc)
    v2 = np.cross(z1, wc - o1)
    n = unit(np.cross(v1, v2))
    n = n if n @ d > 0 else -n
    u = single_lost_direction(a)
    np.testing.assert_allclose(u, np.concatenate([n, np.zeros(3)]), atol=1e-7)


@pytest.mark.parametrize("base", PUMA_GENERIC, ids=["a", "b"])
def test_puma_shoulder_singularity_is_boundary(puma, base):
    lo, hi = puma.limits[1]
    roots = roots_on_grid(lambda t: puma_rho(t, base[2]), lo + 1e-6, hi - 1e-6, count=400)
    assert roots
    for t2 in roots:
        q = with_joint(base, 1, t2)
        wc = _puma_frames(q)[4][:3, 3]
        horizontal = np.array([wc[0], wc[1], 0.0])
        # The wrist centre is on the cylinder of radius d3 about the base axis ...
        assert np.linalg.norm(horizontal) == pytest.approx(PUMA_D3, abs=1e-12)
        a = analyze(puma, q)
        assert a.rank == 5 and a.singular
        assert a.classification.kind == "boundary"
        # ... and the blocked direction moves it into the cylinder (pure translation).
        u = single_lost_direction(a)
        np.testing.assert_allclose(u, np.concatenate([-unit(horizontal), np.zeros(3)]), atol=1e-7)


def test_puma_wrist_centre_never_inside_the_shoulder_cylinder(puma):
    rng = np.random.default_rng(42)
    for q in puma.sample(rng, 200):
        wc = _puma_frames(q)[4][:3, 3]
        # |wc_horizontal|^2 = rho^2 + d3^2 >= d3^2
        assert math.hypot(wc[0], wc[1]) ** 2 == pytest.approx(
            puma_rho(q[1], q[2]) ** 2 + PUMA_D3**2, abs=1e-12
        )
        # ... and singscan's FK puts the tool origin there.
        np.testing.assert_allclose(puma.placement(q).translation, wc, atol=1e-12)
