"""Model builders and build_robot (singscan.model.builders).

Expected values come from closed-form 2R/3R kinematics and an explicit numpy
DH product; build_robot's choices are checked against the model by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import singscan
from conftest import PUMA_DH, dh_fk, planar_2r_fk, planar_2r_jacobian
from singscan.exceptions import RobotSpecError
from singscan.model.builders import build_robot, dh_model, planar_model

LINKS_2R = [(1.0, 1.0), (1.0, 0.5), (0.3, 2.0), (0.7, 0.7)]


# ---------------------------------------------------------------------------
# Planar 2R: closed form
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("l1,l2", LINKS_2R)
def test_2r_det_j_is_l1_l2_sin_theta2(planar_robot, l1, l2):
    robot = planar_robot(l1, l2)
    assert robot.joints == ["joint1", "joint2"]
    assert robot.task == ("x", "y")
    rng = np.random.default_rng(1)
    for q in rng.uniform(-math.pi, math.pi, size=(25, 2)):
        J = robot.jacobian(q, scaled=False)
        assert J.shape == (2, 2)
        assert np.linalg.det(J) == pytest.approx(
            l1 * l2 * math.sin(q[1]), abs=1e-12 * (l1 + l2) ** 2
        )
        np.testing.assert_allclose(J, planar_2r_jacobian(q, l1, l2), rtol=0, atol=1e-12 * (l1 + l2))


@pytest.mark.parametrize("l1,l2", LINKS_2R)
def test_2r_scaled_jacobian_divides_linear_rows_by_reach(planar_robot, l1, l2):
    robot = planar_robot(l1, l2)
    assert robot.length_scale == pytest.approx(l1 + l2, rel=1e-12)
    rng = np.random.default_rng(2)
    for q in rng.uniform(-math.pi, math.pi, size=(10, 2)):
        np.testing.assert_allclose(
            robot.jacobian(q), planar_2r_jacobian(q, l1, l2) / (l1 + l2), rtol=0, atol=1e-12
        )
        assert np.linalg.det(robot.jacobian(q)) == pytest.approx(
            l1 * l2 * math.sin(q[1]) / (l1 + l2) ** 2, abs=1e-12
        )


@pytest.mark.parametrize("l1,l2", LINKS_2R)
def test_2r_forward_kinematics_closed_form(planar_robot, l1, l2):
    robot = planar_robot(l1, l2)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, size=(10, 2)):
        M = robot.placement(q)
        np.testing.assert_allclose(
            M.translation[:2], planar_2r_fk(q, l1, l2), rtol=0, atol=1e-12 * (l1 + l2)
        )
        assert M.translation[2] == pytest.approx(0.0, abs=1e-12 * (l1 + l2))
        # The planar tool orientation is a rotation about z by theta1 + theta2.
        c, s = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
        np.testing.assert_allclose(
            M.rotation, [[c, -s, 0], [s, c, 0], [0, 0, 1]], rtol=0, atol=1e-12
        )


@pytest.mark.parametrize("l1,l2", LINKS_2R)
def test_2r_workspace_annulus(planar_robot, l1, l2):
    robot = planar_robot(l1, l2)
    inner, outer = abs(l1 - l2), l1 + l2
    eps = 1e-12 * outer
    rng = np.random.default_rng(4)
    for q in rng.uniform(-math.pi, math.pi, size=(200, 2)):
        r = np.linalg.norm(robot.placement(q).translation)
        assert inner - eps <= r <= outer + eps
        # r^2 = l1^2 + l2^2 + 2 l1 l2 cos(theta2)
        assert r**2 == pytest.approx(
            l1**2 + l2**2 + 2 * l1 * l2 * math.cos(q[1]), abs=1e-12 * outer**2
        )
    for t1 in (-2.0, 0.0, 0.7, 3.0):
        assert np.linalg.norm(robot.placement([t1, 0.0]).translation) == pytest.approx(
            outer, abs=eps
        )
        assert np.linalg.norm(robot.placement([t1, math.pi]).translation) == pytest.approx(
            inner, abs=eps
        )


def test_3r_forward_kinematics(robot_3r):
    assert robot_3r.n == 3 and robot_3r.task == ("x", "y")
    assert robot_3r.length_scale == pytest.approx(2.3)
    links = (1.0, 0.8, 0.5)
    rng = np.random.default_rng(5)
    for q in rng.uniform(-math.pi, math.pi, size=(10, 3)):
        angles = np.cumsum(q)
        expected = [
            sum(l * math.cos(a) for l, a in zip(links, angles)),
            sum(l * math.sin(a) for l, a in zip(links, angles)),
        ]
        np.testing.assert_allclose(robot_3r.placement(q).translation[:2], expected, atol=1e-12)


# ---------------------------------------------------------------------------
# DH: explicit numpy product of standard DH matrices
# ---------------------------------------------------------------------------
def test_puma_dh_forward_kinematics_matches_numpy_dh(puma):
    assert puma.n == 6 and puma.task == ("x", "y", "z", "wx", "wy", "wz")
    rng = np.random.default_rng(6)
    for q in puma.sample(rng, 10):
        T = dh_fk(PUMA_DH, q)[-1]
        M = puma.placement(q)
        np.testing.assert_allclose(M.translation, T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(M.rotation, T[:3, :3], atol=1e-12)


MJCF_FLOATING = """<mujoco model="floating">
  <worldbody>
    <body name="base" pos="0 0 1">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.1 0.1" mass="1"/>
      <body name="l1" pos="0 0 0">
        <joint name="hip" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" mass="0.2"/>
        <body name="l2" pos="0 0 -0.4">
          <joint name="knee" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" mass="0.2"/>
          <site name="foot" pos="0 0 -0.4"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_floating_base_is_never_a_moving_joint(tmp_path):
    path = tmp_path / "floating.xml"
    path.write_text(MJCF_FLOATING)
    robot = singscan.load_robot(str(path), frame="foot", task="position")
    # The free joint (nq = 7, nv = 6) carries the chain but never moves in the analysis.
    assert robot.model.nq == 7 + 2
    assert robot.joints == ["hip", "knee"]
    with pytest.raises(singscan.SingscanError, match="degrees of freedom"):
        singscan.load_robot(str(path), frame="foot", joints=["root", "hip"])
    # The leg is a planar 2R in the xz plane (0.4 m links): stretched knee is singular.
    a = singscan.analyze(robot, [0.3, 0.0])
    assert a.rank == 1 and a.generic_rank == 2
    assert a.classification.kind == "boundary"


