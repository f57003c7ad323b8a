"""End effectors and limbs: discovery on hand-built trees (whose limbs are known by
construction) and on real example-robot-data models, through the `singscan` CLI.

The expected limbs of the real robots come from their published structure (joint
counts of their legs and arms), stated next to each case, not from singscan."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import singscan.model.limbs as L
from singscan.cli import main
from singscan.exceptions import LimbChoiceError, RobotSpecError
from singscan.model.builders import build_robot
from singscan.model.loading import load_robot
from singscan.report.schema import validate


# ---------------------------------------------------------------------------
# hand-built trees
# ---------------------------------------------------------------------------
def _body(model, joint, name):
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    return model.addFrame(pin.Frame(name, joint, pin.SE3.Identity(), pin.FrameType.BODY))


def _op(model, joint, name, x=0.1):
    placement = pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))
    return model.addFrame(pin.Frame(name, joint, placement, pin.FrameType.OP_FRAME))


def _chain(model, parent, names, axis="Y"):
    j = parent
    for name in names:
        jm = pin.JointModelRY() if axis == "Y" else pin.JointModelRZ()
        j = model.addJoint(j, jm, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])), name)
        _body(model, j, name.replace("joint", "link"))
    return j


def arm_with_camera_last() -> pin.Model:
    m = pin.Model()
    j = _chain(m, 0, ["j1_joint", "j2_joint", "j3_joint"])
    _op(m, j, "tool0")
    _op(m, j, "wrist_camera_link")  # the model's last frame: a sensor
    return m


def torso_two_arms_head() -> pin.Model:
    """A torso joint carrying two 2-joint arms (each ending in a hand with two finger
    joints) and a head pan with a camera: two limbs of torso + 2 arm joints."""
    m = pin.Model()
    torso = _chain(m, 0, ["torso_joint"], axis="Z")
    for side in ("left", "right"):
        wrist = _chain(m, torso, [f"{side}_shoulder_joint", f"{side}_elbow_joint"])
        _op(m, wrist, f"{side}_hand")
        for k in (1, 2):
            _chain(m, wrist, [f"{side}_finger{k}_joint"])
    head = _chain(m, torso, ["head_pan_joint"], axis="Z")
    _op(m, head, "head_camera_link")
    return m


def quadruped() -> pin.Model:
    m = pin.Model()
    base = m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    _body(m, base, "trunk")
    _op(m, base, "imu_link")
    for leg in ("FL", "FR", "HL", "HR"):
        knee = _chain(m, base, [f"{leg}_hip_joint", f"{leg}_thigh_joint", f"{leg}_knee_joint"])
        _op(m, knee, f"{leg}_foot", x=0.0)
    return m


def test_name_tokens_split_separators_camel_case_and_acronyms():
    assert L.name_tokens("LF_FOOT") == ("lf", "foot")
    assert L.name_tokens("TorsoRightIMULink") == ("torso", "right", "imu", "link")
    assert L.name_tokens("wrist_3_link-tool0_fixed_joint")[-3:] == ("tool0", "fixed", "joint")
    assert L.is_excluded("ultraSound_right") and L.is_excluded("rgbd_laser_link")
    assert not L.is_excluded("knee_link")  # "ee" is a word, not a substring
    assert L.preference("knee_link") is None and L.preference("ee_link") is not None


def test_serial_arm_prefers_tool0_over_a_later_sensor_frame():
    m = arm_with_camera_last()
    (limb,) = L.limbs(m)
    assert limb.frame == "tool0" and limb.joints == ("j1_joint", "j2_joint", "j3_joint")
    robot = build_robot(m, name="arm")
    # Three joints about y: a planar mechanism, analysed in the xz plane (issue 23).
    assert robot.frame == "tool0" and robot.task == ("x", "z", "wy")


def test_fingers_belong_to_the_hand_and_a_head_is_not_a_limb():
    m = torso_two_arms_head()
    found = L.limbs(m)
    assert [lb.name for lb in found] == ["left_hand", "right_hand"]
    for lb, side in zip(found, ("left", "right")):
        assert lb.joints == ("torso_joint", f"{side}_shoulder_joint", f"{side}_elbow_joint")
    with pytest.raises(LimbChoiceError) as exc:
        build_robot(m, name="twoarms")
    assert [lb.name for lb in exc.value.limbs] == ["left_hand", "right_hand"]


def test_quadruped_legs_held_base_and_point_contact_task():
    m = quadruped()
    ees = L.end_effectors(m)
    assert [(e.frame, e.chain) for e in ees] == [
        ("FL_foot", 3),
        ("FR_foot", 3),
        ("HL_foot", 3),
        ("HR_foot", 3),
    ]
    leg = build_robot(m, name="quad", frame="HL_foot")
    assert leg.joints == ["HL_hip_joint", "HL_thigh_joint", "HL_knee_joint"]
    # A 3-joint leg ending in a point foot is analysed for the foot's position; its
    # three axes are all along y here: the in-plane (xz) position (issue 23).
    assert leg.task == ("x", "z")


def test_model_without_moving_joints_has_no_limb():
    m = pin.Model()
    base = m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    _body(m, base, "base_link")
    assert L.limbs(m) == []
    with pytest.raises(RobotSpecError, match="no 1-DOF joint"):
        build_robot(m, name="drone")


def test_frame_index_prefers_the_body_frame_of_a_shared_name():
    m = pin.Model()
    j = _chain(m, 0, ["a_joint", "b_joint"])
    m.addFrame(pin.Frame("grip", j, pin.SE3.Identity(), pin.FrameType.FIXED_JOINT))
    body = _body(m, j, "grip")
    assert L.frame_index(m, "grip") == body
    with pytest.raises(KeyError):
        L.frame_index(m, "nope")
    # Unitree's Z1 names a fixed joint and its body "gripperStator": it must still build.
    assert build_robot(m, name="shared", frame="grip").frame_id == body


# ---------------------------------------------------------------------------
# real robots through the CLI
# ---------------------------------------------------------------------------
def run(capsys, *args):
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def json_out(capsys, *args):
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    obj = json.loads(out)
    validate(obj)
    return obj


#: robot → {end-effector frame: number of moving joints}, from each robot's structure.
EXPECTED = {
    # Quadruped: four legs of hip, thigh and calf joints on a floating base held fixed;
    # each ends at its foot (the model's last frame is the trunk's imu_link).
    "a1": {"FL_foot": 3, "FR_foot": 3, "RL_foot": 3, "RR_foot": 3},
    # Humanoid: 6-joint legs to the soles; arms of 2 torso + 7 arm joints to the gripper
    # mount (the gripper's jaw joint moves the fingers, not the arm); the head carries
    # the rgbd camera and is no limb.
    "talos": {
        "left_sole_link": 6,
        "right_sole_link": 6,
        "gripper_left_base_link": 9,
        "gripper_right_base_link": 9,
    },
    # Dual arm: PR2's torso lift plus a 7-joint arm on each side, to the gripper tool
    # frames; head and tilting laser are sensor mounts.
    "pr2": {"l_gripper_tool_frame": 8, "r_gripper_tool_frame": 8},
    # Mobile manipulator: TIAGo's torso lift plus its 7-joint arm to the tool link; the
    # wheels and the head (xtion camera) are no limbs, the hand's fingers follow the tool.
    "tiago": {"arm_tool_link": 8},
    # 7-DOF arm: xArm7's seven joints to its end-effector link.
    "xarm7": {"link_eef": 7},
}


#: robot → {arm frame: torso joints it shares with another limb, held by default}.
HELD_TORSO = {
    "talos": {"gripper_left_base_link": 2, "gripper_right_base_link": 2},
    "pr2": {"l_gripper_tool_frame": 1, "r_gripper_tool_frame": 1},
}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_info_and_sweep_analyse_the_expected_limbs(capsys, name):
    expected = EXPECTED[name]
    info = json_out(capsys, "info", name)
    swept = json_out(capsys, "sweep", name, "--samples", "128", "--quiet")
    if len(expected) == 1:
        # A single-limb robot keeps the single-robot outputs.
        assert info["schema"] == "singscan.info/1" and swept["schema"] == "singscan.sweep/1"
        infos, sweeps = [info], [swept]
    else:
        assert info["schema"] == "singscan.info-limbs/1"
        assert swept["schema"] == "singscan.sweep-limbs/1" and not swept["partial"]
        infos, sweeps = info["limbs"], swept["limbs"]
        assert [e["limb"] for e in sweeps] == list(expected)
    # Arms that share a torso with another arm are swept from the branch point, the
    # torso held (issue 23): TALOS's 2 torso joints, PR2's torso lift.
    moved = {f: n - HELD_TORSO.get(name, {}).get(f, 0) for f, n in expected.items()}
    got = {e["robot"]["frame"]: e["robot"]["nq"] for e in infos}
    assert got == moved
    assert {e["robot"]["frame"]: e["robot"]["nq"] for e in sweeps} == moved
    assert {e["frame"]: e["chain"] for e in infos[0]["end_effectors"]} == expected
    for e in sweeps:
        rows = len(e["robot"]["task"])
        # Generic rank of a chain is at most its joints and its task rows.
        assert 1 <= e["summary"]["generic_rank"] <= min(e["robot"]["nq"], rows)


def test_check_and_path_need_one_limb(capsys, tmp_path):
    code, out, err = run(capsys, "check", "a1", "--q", "0", "0.5", "-1.2")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "--limb" in err
    assert all(f in err for f in EXPECTED["a1"])
    traj = tmp_path / "t.csv"
    traj.write_text("0,0.5,-1.2\n0,0.6,-1.3\n")
    code, _, err = run(capsys, "path", "a1", traj)
    assert code == 2 and "--limb" in err and err.count("\n") == 1
    code, _, err = run(capsys, "check", "a1", "--limb", "imu_link", "--q", "0", "0", "0")
    assert code == 2 and "no limb named" in err and "--limb takes one of" in err


def test_straight_knee_is_singular_for_the_foot_position(capsys):
    # With thigh and shank aligned (knee joint at 0) the foot cannot move along the
    # leg: the position Jacobian of a 3-joint leg loses rank there, and only there.
    straight = json_out(capsys, "check", "solo12", "--limb", "FL_FOOT", "--q", "0.2", "0.7", "0")
    bent = json_out(capsys, "check", "solo12", "--limb", "FL_FOOT", "--q", "0.2", "0.7", "1.2")
    assert straight["robot"]["task"] == ["x", "y", "z"]
    assert straight["rank"] == 2 and bent["rank"] == 3


def test_limb_and_frame_pick_the_same_chain():
    by_limb = load_robot("talos", limb="left_sole_link")
    by_frame = load_robot("talos", frame="left_sole_link")
    assert by_limb.joints == by_frame.joints == [f"leg_left_{k}_joint" for k in range(1, 7)]
    with pytest.raises(RobotSpecError, match="not 'right_sole_link'"):
        load_robot("talos", limb="left_sole_link", frame="right_sole_link")


@pytest.mark.skipif(pin.WITH_SDFORMAT, reason="this Pinocchio build reads SDF")
def test_sdf_model_without_sdf_support_says_so(capsys):
    code, out, err = run(capsys, "info", "cassie")
    assert code == 2 and err.count("\n") == 1
    assert "no SDF support" in err and "3.0.0" not in err


def test_point_contacts_on_few_joints_default_to_the_position_task():
    assert L.default_task("FL_FOOT", 3) == "position"
    assert L.default_task("finger_tip_link", 3) == "position"
    # Six joints place a foot's sole in full; an arm's tool is never a point contact.
    assert L.default_task("left_foot", 6) == "full"
    assert L.default_task("tool0", 3) == "full"
