"""Aspects and cuspidality against independent truth (hand derivations, own kinematics).

Every expected count is derived here, not read from singscan: the planar 2R by
hand (det J = l1 l2 sin θ2), limits that cut an aspect by hand, the UR5 from
Capco, Safey El Din and Schicho (ISSAC 2020: 8 aspects) with the 8 IK solutions
of a pose from closed-form inverse kinematics on the published DH table (checked
on plain Pinocchio forward kinematics),
the PUMA 560 from its det J factorisation (checked here against Pinocchio) and
a grid labelling of the (q2, q3) rectangle, and a cuspidal orthogonal 3R arm
whose witness this file checks with its own forward kinematics.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.optimize import least_squares

from conftest import fd_jacobian, planar_2r_fk, write_planar_spec
from singscan.aspects import AspectSettings, find_aspects
from singscan.aspects.domain import joint_domain
from singscan.exceptions import SingscanError
from singscan.model.loading import load_robot


def _wrap(d):
    return (np.asarray(d) + np.pi) % (2 * np.pi) - np.pi


# -- planar 2R ---------------------------------------------------------------------------
def test_planar_2r_has_two_aspects_split_by_the_sign_of_theta2(robot_2r):
    res = find_aspects(robot_2r, AspectSettings(samples=800, poses=6))
    assert res.count == 2 and res.certain and res.evidence.lower_bound == 2
    assert res.domain == ("circle", "circle")
    # det J = l1 l2 sin θ2 (by hand): the aspect's det sign is the sign of sin θ2.
    signs = sorted(a.det_sign for a in res.aspects)
    assert signs == [-1, 1]
    for a in res.aspects:
        assert np.sign(math.sin(a.representative[1])) == a.det_sign
        assert a.volume_fraction == pytest.approx(0.5, abs=5 * a.volume_stderr + 1e-9)
        # Both walls θ2 = 0 and θ2 = ±π separate the two aspects, named as sweep names them.
        assert {b[0] for b in a.bounded_by} == {1 - a.index}
        assert {b[1] for b in a.bounded_by} == {"joint2 = 0.000", "joint2 = ±π"}
    b = res.branches
    assert b is not None and b.verdict == "not cuspidal" and not b.certain
    assert set(b.solutions) == {2} and b.max_in_one_aspect == 1


def test_planar_2r_ik_solutions_lie_in_the_aspects_of_their_elbow_sign(robot_2r):
    # Elbow up / down by hand: θ2 = ±acos((r² - 2) / 2) for l1 = l2 = 1.
    x = planar_2r_fk([0.4, 1.1], 1.0, 1.0)
    c2 = (x @ x - 2.0) / 2.0
    sols = []
    for t2 in (math.acos(c2), -math.acos(c2)):
        t1 = math.atan2(x[1], x[0]) - math.atan2(math.sin(t2), 1 + math.cos(t2))
        assert np.allclose(planar_2r_fk([t1, t2], 1.0, 1.0), x)
        sols.append([t1, t2])
    res = find_aspects(robot_2r, AspectSettings(samples=500, poses=0), points=np.array(sols))
    a_up, a_down = res.located
    assert a_up >= 0 and a_down >= 0 and a_up != a_down
    assert res.aspects[a_up].det_sign == 1 and res.aspects[a_down].det_sign == -1


def test_joint_limits_that_cut_an_aspect_raise_the_count(tmp_path):
    # θ2 ∈ [π/2, 2.4π] is an interval (less than a full turn) holding the singular
    # values π and 2π: three pieces (π/2, π), (π, 2π), (2π, 2.4π); θ1 is a circle.
    # With a full turn θ2 ∈ (2π, 2.4π) ≡ (0, 0.4π) would belong to the aspect
    # (0, π); the limit at π/2 ≡ 2.5π cuts it off.  So 3 aspects, of shares
    # 0.5/1.9, 1/1.9 and 0.4/1.9.
    lim = f"[[{-math.pi!r}, {math.pi!r}], [{math.pi / 2!r}, {2.4 * math.pi!r}]]"
    path = write_planar_spec(tmp_path, [1.0, 1.0], name="cut2r", limits=lim)
    robot = load_robot(path)
    assert joint_domain(robot).describe() == ["circle", "interval"]
    res = find_aspects(robot, AspectSettings(samples=1500, poses=0))
    assert res.count == 3 and res.evidence.lower_bound == 3 and res.certain
    pieces = sorted(
        (int(np.searchsorted([math.pi, 2 * math.pi], a.representative[1])), a.volume_fraction)
        for a in res.aspects
    )
    assert [p for p, _ in pieces] == [0, 1, 2]
    for (_, share), want in zip(pieces, (0.5 / 1.9, 1 / 1.9, 0.4 / 1.9)):
        assert share == pytest.approx(want, abs=0.05)


# -- UR5 ------------------------------------------------------------------------------
# The UR5's published DH table (Universal Robots; Hawkins, "Analytic inverse kinematics
# for the Universal Robots UR-5/UR-10 arms", 2013): d1, a2, a3, d4, d5, d6 in metres.
UR5_D1, UR5_A2, UR5_A3, UR5_D4, UR5_D5, UR5_D6 = (
    0.089159,
    -0.425,
    -0.39225,
    0.10915,
    0.09465,
    0.0823,
)
UR_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
UR_LINKS = (
    (UR5_D1, 0.0),
    (0.0, UR5_A2),
    (0.0, UR5_A3),
    (UR5_D4, 0.0),
    (UR5_D5, 0.0),
    (UR5_D6, 0.0),
)


def _dh(theta, d, a, alpha):
    """The standard DH transform Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def _ur_fk(th):
    T = np.eye(4)
    for t, (d, a), al in zip(th, UR_LINKS, UR_ALPHA):
        T = T @ _dh(t, d, a, al)
    return T


