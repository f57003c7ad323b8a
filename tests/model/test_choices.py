"""choices: frame, moving joints, limits, task and length scale, each validated.

Expected values are read off the models built here: a planar chain of known
link lengths (reach = Σ ℓ) and a floating-base model (the free flyer never moves).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from singscan.exceptions import LimbChoiceError, RobotSpecError
from singscan.model.builders import planar_model
from singscan.model.choices import (
    check_limits,
    finite_number,
    frame_and_joints,
    model_limits,
    pick_length_scale,
    resolve_task,
)


@pytest.mark.parametrize(
    "task, rows",
    [
        ("planar", ("x", "y")),
        ("wz,x", ("x", "wz")),
        (["y", "z"], ("y", "z")),
        ("x", ("x",)),
    ],
)
def test_resolve_task_gives_rows_in_row_order(task, rows):
    assert resolve_task(task, "p") == rows


@pytest.mark.parametrize("task", ["sideways", [], ["x", "x"], ["x", "q"], 3])
def test_resolve_task_refuses(task):
    with pytest.raises(RobotSpecError, match="^p: "):
        resolve_task(task, "p")


@pytest.mark.parametrize("value", [True, "a", None, math.nan, 1e13])
def test_finite_number_refuses(value):
    with pytest.raises(RobotSpecError, match="^p: link"):
        finite_number(value, "p: link")


def test_frame_and_joints_default_to_the_tip_and_its_joints():
    model = planar_model([1.0, 0.5, 0.25])
    frame, frame_id, ids = frame_and_joints(model, None, None, "p")
    assert frame == "ee" and model.frames[frame_id].name == "ee"
    assert [model.names[j] for j in ids] == ["joint1", "joint2", "joint3"]
    _, _, ids = frame_and_joints(model, "link2", ["joint2", "joint1"], "p")
    assert [model.names[j] for j in ids] == ["joint2", "joint1"]  # the order of q


@pytest.mark.parametrize(
    "frame, joints, said",
    [
        (3, None, "frame must be a frame name"),
        ("nope", None, "unknown frame 'nope'"),
        (None, "joint1", "joints must be a list"),
        (None, ["joint9"], "unknown joint 'joint9'"),
        (None, ["joint1", "joint1"], "listed twice"),
    ],
)
def test_frame_and_joints_refuse(frame, joints, said):
    with pytest.raises(RobotSpecError, match=f"^p: .*{said}"):
        frame_and_joints(planar_model([1.0, 1.0]), frame, joints, "p")


def test_a_free_flyer_never_moves_and_two_tips_need_a_choice():
    model = pin.Model()
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    for side in ("left", "right"):
        j = model.addJoint(base, pin.JointModelRY(), pin.SE3.Identity(), f"{side}_hip")
        model.appendBodyToJoint(j, pin.Inertia.Identity(), pin.SE3.Identity())
        model.addFrame(
            pin.Frame(
                f"{side}_foot",
                j,
                pin.SE3(np.eye(3), np.array([0, 0, -0.4])),
                pin.FrameType.OP_FRAME,
            )
        )
    with pytest.raises(LimbChoiceError):
        frame_and_joints(model, None, None, "biped")
    _, _, ids = frame_and_joints(model, "left_foot", None, "biped")
    assert [model.names[j] for j in ids] == ["left_hip"]
    with pytest.raises(RobotSpecError, match="degrees of freedom"):
        frame_and_joints(model, "left_foot", ["base"], "biped")


def test_limits_and_length_scale_of_a_planar_chain():
    model = planar_model([1.0, 0.5])
    ids = [model.getJointId("joint1"), model.getJointId("joint2")]
    lim = model_limits(model, ids)
    np.testing.assert_array_equal(lim, [[-math.pi, math.pi]] * 2)
    frame_id = model.getFrameId("ee")
    prismatic = np.array([False, False])
    assert pick_length_scale(model, ids, frame_id, lim, prismatic, None, "p") == pytest.approx(1.5)
    assert pick_length_scale(model, ids, frame_id, lim, prismatic, 2, "p") == 2.0
    with pytest.raises(RobotSpecError, match="length_scale must be positive"):
        pick_length_scale(model, ids, frame_id, lim, prismatic, -1, "p")


@pytest.mark.parametrize(
    "limits", [[[0, 1]], [[1, 0], [0, 1]], [[0, math.inf], [0, 1]], [["a", 1], [0, 1]]]
)
def test_check_limits_refuses(limits):
    with pytest.raises(RobotSpecError, match="^p: "):
        check_limits(limits, 2, "p")
