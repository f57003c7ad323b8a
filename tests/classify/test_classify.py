"""Regular / boundary / interior classification (singscan.classify.classification) on arms whose
singular sets and workspace boundaries are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import (
    PUMA_A2,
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
    write_dh_spec,
)
from singscan import analyze, load_robot
from singscan.classify.analysis import generic_rank
from singscan.classify.classification import classify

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


# ---------------------------------------------------------------------------
# Compound singularities: rank drops of two, the whole lost subspace
# ---------------------------------------------------------------------------
PUMA_R = math.hypot(PUMA_A2 + math.hypot(PUMA_A3, PUMA_D4), PUMA_D3)


def _dh_pose(rows, q):
    T = dh_fk(rows, q)[-1]
    return T[:3, 3], T[:3, :3]


def _dh_error(rows, q, p_t, R_t, L):
    """Unit-free ``f(q) ⊖ target`` of a standard-DH chain (numpy FK + pinocchio log3)."""
    p, R = _dh_pose(rows, q)
    return np.concatenate([(p - p_t) / L, pin.log3(R @ R_t.T)])


def _dh_jacobian(rows, q, L, h=1e-7):
    p0, R0 = _dh_pose(rows, q)
    cols = []
    for j in range(len(q)):
        e = np.zeros(len(q))
        e[j] = h
        cols.append(
            (_dh_error(rows, q + e, p0, R0, L) - _dh_error(rows, q - e, p0, R0, L)) / (2 * h)
        )
    return np.array(cols).T


def _dh_hessian(rows, q, u, N, L, h=1e-3):
    """``Nᵀ ∇²(u · f) N`` by central differences on the numpy FK (f(q) = x*)."""
    p0, R0 = _dh_pose(rows, q)

    def g(x):
        return float(u @ _dh_error(rows, x, p0, R0, L))

    d = N.shape[1]
    H = np.zeros((d, d))
    for a in range(d):
        for b in range(d):
            va, vb = h * N[:, a], h * N[:, b]
            H[a, b] = (g(q + va + vb) - g(q + va - vb) - g(q - va + vb) + g(q - va - vb)) / (
                4 * h * h
            )
    return H


def _with_lost_basis(U, rank, basis):
    """The SVD factor ``U`` with its lost columns replaced by ``basis`` (rows)."""
    U2 = U.copy()
    U2[:, rank : rank + len(basis)] = np.asarray(basis).T
    return U2


@pytest.mark.parametrize("q4", [0.0, math.pi], ids=["q4=0", "q4=pi"])
def test_puma_stretched_elbow_with_wrist_singular_is_boundary(puma, q4):
    """PUMA 560, q5 = 0 and elbow stretched at once (rank 6 - 2 = 4).

    The tool origin is the wrist centre c (d6 = 0), a function of q1..q3 only.  In
    the arm plane c is at distance √(a2² + a3² + d4² + 2a2(a3 cos q3 - d4 sin q3))
    ≤ a2 + √(a3² + d4²) from the shoulder, plus the offset d3 out of it, so
    |c| ≤ R = √((a2 + √(a3² + d4²))² + d3²) for *every* configuration, with
    equality exactly at the stretched elbow.  Every IK branch shares c, so x* is on
    the workspace boundary and the translation x* + ε·ĉ (orientation kept) is
    reached by none: the blocked direction is (ĉ, 0).  Each lost basis vector
    rotated 45° from that normal has an indefinite H (both sides covered to
    second order): the per-basis test would call the point interior."""
    q = np.array([0.4, 0.8, ELBOW_T3, q4, 0.0, -0.3])
    L = puma.length_scale
    p, _ = _dh_pose(PUMA_DH, q)
    assert np.linalg.norm(p) == pytest.approx(PUMA_R, abs=1e-12)
    rng = np.random.default_rng(7)
    assert all(
        np.linalg.norm(_dh_pose(PUMA_DH, x)[0]) <= PUMA_R + 1e-12 for x in puma.sample(rng, 200)
    )
    J = _dh_jacobian(PUMA_DH, q, L)
    Ui, s, Vti = np.linalg.svd(J)
    assert int(np.sum(s > 1e-6 * s[0])) == 4
    normal = np.concatenate([p / np.linalg.norm(p), np.zeros(3)])
    lost = Ui[:, 4:].T
    assert np.linalg.norm(lost @ normal) == pytest.approx(1.0, abs=1e-6)  # in the lost space
    w = lost.T @ (lost @ np.array([0, 0, 0, 1.0, 0, 0]))
    w = unit(w - (w @ normal) * normal)
    b1, b2 = unit(normal + w), unit(normal - w)
    for b in (b1, b2):
        lam = np.linalg.eigvalsh(_dh_hessian(PUMA_DH, q, b, Vti[4:].T, L))
        assert lam[0] < -1e-3 and lam[-1] > 1e-3  # indefinite: "two-sided" alone
    U, _, Vt = np.linalg.svd(puma.jacobian(q))
    for basis in (U[:, 4:].T, [b1, b2]):
        c = classify(puma, q, _with_lost_basis(U, 4, basis), Vt, 4, 6)
        assert c.kind == "boundary" and c.certain
        np.testing.assert_allclose(c.blocked_direction, normal, atol=1e-4)
    a = analyze(puma, q)
    assert a.rank == 4 and a.classification.kind == "boundary"
    assert "stretched" in a.classification.reason


def test_puma_shoulder_with_wrist_singular_is_boundary(puma):
    """PUMA 560 with the wrist centre on the cylinder |c_horizontal| = d3 about axis 1
    (shoulder singular, ρ = 0) and q5 = 0, with q4 chosen where the rank drops to 4
    (found by minimising σ5 of a finite-difference Jacobian of the numpy FK).  As in
    the single shoulder case, |c_horizontal|² = ρ² + d3² ≥ d3² for every
    configuration and all branches share c: boundary, the blocked direction moves c
    towards axis 1, (-ĥ, 0)."""
    from scipy.optimize import brentq, minimize_scalar

    L = puma.length_scale
    t2 = brentq(lambda t: puma_rho(t, -0.5), 0.5, 1.5, xtol=1e-15)

    def sigma5(t4):
        q = np.array([0.4, t2, -0.5, t4, 0.0, -0.3])
        return np.linalg.svd(_dh_jacobian(PUMA_DH, q, L), compute_uv=False)[4]

    t4 = minimize_scalar(sigma5, bounds=(1.0, 1.6), method="bounded", options={"xatol": 1e-12}).x
    q = np.array([0.4, t2, -0.5, t4, 0.0, -0.3])
    p, _ = _dh_pose(PUMA_DH, q)
    assert math.hypot(p[0], p[1]) == pytest.approx(PUMA_D3, abs=1e-12)
    a = analyze(puma, q)
    assert a.rank == 4 and a.classification.kind == "boundary" and a.classification.certain
    horizontal = np.array([p[0], p[1], 0.0])
    expected = np.concatenate([-unit(horizontal), np.zeros(3)])
    np.testing.assert_allclose(a.classification.blocked_direction, expected, atol=1e-4)
    assert "towards the joint1 axis" in a.classification.reason


def test_puma_wrist_singular_near_stretched_elbow_is_interior(puma):
    """q = (0.1, 0.2, -1.4, 0.3, 0, 0.4): the elbow is 7° from straight, so the wrist
    centre is about 1.7 mm inside the sphere |c| = R; q5 = 0 is the wrist
    singularity, interior (the wrist flips q4 → q4 + π, q5 → -q5, q6 → q6 + π reach
    both sides of its lost direction).  A fixed 2 mm probe would step past the
    sphere and call it boundary; independent IK at 0.2 mm reaches both sides."""
    q = np.array([0.1, 0.2, -1.4, 0.3, 0.0, 0.4])
    assert math.degrees(abs(q[2] - ELBOW_T3)) == pytest.approx(7.1, abs=0.1)
    p, _ = _dh_pose(PUMA_DH, q)
    assert 1.5e-3 < PUMA_R - np.linalg.norm(p) < 2e-3
    a = analyze(puma, q)
    c = a.classification
    assert a.rank == 5 and c.kind == "interior" and c.certain
    assert "stretched" not in c.reason
    u = single_lost_direction(a)
    x = puma.placement(q)
    for sign in (1, -1):
        assert ik_reaches(puma, displaced_pose(puma, x, sign * u, 2e-4), seed=2)


def test_puma_next_to_a_compound_set_is_uncertain(puma):
    """3e-5 rad from the stretched elbow with q4 = q5 = 0 (σ5 ≈ 5e-6): the compound set
    is ~σ5² ≈ 1e-11 away in task space, far below any displacement the probe can
    resolve: the verdict must say that it is not certain."""
    a = analyze(puma, [0.4, 0.8, ELBOW_T3 + 3e-5, 0.0, 0.0, -0.3])
    assert a.rank == 5
    assert not a.classification.certain
    assert "very close" in a.classification.uncertainty
    assert "UNCERTAIN" in a.classification.reason


ANTHRO = [(0.0, math.pi / 2, 0.3, 0.0), (0.5, 0.0, 0.0, 0.0), (0.3, 0.0, 0.0, 0.0)]
ANTHRO_EQUAL = [(0.0, math.pi / 2, 0.3, 0.0), (0.4, 0.0, 0.0, 0.0), (0.4, 0.0, 0.0, 0.0)]


def _position_robot(spec_dir, rows, name):
    path = write_dh_spec(spec_dir, rows, name=name)
    path.write_text(path.read_text() + "task: position\n")
    return load_robot(path)


@pytest.mark.parametrize(
    "rows,q3,kind,sign",
    [
        (ANTHRO, 0.0, "boundary", 1),
        (ANTHRO, math.pi, "boundary", -1),
        (ANTHRO_EQUAL, math.pi, "interior", 0),
    ],
    ids=["stretched-up", "folded-up", "equal-folded-at-shoulder"],
)
def test_anthropomorphic_arm_where_shoulder_and_elbow_singularities_meet(
    spec_dir, rows, q3, kind, sign
):
    """Anthropomorphic 3R (axis 1 vertical through the shoulder o1 = (0, 0, d1), axes 2
    and 3 horizontal, links a2, a3), position task.  p - o1 = (c1 ρ, s1 ρ, ζ) with
    ρ = a2 c2 + a3 c23, ζ = a2 s2 + a3 s23, so |p - o1| = |a2 + a3 e^{i q3}| ∈
    [|a2 - a3|, a2 + a3] and every point of that shell is reached (q1, q2 free).
    At q2 = π/2 the tip is on axis 1 (shoulder singular) and q3 ∈ {0, π} is the
    elbow singularity: J = [0, -(a2 + a3) e_r, -a3 e_r] at q3 = 0, rank 1 (drop 2).
    Stretched (|p - o1| = a2 + a3): boundary, outward +z blocked.  Folded with
    a2 > a3 (|p - o1| = a2 - a3, the inner sphere): boundary, -z (towards o1)
    blocked.  Folded with a2 = a3: the tip is o1, the centre of the ball: interior."""
    robot = _position_robot(spec_dir, rows, f"anthro_{rows[1][0]}_{q3:.0f}")
    q = np.array([0.3, math.pi / 2, q3])
    p = dh_fk(rows, q)[-1][:3, 3]
    a2, a3 = rows[1][0], rows[2][0]
    assert np.linalg.norm(p - [0, 0, 0.3]) == pytest.approx(abs(a2 + a3 * math.cos(q3)), abs=1e-12)
    a = analyze(robot, q)
    assert a.rank == 1 and a.generic_rank == 3
    assert a.classification.kind == kind and a.classification.certain
    if sign:
        # λ_max(H_u) = 0 on the whole half-circle u_z·sign ≥ 0 here (joint 1 does not
        # move the tip at all): the tie-break picks ±z to within FD noise.
        np.testing.assert_allclose(a.classification.blocked_direction, [0, 0, sign], atol=1e-3)


UR_DH = [  # UR5 standard DH (Universal Robots), metres
    (0.0, math.pi / 2, 0.089159, 0.0),
    (-0.425, 0.0, 0.0, 0.0),
    (-0.39225, 0.0, 0.0, 0.0),
    (0.0, math.pi / 2, 0.10915, 0.0),
    (0.0, -math.pi / 2, 0.09465, 0.0),
    (0.0, 0.0, 0.0823, 0.0),
]


@pytest.fixture(scope="module")
def ur_dh(spec_dir):
    return load_robot(write_dh_spec(spec_dir, UR_DH, name="ur5_dh"))


@pytest.mark.parametrize("q4,kind", [(-math.pi / 2, "boundary"), (math.pi / 2, "interior")])
def test_ur_type_arm_with_elbow_and_wrist_singular(ur_dh, q4, kind):
    """UR-type arm (standard DH), elbow stretched (q3 = 0) and wrist singular (q5 = 0):
    rank 6 - 2 = 4.  The point o5 = o6 - d6 z6 is fixed by the pose, and
    o5 - o1 = (a2 x2 + a3 x3 + d5 z4) + d4 z1 with the bracket in the plane normal to
    z1 (z4 ⊥ z3 ∥ z1), so |o5 - o1|² ≤ (|a2| + |a3| + d5)² + d4² for every
    configuration.  q4 = -π/2 puts z4 = -x3: the planar chain a2, a3, d5 is fully
    stretched, equality holds, boundary; the blocked direction increases |o5 - o1|:
    n·δo5 = n·δp - d6 ω·(z6 × n), i.e. unit-free normal ∝ (L n, -d6 z6 × n).
    q4 = +π/2 folds d5 back: o5 is 0.72 m from the axis-2 line while o4 may be up to
    |a2| + |a3| = 0.817 m; near x* the wrist's axis z4 = ±(z1 × z6)/|·| takes any
    in-plane direction and one of the two wrist branches always keeps
    |o4 - o1| within reach: interior."""
    q = np.array([0.3, -1.0, 0.0, q4, 0.0, 0.4])
    F = dh_fk(UR_DH, q)
    o1, o5, z6 = F[1][:3, 3], F[5][:3, 3], F[6][:3, 2]
    np.testing.assert_allclose(o5, F[6][:3, 3] - 0.0823 * z6, atol=1e-12)
    reach = 0.425 + 0.39225 + (0.09465 if kind == "boundary" else -0.09465)
    assert np.linalg.norm(o5 - o1) ** 2 == pytest.approx(reach**2 + 0.10915**2, abs=1e-12)
    L = ur_dh.length_scale
    Ui, s, _ = np.linalg.svd(_dh_jacobian(UR_DH, q, L))
    assert int(np.sum(s > 1e-6 * s[0])) == 4
    a = analyze(ur_dh, q)
    assert a.rank == 4 and a.classification.kind == kind and a.classification.certain
    if kind == "boundary":
        n = unit(o5 - o1)
        normal = unit(np.concatenate([L * n, -0.0823 * np.cross(z6, n)]))
        lost = Ui[:, 4:].T
        assert np.linalg.norm(lost @ normal) == pytest.approx(1.0, abs=1e-6)
        # The reported direction violates |o5 - o1| ≤ R to first order: truly blocked.
        # (At this rank-2 corner other blocked directions exist besides the normal.)
        u = a.classification.blocked_direction
        assert np.linalg.norm(lost @ u) == pytest.approx(1.0, abs=1e-6)
        assert u @ normal > 0.9


# ---------------------------------------------------------------------------
# Evidence: every witness re-checked with independent forward kinematics
# ---------------------------------------------------------------------------
def _check_witnesses(evidence, fk, x_p, x_R, L, limits, task_rows):
    """Each reached attempt's witness lands on x* ⊕ (±ε u) within its residual (FK
    from ``fk``, not singscan); a certain blocked side has no witness at all."""
    checked = 0
    for t in evidence:
        u = np.asarray(t["u"])
        for side in t["sides"]:
            sign = 1 if side["sign"] == "+" else -1
            for at in side["attempts"]:
                w = at["witness"]
                if not at["reached"]:
                    assert w is None
                    continue
                w = np.asarray(w)
                assert np.all(w >= limits[:, 0] - 1e-12) and np.all(w <= limits[:, 1] + 1e-12)
                d6 = np.zeros(6)
                d6[task_rows] = sign * at["epsilon"] * u
                p_t, R_t = x_p + d6[:3] * L, pin.exp3(d6[3:]) @ x_R
                p, R = fk(w)
                e = np.concatenate([(p - p_t) / L, pin.log3(R @ R_t.T)])[task_rows]
                assert np.linalg.norm(e) <= at["residual"] * (1 + 1e-6) + 1e-12
                assert at["residual"] < 0.1 * at["epsilon"]
                checked += 1
            if side["certain"] and not side["reached"]:
                assert all(at["witness"] is None for at in side["attempts"])
    return checked


@pytest.mark.parametrize(
    "q",
    [(0.4, 0.8, ELBOW_T3, 0.0, 0.0, -0.3), (0.1, 0.2, -1.4, 0.3, 0.0, 0.4)],
    ids=["boundary", "interior"],
)
def test_puma_witnesses_land_on_their_targets(puma, q):
    a = analyze(puma, q)
    doc = a.to_json()
    assert doc["certain"] is True and doc["uncertainty"] == ""
    p, R = _dh_pose(PUMA_DH, np.array(q))
    n = _check_witnesses(
        doc["evidence"],
        lambda w: _dh_pose(PUMA_DH, w),
        p,
        R,
        puma.length_scale,
        puma.limits,
        list(range(6)),
    )
    assert n >= 3  # the reached sides, at every ε of the ladder
    if doc["classification"] == "boundary":
        sides = [s for t in doc["evidence"] for s in t["sides"] if not s["reached"]]
        assert sides and all(s["certain"] for s in sides[:1])


def test_2r_check_json_and_explain_from_the_cli(cli, robots_dir):
    """planar 2R (links 1, 1) stretched at θ1 = 0.3: the outward side (x* + ε p̂) is
    beyond the reach l1 + l2 = 2 for every configuration; the inward side is reached
    by θ2 ≠ 0.  The JSON evidence and the --explain lines say so."""
    import json

    proc = cli("check", robots_dir / "planar_2r.yaml", "--q", "0.3", "0", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["classification"] == "boundary" and doc["certain"] is True
    tip = planar_2r_fk([0.3, 0.0], 1.0, 1.0)
    np.testing.assert_allclose(doc["blocked_direction"], unit(tip), atol=1e-9)

    def fk(w):
        xy = planar_2r_fk(w, 1.0, 1.0)
        c, s = math.cos(w[0] + w[1]), math.sin(w[0] + w[1])
        return np.array([xy[0], xy[1], 0.0]), np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])

    L = doc["robot"]["length_scale"]
    limits = np.array([[-math.pi, math.pi]] * 2)
    p, R = fk([0.3, 0.0])
    assert _check_witnesses(doc["evidence"], fk, p, R, L, limits, [0, 1]) >= 3
    words = doc["evidence"][0]["words"]
    assert words.startswith("outward radial")


def test_explain_lines_say_what_was_reached(robot_2r):
    from io import StringIO

    from rich.console import Console

    from singscan.report import render_check

    buf = StringIO()
    render_check(analyze(robot_2r, [0.3, 0.0]), Console(file=buf, width=200), explain=True)
    text = buf.getvalue()
    assert "NOT reached from" in text and "reached; at ε" in text
    assert "certain: the verdict holds" in text


def test_a_search_that_did_not_converge_is_never_a_certain_boundary(robot_2r):
    """With no iteration at all the probe reaches nothing: the equal-link 2R folded
    onto its base (interior, the centre of the disc) and stretched (boundary) must
    not be reported as certain boundaries."""
    from singscan.classify.reach import ProbeSettings

    for q in (np.array([0.4, math.pi]), np.array([0.4, 0.0])):
        U, _, Vt = np.linalg.svd(robot_2r.jacobian(q))
        c = classify(robot_2r, q, U, Vt, 1, 2, ProbeSettings(iterations=0, random_starts=4))
        assert not c.certain and c.uncertainty
        assert "UNCERTAIN" in c.reason


def test_classifying_many_at_once_changes_nothing(robot_2r):
    """classify_many solves the probes of several configurations in one batch; each
    result is the one-at-a-time result, evidence and witnesses included (stretched
    2R: boundary; folded: interior; a regular one)."""
    from singscan.classify.classification import classify_many

    qs = [np.array([0.3, 0.0]), np.array([0.4, math.pi]), np.array([0.2, 1.0])]
    points = []
    for q in qs:
        U, s, Vt = np.linalg.svd(robot_2r.jacobian(q))
        points.append((q, U, Vt, int(np.sum(s > 1e-6 * max(s[0], 1.0))), s))
    together = classify_many(robot_2r, points, 2)
    assert [c.kind for c in together] == ["boundary", "interior", "regular"]
    for (q, U, Vt, rank, s), c in zip(points, together):
        alone = classify(robot_2r, q, U, Vt, rank, 2, s=s)
        assert (alone.kind, alone.certain, alone.reason) == (c.kind, c.certain, c.reason)
        for ta, tc in zip(alone.evidence, c.evidence):
            assert ta.to_json() == tc.to_json()


def test_classify_sizes_its_probe_from_the_singular_values_it_is_given(robot_2r, monkeypatch):
    """The caller's SVD is used, not recomputed: with s given, no SVD of J(q) is taken
    in classify (and the class is the known one: stretched 2R, boundary)."""
    import singscan.classify.classification as cl

    q = np.array([0.3, 0.0])
    U, s, Vt = np.linalg.svd(robot_2r.jacobian(q))
    rank = int(np.sum(s > 1e-6 * max(s[0], 1.0)))
    J = robot_2r.jacobian(q)
    again = []
    real = np.linalg.svd

    def counted(a, *args, **kwargs):
        if np.shape(a) == J.shape and np.array_equal(a, J):
            again.append(1)
        return real(a, *args, **kwargs)

    monkeypatch.setattr(cl.np.linalg, "svd", counted)
    c = cl.classify(robot_2r, q, U, Vt, rank, 2, s=s)
    assert c.kind == "boundary"
    assert again == []  # J(q) is not decomposed again