def _ur_ik(T):
    """The 8 closed-form solutions of the UR5 for the DH-frame pose ``T`` (generic pose).

    Wrist centre p05 = T·(0, 0, -d6): θ1 = atan2(p05) ± acos(d4 / |p05_xy|) + π/2;
    θ5 = ± acos((p06_x s1 - p06_y c1 - d4) / d6); θ6 from the first two columns of
    T⁻¹; then frame 4's origin in frame 1 is a planar 2R point,
    a2 (c2, s2) + a3 (c23, s23), which gives θ3 = ± acos(...) and θ2; θ4 closes
    the chain (T34's rotation about z).
    """
    sols = []
    p05 = T @ np.array([0.0, 0.0, -UR5_D6, 1.0])
    rxy = math.hypot(p05[0], p05[1])
    psi, phi = math.atan2(p05[1], p05[0]), math.acos(UR5_D4 / rxy)
    T60 = np.linalg.inv(T)
    for t1 in (psi + phi + math.pi / 2, psi - phi + math.pi / 2):
        s1, c1 = math.sin(t1), math.cos(t1)
        c5 = (T[0, 3] * s1 - T[1, 3] * c1 - UR5_D4) / UR5_D6
        for t5 in (math.acos(c5), -math.acos(c5)):
            s5 = math.sin(t5)
            X, Y = T60[:3, 0], T60[:3, 1]
            t6 = math.atan2((-X[1] * s1 + Y[1] * c1) / s5, (X[0] * s1 - Y[0] * c1) / s5)
            T01 = _dh(t1, UR5_D1, 0.0, UR_ALPHA[0])
            T46 = _dh(t5, UR5_D5, 0.0, UR_ALPHA[4]) @ _dh(t6, UR5_D6, 0.0, UR_ALPHA[5])
            T14 = np.linalg.inv(T01) @ T @ np.linalg.inv(T46)
            px, py = T14[0, 3], T14[1, 3]
            c3 = (px * px + py * py - UR5_A2**2 - UR5_A3**2) / (2 * UR5_A2 * UR5_A3)
            for t3 in (math.acos(c3), -math.acos(c3)):
                t2 = math.atan2(py, px) - math.atan2(
                    UR5_A3 * math.sin(t3), UR5_A2 + UR5_A3 * math.cos(t3)
                )
                T34 = np.linalg.inv(_dh(t2, 0.0, UR5_A2, 0.0) @ _dh(t3, 0.0, UR5_A3, 0.0)) @ T14
                sols.append([t1, t2, t3, math.atan2(T34[1, 0], T34[0, 0]), t5, t6])
    return np.array(sols)


