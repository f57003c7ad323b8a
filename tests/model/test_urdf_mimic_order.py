"""URDF mimic joints whose names sort before their leader's (Robotiq 2F-85 style).

Pinocchio adds joints depth first in the alphabetical order of their names, and
a mimic joint can only follow a joint already added: a gripper whose
``..._inner_knuckle_joint`` follows its sibling ``..._knuckle_joint`` failed to
load ("The parent joint of the mimic joint is not in the kinematic tree").

The truth: the hand-written arm below, its frames placed by numpy rotations
written here (nothing from singscan or Pinocchio), and the leader's range
narrowed by hand from the followers' limits.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conftest import run_cli, strict_loads
from singscan.model.model_files import load_urdf
from singscan.model.urdf_order import mimic_order


def _joint(name, kind, parent, child, xyz, extra=""):
    axis = '<axis xyz="0 1 0"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/>{axis}{extra}</joint>'
    )


LIMIT = '<limit lower="{}" upper="{}" effort="1" velocity="1"/>'
LINKS = "base l1 fa fa_tip fb m tf tf_tip".split()
# a_follow sorts before its sibling leader b_lead; tip_follow sits under aa_mount, a sibling
# subtree of b_lead that sorts first too (a cousin of its leader).
URDF = (
    '<robot name="grip">'
    + "".join(f'<link name="{n}"/>' for n in LINKS)
    + _joint(
        "arm",
        "revolute",
        "base",
        "l1",
        "0 0 0.1",
        LIMIT.format(-3, 3),
    ).replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>')
    + _joint(
        "a_follow",
        "revolute",
        "l1",
        "fa",
        "0.1 0 0",
        LIMIT.format(-1.5, 1.5) + '<mimic joint="b_lead" multiplier="-2" offset="0.1"/>',
    )
    + _joint("fa_fixed", "fixed", "fa", "fa_tip", "0 0 0.2")
    + _joint("b_lead", "revolute", "l1", "fb", "0 0.1 0", LIMIT.format(-1, 1))
    + _joint("aa_mount", "fixed", "l1", "m", "-0.1 0 0")
    + _joint(
        "tip_follow",
        "revolute",
        "m",
        "tf",
        "0 0 0.05",
        LIMIT.format(-3, 3) + '<mimic joint="b_lead" multiplier="0.5"/>',
    )
    + _joint("tf_fixed", "fixed", "tf", "tf_tip", "0 0 0.2")
    + "</robot>"
)


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _truth(q_arm, q_lead):
    """World positions of the two follower tips, by hand."""
    up = np.array([0, 0, 0.2])
    qa, qt = -2 * q_lead + 0.1, 0.5 * q_lead
    fa = _rz(q_arm) @ (np.array([0.1, 0, 0.1]) + _ry(qa) @ up)
    tf = _rz(q_arm) @ (np.array([-0.1, 0, 0.15]) + _ry(qt) @ up)
    return fa, tf


@pytest.fixture
def grip(tmp_path) -> Path:
    path = tmp_path / "grip.urdf"
    path.write_text(URDF)
    return path


def test_the_fixture_needs_the_reorder():
    root = ET.fromstring(URDF)
    renamed = mimic_order(root, {"a_follow": "b_lead", "tip_follow": "b_lead"})
    assert renamed is not None
    order = sorted(renamed, key=renamed.__getitem__)
    assert order.index("b_lead") < order.index("a_follow")
    assert order.index("b_lead") < order.index("tip_follow")
    # Alphabetical where nothing forces otherwise: the arm first.
    assert order[0] == "arm"


def test_a_file_in_order_is_left_alone():
    swapped = URDF.replace('"a_follow"', '"z_follow"').replace('"aa_mount"', '"z_mount"')
    swapped = swapped.replace('"tip_follow"', '"z_tip"')
    assert mimic_order(ET.fromstring(swapped), {"z_follow": "b_lead", "z_tip": "b_lead"}) is None


def test_loads_with_names_and_kinematics(grip):
    import pinocchio as pin

    model = load_urdf(grip)
    assert set(model.names) == {"universe", "arm", "a_follow", "b_lead", "tip_follow"}
    for frame in ("fa_fixed", "aa_mount", "tf_fixed", "fa_tip", "tf_tip", "a_follow"):
        assert model.existFrame(frame), frame
    assert model.nq == 2  # arm and b_lead; the followers have no coordinate
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_arm, q_lead = rng.uniform(-0.7, 0.8, 2)
        q = np.zeros(model.nq)
        q[model.joints[model.getJointId("arm")].idx_q] = q_arm
        q[model.joints[model.getJointId("b_lead")].idx_q] = q_lead
        pin.framesForwardKinematics(model, data, q)
        fa, tf = _truth(q_arm, q_lead)
        np.testing.assert_allclose(data.oMf[model.getFrameId("fa_tip")].translation, fa, atol=1e-12)
        np.testing.assert_allclose(data.oMf[model.getFrameId("tf_tip")].translation, tf, atol=1e-12)
    # a_follow = -2 b_lead + 0.1 within [-1.5, 1.5]  ⇔  b_lead within [-0.7, 0.8].
    i = model.joints[model.getJointId("b_lead")].idx_q
    assert model.lowerPositionLimit[i] == pytest.approx(-0.7)
    assert model.upperPositionLimit[i] == pytest.approx(0.8)


def test_cli_check_at_a_follower_tip(grip):
    # fa_tip is moved by b_lead only through its follower a_follow: b_lead is one of its joints.
    out = run_cli("check", grip, "--frame", "fa_tip", "--task", "position", "--q", "0.3", "0.2",
                  "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    result = strict_loads(out.stdout)
    assert result["robot"]["joints"] == ["arm", "b_lead"]
    np.testing.assert_allclose(result["position"], _truth(0.3, 0.2)[0], atol=1e-12)
    # The position Jacobian by central differences of the hand-written placement.
    h = 1e-6
    columns = [
        (_truth(0.3 + h, 0.2)[0] - _truth(0.3 - h, 0.2)[0]) / (2 * h),
        (_truth(0.3, 0.2 + h)[0] - _truth(0.3, 0.2 - h)[0]) / (2 * h),
    ]
    sigma = np.linalg.svd(np.array(columns).T / result["robot"]["length_scale"], compute_uv=False)
    np.testing.assert_allclose(result["singular_values"], sigma, rtol=1e-7)
