"""Nearest singularity found: the 2R in closed form, the UR5 wrist, the Panda's
codimension-2 sets, checked with independent SVDs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from singscan.clearance.distance import clearance, nearest_singularity
from singscan.clearance.radius import radii
from singscan.exceptions import OptionError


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


def test_ur5_wrist_singularity_found(ur5):
    # wrist_2_joint = 0 is singular whatever the other joints are: it is within 0.12 rad.
    q = np.array([0.3, -1.1, 1.4, -0.6, 0.12, 0.4])
    n = nearest_singularity(ur5, q)
    assert n is not None
    assert n.distance <= 0.12 + 1e-9
    assert n.distance >= float(radii(ur5, [q], 1e-6)[0])
    J = pin.computeFrameJacobian(
        ur5.model,
        ur5.model.createData(),
        ur5.to_pinocchio(n.q),
        ur5.frame_id,
        pin.LOCAL_WORLD_ALIGNED,
    )
    s = np.linalg.svd(J, compute_uv=False)
    assert s[-1] < 1e-6 * s[0]
    assert n.family == "wrist_2_joint = 0.000"
    assert n.moves(ur5)[0]["joint"] == "wrist_2_joint"


@pytest.mark.parametrize(
    "q, joint",
    [
        ([0.3, -1.0, 0.003, 0.4, 0.002, 0.2], "wrist_2_joint"),
        ([0.1, -1.2, 0.002, 0.7, 0.004, 0.2], "elbow_joint"),
    ],
)
def test_ur5_label_near_where_elbow_and_wrist_sets_meet(ur5, q, joint):
    # det J = a2·a3·sin q3·sin q5·(shoulder term): near q3 = q5 = 0 the nearest
    # singular set is q3 = 0 or q5 = 0, each a set fixing one joint, never a
    # "surface" (the σ_min gradient there mixes both normals).
    n = nearest_singularity(ur5, np.array(q))
    assert n is not None
    assert n.family == f"{joint} = 0.000"
    j = ur5.joints.index(joint)
    assert abs(math.sin(n.q[j])) < 5e-4  # the other set is ≥ 2e-3 away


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
        panda.model,
        panda.model.createData(),
        panda.to_pinocchio(n.q),
        panda.frame_id,
        pin.LOCAL_WORLD_ALIGNED,
    )
    s = np.linalg.svd(J, compute_uv=False)
    assert s[5] < 1e-6 * s[0]