def test_ur5_has_eight_aspects_one_per_ik_solution(ur5):
    # Capco, Safey El Din, Schicho (ISSAC 2020): generic UR arms have exactly 8 aspects.
    # 1. The shipped UR5 (example-robot-data URDF, tool0) is the DH chain up to constant
    #    base and tool transforms: F(q) = Rz(π) T_dh(q) E, checked on Pinocchio FK.
    B = np.diag([-1.0, -1.0, 1.0, 1.0])
    E = np.linalg.inv(B @ _ur_fk(np.zeros(6))) @ ur5.placement(np.zeros(6)).homogeneous
    rng = np.random.default_rng(5)
    for q in rng.uniform(-math.pi, math.pi, (5, 6)):
        assert np.allclose(B @ _ur_fk(q) @ E, ur5.placement(q).homogeneous, atol=1e-12)
    # 2. The 8 closed-form solutions of a generic pose, each checked on Pinocchio FK.
    target = ur5.placement(np.array([0.3, -1.1, 1.4, -0.6, 1.2, 0.5])).homogeneous
    sols = _wrap(_ur_ik(np.linalg.inv(B) @ target @ np.linalg.inv(E)))
    assert len(sols) == 8
    for q in sols:
        assert np.allclose(ur5.placement(q).homogeneous, target, atol=1e-10)
    assert min(np.linalg.norm(_wrap(a - b)) for i, a in enumerate(sols) for b in sols[:i]) > 0.1
    # 3. Each lies in its own aspect, whose det sign is the solution's.
    res = find_aspects(ur5, AspectSettings(samples=3000, poses=0), points=sols)
    assert res.count == 8 and res.evidence.lower_bound == 8 and res.certain
    assert sorted(res.located) == list(range(8))
    for q, a in zip(sols, res.located):
        det = np.linalg.det(fd_jacobian(ur5, q))
        assert np.sign(det) == res.aspects[a].det_sign


# -- PUMA 560 --------------------------------------------------------------------------
A2, A3, D4 = 0.4318, 0.0203, 0.4318  # the shipped puma560_dh.yaml


def _factors(q):
    s3, c3 = math.sin(q[2]), math.cos(q[2])
    f_elbow = A3 * s3 + D4 * c3
    f_shoulder = A2 * math.cos(q[1]) + A3 * math.cos(q[1] + q[2]) - D4 * math.sin(q[1] + q[2])
    return A2 * math.sin(q[4]) * f_elbow * f_shoulder


def test_puma560_count_from_its_det_factorisation(puma):
    # 1. det J = k · a2 s5 (a3 s3 + d4 c3)(a2 c2 + a3 c23 - d4 s23) with one constant k
    #    (checked here on Pinocchio Jacobians by finite differences).
    rng = np.random.default_rng(2)
    ratios = []
    for _ in range(6):
        q = puma.clip(rng.uniform(-2, 2, 6))
        ratios.append(np.linalg.det(fd_jacobian(puma, q)) / _factors(q))
    assert np.allclose(ratios, ratios[0], rtol=1e-5)
    # 2. q1, q4, q6 do not appear; q5 ∈ [-100°, 100°] is cut once, at 0: 2 pieces.
    #    The (q2, q3) rectangle [-45°, 225°] × [-225°, 45°] is cut by the line
    #    a3 s3 + d4 c3 = 0 (q3 = -87.3°) and the curve of the shoulder factor:
    #    its regions are the connected components of each sign pattern on a grid.
    q2 = np.radians(np.linspace(-45, 225, 901))
    q3 = np.radians(np.linspace(-225, 45, 901))
    Q2, Q3 = np.meshgrid(q2, q3, indexing="ij")
    f1 = A3 * np.sin(Q3) + D4 * np.cos(Q3)
    f2 = A2 * np.cos(Q2) + A3 * np.cos(Q2 + Q3) - D4 * np.sin(Q2 + Q3)
    pattern = 2 * (f1 > 0) + (f2 > 0)
    regions = sum(ndimage.label(pattern == p)[1] for p in range(4))
    assert regions == 6  # two of them small (shares 0.8% and 0.6% of the rectangle)
    res = find_aspects(puma, AspectSettings(samples=4000, poses=0))
    assert res.count == 2 * regions
    assert res.evidence.lower_bound <= res.count
    assert res.domain == ("interval",) * 5 + ("circle",)  # q6 spans ±266°: a full turn


# -- a cuspidal orthogonal 3R ------------------------------------------------------------
# Wenger's classic cuspidal orthogonal 3R positioning arm (modified DH, α2 = -90°,
# α3 = 90°): d2 = 1, d3 = 2, d4 = 1.5, r2 = 1, r3 = 0 (Wenger, "Cuspidal and
# noncuspidal robot manipulators", Robotica 25, 2007; Baili, Wenger, Chablat,
# ICRA 2004).  Joint i sits at TransX(a_{i-1}) RotX(α_{i-1}) TransZ(d_i); the tip is
# d4 along x3.
ORTH = dict(d2=1.0, d3=2.0, d4=1.5, r2=1.0, r3=0.0)


