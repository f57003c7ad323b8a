"""kinematics: the Jacobian rows and tasks, frame_jacobian's shape, joint kinds.

The expected Jacobian of a one-link arm is the closed form: the tip at
ℓ(cos θ, sin θ, 0) moves with velocity ℓ(−sin θ, cos θ, 0) and turns about z.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from singscan.model.builders import planar_model
from singscan.model.kinematics import (
    ROW_NAMES,
    TASKS,
    frame_jacobian,
    has_mimic_joints,
    is_continuous,
    is_prismatic,
)


def test_tasks_are_rows_in_row_order():
    assert ROW_NAMES == ("x", "y", "z", "wx", "wy", "wz")
    for rows in TASKS.values():
        assert list(rows) == [r for r in ROW_NAMES if r in rows]
    assert TASKS["planar"] == ("x", "y")


@pytest.mark.parametrize("theta", [0.0, 0.4, -2.0])
def test_frame_jacobian_of_one_joint_is_a_six_by_one_matrix(theta):
    ell = 0.7
    model = planar_model([ell])
    data = model.createData()
    J = frame_jacobian(model, data, np.array([theta]), model.getFrameId("ee"))
    assert J.shape == (6, 1)  # Pinocchio alone hands back a (6,) vector here
    expected = [-ell * math.sin(theta), ell * math.cos(theta), 0, 0, 0, 1]
    np.testing.assert_allclose(J[:, 0], expected, atol=1e-12)
    # The frame placement is updated as a side effect, as documented.
    np.testing.assert_allclose(
        data.oMf[model.getFrameId("ee")].translation,
        [ell * math.cos(theta), ell * math.sin(theta), 0],
        atol=1e-12,
    )


@pytest.mark.parametrize(
    "joint, continuous, prismatic",
    [
        (pin.JointModelRZ(), False, False),
        (pin.JointModelRUBZ(), True, False),
        (pin.JointModelPZ(), False, True),
        (pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, 0.8])), False, True),
        (pin.JointModelFreeFlyer(), False, False),
    ],
)
def test_joint_kinds(joint, continuous, prismatic):
    assert is_continuous(joint) is continuous
    assert is_prismatic(joint) is prismatic


def test_a_plain_chain_has_no_mimic_joints():
    assert not has_mimic_joints(planar_model([1.0, 1.0]))