# ---------------------------------------------------------------------------
# build_robot on models made here
# ---------------------------------------------------------------------------
def test_build_robot_defaults_on_a_planar_model():
    robot = build_robot(planar_model([0.5, 0.25]), name="p")
    # Last frame (the tip), both joints, [-π, π], reach 0.75; every axis along z:
    # the in-plane task (issue 23), which the full task is on request.
    assert robot.frame == "ee" and robot.joints == ["joint1", "joint2"]
    np.testing.assert_array_equal(robot.limits, [[-math.pi, math.pi]] * 2)
    assert robot.task == ("x", "y")
    full = build_robot(planar_model([0.5, 0.25]), name="p", task="full")
    assert full.task == ("x", "y", "z", "wx", "wy", "wz")
    assert robot.length_scale == pytest.approx(0.75)
    np.testing.assert_allclose(
        robot.jacobian([0.3, 1.2], scaled=False)[:2], planar_2r_jacobian([0.3, 1.2], 0.5, 0.25)
    )


def test_build_robot_prismatic_dh_reach_adds_the_stroke():
    rows = [
        dict(a=0.4, alpha=0.0, d=0.0, theta=0.0),
        dict(a=0.0, alpha=0.0, d=0.1, theta=0.0, joint="prismatic"),
    ]
    robot = build_robot(dh_model(rows), name="rp", task="position", limits=[[-1, 1], [0, 0.3]])
    assert robot.prismatic.tolist() == [False, True]
    # Offsets from joint 1 to the tip: 0.4 (joint 2 placement) + 0.1 (tip), stroke 0.3.
    assert robot.length_scale == pytest.approx(0.4 + 0.1 + 0.3)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(frame="nope"),
        dict(frame=3),
        dict(joints="joint1"),
        dict(joints=["joint1", "joint1"]),
        dict(limits=[[-1, 1]]),
        dict(limits=[[1, -1], [0, 1]]),
        dict(length_scale=0),
        dict(length_scale=math.inf),
        dict(task="sideways"),
        dict(q_ref=[0.0]),
    ],
)
def test_build_robot_refuses_bad_choices(kwargs):
    with pytest.raises(RobotSpecError):
        build_robot(planar_model([1.0, 1.0]), name="p", **kwargs)


def test_build_robot_refuses_a_model_that_cannot_be_evaluated():
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([np.nan, 0, 0])), "a")
    model.addFrame(
        pin.Frame("ee", j, pin.SE3(np.eye(3), np.array([np.nan, 0, 0])), pin.FrameType.OP_FRAME)
    )
    with pytest.raises(RobotSpecError):
        build_robot(model, name="huge", task="position")