def _orth_urdf(d2, d3, d4, r2, r3) -> str:
    def joint(name, parent, child, a, alpha, d):
        y, z = -d * math.sin(alpha), d * math.cos(alpha)
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{a} {y} {z}" rpy="{alpha} 0 0"/>'
            f'<axis xyz="0 0 1"/><limit lower="{-math.pi!r}" upper="{math.pi!r}" '
            'effort="1" velocity="1"/></joint>'
        )

    links = "".join(f'<link name="{n}"/>' for n in ("base", "l1", "l2", "l3", "tip"))
    return (
        f'<?xml version="1.0"?><robot name="orth3r">{links}'
        + joint("j1", "base", "l1", 0.0, 0.0, 0.0)
        + joint("j2", "l1", "l2", d2, -math.pi / 2, r2)
        + joint("j3", "l2", "l3", d3, math.pi / 2, r3)
        + f'<joint name="t" type="fixed"><parent link="l3"/><child link="tip"/>'
        f'<origin xyz="{d4} 0 0" rpy="0 0 0"/></joint></robot>'
    )


def _orth_fk(q, d2, d3, d4, r2, r3):
    """The tip position by modified-DH products (numpy only)."""

    def T(a, alpha, d, theta):
        ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
        return np.array(
            [
                [ct, -st, 0, a],
                [st * ca, ct * ca, -sa, -d * sa],
                [st * sa, ct * sa, ca, d * ca],
                [0, 0, 0, 1],
            ]
        )

    M = T(0, 0, 0, q[0]) @ T(d2, -math.pi / 2, r2, q[1]) @ T(d3, math.pi / 2, r3, q[2])
    return (M @ np.array([d4, 0, 0, 1.0]))[:3]


def _orth_jac(q):
    h = 1e-6
    return np.stack(
        [(_orth_fk(q + h * e, **ORTH) - _orth_fk(q - h * e, **ORTH)) / (2 * h) for e in np.eye(3)],
        axis=1,
    )


def test_orthogonal_3r_is_cuspidal_with_a_checkable_witness(tmp_path):
    path = tmp_path / "orth3r.urdf"
    path.write_text(_orth_urdf(**ORTH))
    robot = load_robot(path, frame="tip", task="position")
    res = find_aspects(robot, AspectSettings(samples=1500, poses=12))
    b = res.branches
    assert b is not None and b.verdict == "cuspidal" and b.certain
    w = b.witness
    assert w is not None
    qa, qb = (np.asarray(s) for s in w.solutions)
    # Both are IK solutions of the witness pose (own FK), and they are distinct.
    for q in (qa, qb):
        assert np.allclose(_orth_fk(q, **ORTH), w.position, atol=1e-8)
    assert np.linalg.norm(_wrap(qa - qb)) > 1e-3

    # Own IK: the pose has the witness pair among its solutions (and at most 4).
    def resid(q):
        return _orth_fk(q, **ORTH) - w.position

    rng = np.random.default_rng(3)
    sols = []
    for _ in range(80):
        r = least_squares(resid, rng.uniform(-np.pi, np.pi, 3), xtol=1e-15, ftol=1e-15)
        q = _wrap(r.x)
        if np.linalg.norm(resid(q)) < 1e-9 and all(
            np.linalg.norm(_wrap(q - s)) > 1e-5 for s in sols
        ):
            sols.append(q)
    assert 2 <= len(sols) <= 4
    for q in (qa, qb):
        assert min(np.linalg.norm(_wrap(q - s)) for s in sols) < 1e-6
    # The path: dense σ_min sampling (own Jacobian) along each segment, the shorter
    # way round; det J keeps one sign from qa to qb (one aspect holds both).
    path_q = [np.asarray(p) for p in w.path]
    assert np.allclose(path_q[0], qa) and np.allclose(path_q[-1], qb)
    sig, dets = [], []
    for p0, p1 in zip(path_q, path_q[1:]):
        d = _wrap(p1 - p0)
        for t in np.linspace(0, 1, 400):
            J = _orth_jac(p0 + t * d)
            sig.append(np.linalg.svd(J, compute_uv=False)[-1])
            dets.append(np.linalg.det(J))
    assert min(sig) > 1e-4
    assert np.all(np.sign(dets) == np.sign(dets[0]))


