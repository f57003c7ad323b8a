"""URDF/MJCF reading: mimic joints against hand-written planar kinematics,
MJCF slide ranges and joint equalities against the XML written here."""

from __future__ import annotations

import math

import numpy as np
import pytest

import singscan.kernels as kernels
from conftest import run_cli, strict_loads
from singscan.exceptions import RobotSpecError
from singscan.kernels.chain import chain_kernel, unsupported_reason
from singscan.model.loading import load_robot
from singscan.model.model_files import load_mjcf, load_urdf

LIMIT = 'effort="1" velocity="1"'
L1, L2, L3 = 1.0, 0.7, 0.4  # link lengths of the planar mimic arm
K, C = 2.0, 0.5  # q3 = K q2 + C


def revolute(name, parent, child, x, lower, upper, extra=""):
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>'
        f'<limit lower="{lower}" upper="{upper}" {LIMIT}/>{extra}</joint>'
    )


MIMIC_URDF = (
    '<robot name="m"><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>'
    '<link name="tip"/>'
    + revolute("j1", "l0", "l1", 0, -3, 3)
    + revolute("j2", "l1", "l2", L1, -3, 3)
    + revolute("j3", "l2", "l3", L2, -2, 2, f'<mimic joint="j2" multiplier="{K}" offset="{C}"/>')
    + f'<joint name="f" type="fixed"><parent link="l3"/><child link="tip"/>'
    f'<origin xyz="{L3} 0 0"/></joint></robot>'
)


def tip_by_hand(q1, q2):
    """Planar FK written out: the three link angles are q1, q1+q2, q1+q2+(K q2 + C)."""
    a1, a2 = q1, q1 + q2
    a3 = a2 + K * q2 + C
    return np.array(
        [
            L1 * math.cos(a1) + L2 * math.cos(a2) + L3 * math.cos(a3),
            L1 * math.sin(a1) + L2 * math.sin(a2) + L3 * math.sin(a3),
        ]
    )


@pytest.fixture()
def mimic_robot(tmp_path):
    p = tmp_path / "m.urdf"
    p.write_text(MIMIC_URDF)
    return load_robot(str(p), task="planar", frame="tip")


def test_mimic_joint_is_not_a_moving_joint(mimic_robot):
    assert mimic_robot.joints == ["j1", "j2"]
    # j3 = 2 j2 + 0.5 ∈ [-2, 2] ⇔ j2 ∈ [-1.25, 0.75], within j2's own [-3, 3].
    np.testing.assert_allclose(mimic_robot.limits, [[-3, 3], [-1.25, 0.75]])


@pytest.mark.parametrize("q", [(0.3, -0.2), (-1.0, 0.6), (2.0, -1.1)])
def test_mimic_kinematics_match_hand_fk_and_its_differences(mimic_robot, q):
    q = np.array(q)
    np.testing.assert_allclose(
        mimic_robot.placement(q).translation[:2], tip_by_hand(*q), atol=1e-12
    )
    h = 1e-6
    fd = np.column_stack(
        [(tip_by_hand(*(q + h * e)) - tip_by_hand(*(q - h * e))) / (2 * h) for e in np.eye(2)]
    )
    np.testing.assert_allclose(mimic_robot.jacobian(q, scaled=False), fd, atol=1e-8)
    # The batched evaluation agrees (whatever backend it picks for a mimic chain).
    J, _, p = kernels.jacobians(mimic_robot, q[None, :])
    np.testing.assert_allclose(J[0] * mimic_robot.length_scale, fd, atol=1e-8)


def test_chain_kernel_refuses_mimic_and_says_why(mimic_robot):
    assert chain_kernel(mimic_robot) is None
    assert "mimic" in (unsupported_reason(mimic_robot) or "")