# -- options and output ------------------------------------------------------------------
def test_bad_settings_name_the_parameter():
    with pytest.raises(SingscanError) as err:
        AspectSettings(samples=3)
    assert err.value.parameter == "samples"


def test_cli_json_and_table(cli):
    p = cli("aspects", "planar_2r", "--samples", "400", "--poses", "2", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)  # conftest validates it against singscan.aspects/1
    assert doc["schema"] == "singscan.aspects/1" and doc["count"] == 2
    p = cli("aspects", "planar_2r", "--samples", "400", "--poses", "0")
    assert p.returncode == 0 and "2 aspects" in p.stdout
    p = cli("aspects", "planar_2r", "--samples", "3")
    assert p.returncode == 2 and p.stderr.startswith("error: --samples")


def test_cli_plot_draws_the_joint_map(cli, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "aspects.png"
    p = cli("aspects", "planar_2r", "--samples", "300", "--poses", "0", "--plot", str(out))
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p = cli("aspects", "ur5", "--plot", str(tmp_path / "x.png"))
    assert p.returncode == 2 and "2 or 3 joints" in p.stderr


def test_report_section_states_the_count(robot_2r):
    from singscan.aspects.report_section import aspects_html

    text = aspects_html(robot_2r, AspectSettings(samples=300, poses=2))
    assert text.startswith('<h2 id="aspects">Aspects (2)</h2>')
    assert "proven lower bound 2" in text and "not cuspidal" in text


def test_redundant_arm_gets_no_cuspidality_verdict(panda):
    # 7 joints, 6 task rows: the IK solutions of a pose form self-motion manifolds, so
    # "two solutions in one aspect" says nothing; no det J, so no proven separator.
    res = find_aspects(panda, AspectSettings(samples=300, poses=2))
    assert res.branches is None and not res.square
    assert "redundant" in res.note and res.evidence.separators == ()
    assert res.to_json()["ik"] is None


def _two_planar_arms_urdf(limit_right: tuple[float, float]) -> str:
    """Two planar 2R arms about z on one base: left l = (1, 1), right l = (1, 0.5)."""

    def arm(side, l2, lo2, hi2):
        return f"""
  <link name="{side}_l1"/><link name="{side}_l2"/><link name="{side}_tip"/>
  <joint name="{side}_j1" type="revolute"><parent link="base"/><child link="{side}_l1"/>
    <origin xyz="0 {1 if side == "left" else -1} 0"/><axis xyz="0 0 1"/>
    <limit lower="{-math.pi!r}" upper="{math.pi!r}" effort="1" velocity="1"/></joint>
  <joint name="{side}_j2" type="revolute"><parent link="{side}_l1"/><child link="{side}_l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="{lo2!r}" upper="{hi2!r}" effort="1" velocity="1"/></joint>
  <joint name="{side}_tool" type="fixed"><parent link="{side}_l2"/><child link="{side}_tip"/>
    <origin xyz="{l2} 0 0"/></joint>"""

    return (
        '<robot name="two_arms"><link name="base"/>'
        + arm("left", 1.0, -math.pi, math.pi)
        + arm("right", 0.5, *limit_right)
        + "</robot>"
    )


def test_multi_limb_robot_counts_each_limb(cli, tmp_path):
    # Per limb, as sweep does.  Each arm's planar Jacobian has det = l1 l2 sin θ2 (by
    # hand): the left arm (full turns) has the 2 aspects of sin θ2 > 0 and < 0; the
    # right arm's θ2 ∈ [π/2, 2.4π] is an interval holding π and 2π, cut into three
    # pieces as in test_joint_limits_that_cut_an_aspect_raise_the_count.
    path = tmp_path / "two_arms.urdf"
    path.write_text(_two_planar_arms_urdf((math.pi / 2, 2.4 * math.pi)))
    p = cli("aspects", str(path), "--task", "planar", "--samples", "1200", "--poses", "2", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    limbs = {limb["robot"]["frame"]: limb for limb in doc["limbs"]}
    assert set(limbs) == {"left_tip", "right_tip"}
    left, right = limbs["left_tip"], limbs["right_tip"]
    assert left["count"] == 2 and left["certain"] and left["evidence"]["lower_bound"] == 2
    assert right["count"] == 3 and right["certain"] and right["evidence"]["lower_bound"] == 3
    assert right["domain"] == ["circle", "interval"]
    # The left arm's aspects hold one IK solution each of a pose: not cuspidal.
    assert left["ik"]["verdict"] == "not cuspidal"


# -- a 7-DOF SRS arm: its straight elbow is a codimension-1 wall -------------------------
def _srs_urdf(elbow: float) -> str:
    """Shoulder z-y-z about one point, upper arm 0.4 along z, elbow about y, forearm 0.4,
    wrist z-y-z about one point, tool 0.1: the SRS geometry (the KUKA LBR iiwa's)."""
    axes = ("0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1")
    offsets = (0.0, 0.0, 0.2, 0.2, 0.2, 0.2, 0.0)
    links = "".join(f'<link name="l{i}"/>' for i in range(8)) + '<link name="tool"/>'
    joints = ""
    for i, (ax, z) in enumerate(zip(axes, offsets)):
        lo, hi = (-elbow, elbow) if i == 3 else (-math.pi, math.pi)
        joints += (
            f'<joint name="q{i + 1}" type="revolute"><parent link="l{i}"/>'
            f'<child link="l{i + 1}"/><origin xyz="0 0 {z}"/><axis xyz="{ax}"/>'
            f'<limit lower="{lo!r}" upper="{hi!r}" effort="1" velocity="1"/></joint>'
        )
    joints += (
        '<joint name="t" type="fixed"><parent link="l7"/><child link="tool"/>'
        '<origin xyz="0 0 0.1"/></joint>'
    )
    return f'<robot name="srs7">{links}{joints}</robot>'


def test_srs_arm_straight_elbow_cuts_joint_space_in_two(tmp_path):
    # By hand: with the wrist centre W fixed by the pose, |SW| = 2·0.4·cos(q4/2) is
    # largest at q4 = 0, where W cannot move along SW whatever the other joints do: the
    # 6x7 Jacobian has rank 5 on the whole hyperplane q4 = 0 (codimension 1).  The
    # elbow's range [-2, 2] holds no other root of |SW|' (q4 = ±π), and the other
    # rank drops (shoulder q2 = 0, wrist q6 = 0) need a second condition (the seventh
    # joint makes up the lost direction), so they cut nothing: 2 aspects, q4 < 0, q4 > 0.
    path = tmp_path / "srs7.urdf"
    path.write_text(_srs_urdf(2.0))
    robot = load_robot(path, frame="tool")
    rng = np.random.default_rng(4)

    def smin(q):
        return np.linalg.svd(fd_jacobian(robot, q), compute_uv=False)[-1]

    Q = rng.uniform(0.3, 1.8, (6, 7)) * rng.choice([-1.0, 1.0], (6, 7))
    for q in Q:  # q4 = 0 is singular everywhere (own finite-difference Jacobian)
        q0 = q.copy()
        q0[3] = 0.0
        assert smin(q0) < 1e-7
        for k in (1, 5):  # q2 = 0 or q6 = 0 alone is not
            qk = q.copy()
            qk[k] = 0.0
            assert smin(qk) > 1e-4
    res = find_aspects(robot, AspectSettings(samples=160, poses=0))
    assert not res.square and res.branches is None and "redundant" in res.note
    # No det J, so no proven lower bound: the count is the settled number of components
    # (every stage of the search found 2), not certain.
    assert res.count == 2 and all(h[1] == 2 for h in res.evidence.history)
    assert res.evidence.lower_bound == 1 and not res.certain
    assert sorted(np.sign(a.representative[3]) for a in res.aspects) == [-1, 1]
    for a in range(2):  # each aspect on one side of the wall q4 = 0
        assert len(set(np.sign(res.samples[res.sample_aspect == a, 3]))) == 1


def test_redundant_planar_3r_codimension_2_set_cuts_nothing(tmp_path):
    # Planar 3R, task x y (n = 3 > m = 2).  By hand: the columns of J are z × (p - o_i),
    # so rank J < 2 exactly when the joints and the tip are collinear, q2, q3 ∈ {0, π}:
    # isolated lines of the 3-torus (codimension 2), which cut nothing: one aspect.
    path = write_planar_spec(tmp_path, [1.0, 0.8, 0.5], name="red3r")
    robot = load_robot(path, task="planar")
    assert (robot.n, robot.m) == (3, 2)
    J = fd_jacobian(robot, np.array([0.4, 0.0, np.pi]))[:2]
    assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-7  # collinear: singular
    res = find_aspects(robot, AspectSettings(samples=400, poses=0))
    assert res.count == 1 and "redundant" in res.note and res.branches is None