def test_mimic_singularity_where_hand_jacobian_loses_rank(mimic_robot):
    """det of the hand Jacobian vanishes where q2 solves it; check the analysis agrees."""
    from singscan.classify.analysis import analyze

    def det(q2):
        h = 1e-6
        q = np.array([0.0, q2])
        J = np.column_stack(
            [(tip_by_hand(*(q + h * e)) - tip_by_hand(*(q - h * e))) / (2 * h) for e in np.eye(2)]
        )
        return np.linalg.det(J)

    # Bisection on the hand determinant alone, in j2's range.
    grid = np.linspace(-1.25, 0.75, 401)
    signs = np.sign([det(v) for v in grid])
    k = int(np.flatnonzero(signs[:-1] != signs[1:])[0])
    lo, hi = grid[k], grid[k + 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if np.sign(det(mid)) != np.sign(det(lo)) else (mid, hi)
    q_sing = np.array([0.0, 0.5 * (lo + hi)])
    assert analyze(mimic_robot, q_sing).rank == 1
    assert analyze(mimic_robot, q_sing + [0.0, 0.05]).rank == 2


def test_urdf_without_mimic_builds_as_before(tmp_path):
    p = tmp_path / "r.urdf"
    p.write_text(
        '<robot name="r"><link name="a"/><link name="b"/>'
        + revolute("j", "a", "b", 0, -1, 1)
        + "</robot>"
    )
    model = load_urdf(p)
    assert model.nq == 1 and model.lowerPositionLimit[0] == -1.0


SLIDE_MJCF = """<mujoco model="slider">
  <compiler angle="{angle}"/>
  <worldbody>
    <body name="b1">
      <joint name="s1" type="slide" axis="1 0 0" range="-0.5 0.25"/>
      <geom type="sphere" size="0.1"/>
      <body name="b2" pos="0 0 0.3">
        <joint name="h1" type="hinge" axis="0 0 1" range="{h1}"/>
        <geom type="sphere" size="0.1"/>
        <body name="b3" pos="0.4 0 0">
          <joint name="h2" type="hinge" axis="0 0 1" range="{h2}"/>
          <geom type="sphere" size="0.1"/>
          <site name="tip" pos="0.3 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  {equality}
</mujoco>
"""


@pytest.mark.parametrize(
    "angle,h1,h2,factor",
    [("degree", "-90 90", "-45 45", math.pi / 180), ("radian", "-1.5 1.5", "-0.7 0.7", 1.0)],
)
def test_mjcf_slide_ranges_are_lengths(tmp_path, angle, h1, h2, factor):
    p = tmp_path / "s.xml"
    p.write_text(SLIDE_MJCF.format(angle=angle, h1=h1, h2=h2, equality=""))
    model = load_mjcf(p)
    i = {model.names[j]: model.joints[j].idx_q for j in range(1, len(model.joints))}
    assert (model.lowerPositionLimit[i["s1"]], model.upperPositionLimit[i["s1"]]) == (-0.5, 0.25)
    lo, hi = (float(v) for v in h1.split())
    np.testing.assert_allclose(
        [model.lowerPositionLimit[i["h1"]], model.upperPositionLimit[i["h1"]]],
        [lo * factor, hi * factor],
    )


def test_mjcf_joint_equality_is_a_mimic_joint(tmp_path):
    p = tmp_path / "s.xml"
    eq = '<equality><joint joint1="h2" joint2="h1" polycoef="0.1 2 0 0 0"/></equality>'
    p.write_text(SLIDE_MJCF.format(angle="radian", h1="-1.5 1.5", h2="-0.7 0.7", equality=eq))
    robot = load_robot(str(p), frame="tip", task="position")
    assert robot.joints == ["s1", "h1"]
    # h2 = 0.1 + 2 h1 ∈ [-0.7, 0.7] ⇔ h1 ∈ [-0.4, 0.3]
    np.testing.assert_allclose(robot.limits[1], [-0.4, 0.3])
    s, h = 0.2, 0.25
    a2 = h + 0.1 + 2 * h
    by_hand = [s + 0.4 * math.cos(h) + 0.3 * math.cos(a2), 0.4 * math.sin(h) + 0.3 * math.sin(a2)]
    np.testing.assert_allclose(robot.placement(np.array([s, h])).translation[:2], by_hand)


def test_mjcf_equality_with_the_follower_first_is_one_line(tmp_path):
    p = tmp_path / "s.xml"
    eq = '<equality><joint joint1="h1" joint2="h2"/></equality>'
    p.write_text(SLIDE_MJCF.format(angle="radian", h1="-1 1", h2="-1 1", equality=eq))
    with pytest.raises(RobotSpecError, match="cannot follow"):
        load_mjcf(p)


def test_urdfdom_diagnostics_do_not_reach_stderr(tmp_path, capfd):
    p = tmp_path / "r.urdf"
    p.write_text('<robot name="r"><link name="a"/><link name="b"/></robot>')
    with pytest.raises(RobotSpecError, match="Two root links"):
        load_urdf(p)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_mimic_robot_refuses_to_travel_instead_of_crashing(mimic_robot):
    """Pinocchio 4.1 reads mimic joints back into a model that segfaults when evaluated."""
    import pickle

    from singscan.exceptions import ConfigurationError
    from singscan.model.recipe import recipe_of

    with pytest.raises(ConfigurationError, match="mimic joints cannot be sent"):
        pickle.dumps(mimic_robot)
    # The recipe exists (it fingerprints a sweep in this process) but does not travel.
    with pytest.raises(ConfigurationError, match="mimic joints cannot be sent"):
        pickle.dumps(recipe_of(mimic_robot))


def test_mimic_robot_sweeps_in_one_process(tmp_path):
    """A sweep of a robot with mimic joints (any arm with a Franka hand or a Robotiq
    gripper) used to stop at the recipe; it finds the hand determinant's singularity."""
    p = tmp_path / "m.urdf"
    p.write_text(MIMIC_URDF)
    out = run_cli("sweep", p, "--task", "planar", "--frame", "tip", "--samples", "256", "--json")
    assert out.returncode == 0, out.stderr
    res = strict_loads(out.stdout)
    q2 = [f["example_q"][1] for f in res["families"]]
    # The hand Jacobian's determinant (central differences of tip_by_hand) vanishes there.
    h = 1e-6

    def det(q):
        q = np.asarray(q)
        cols = [tip_by_hand(*(q + h * e)) - tip_by_hand(*(q - h * e)) for e in np.eye(2)]
        cols = [c / (2 * h) for c in cols]
        return np.linalg.det(np.column_stack(cols))

    assert q2 and all(abs(det([0.0, v])) < 1e-5 for v in q2)
    shard = run_cli("sweep", p, "--task", "planar", "--frame", "tip", "--samples", "256",
                    "--shard", "1/2", "--out", tmp_path / "part.json")  # fmt: skip
    assert shard.returncode == 2 and "mimic joints cannot be sent" in shard.stderr
    assert not (tmp_path / "part.json").exists()
