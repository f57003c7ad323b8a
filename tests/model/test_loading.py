"""Loading robots from specs, files and names (singscan.model.loading).

Expected values come from central finite differences of the forward
kinematics, the limits written in the specs and hand-counted joint lists.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import singscan
from conftest import (
    ROBOTS,
    fd_jacobian,
    planar_2r_fk,
    task_rows,
    write_planar_spec,
)
from singscan.exceptions import RobotSpecError, SingscanError
from singscan.model.loading import available_robots, builtin_specs, load_robot


def _fd_tol(J: np.ndarray) -> float:
    # Central differences with h = 1e-6: truncation ~1e-12, round-off ~1e-10 relative.
    return 1e-7 * (1.0 + float(np.abs(J).max()))


def assert_jacobian_matches_fd(robot, q):
    J = robot.jacobian(q, scaled=False)
    assert J.shape == (len(robot.task), robot.n)
    J_fd = fd_jacobian(robot, q)[task_rows(robot)]
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=_fd_tol(J_fd))
    # The scaled one is d(x/L)/d(q̃) with q̃ = q for revolute and q/L for prismatic
    # joints: linear rows divided by L, prismatic columns multiplied by L.
    L = robot.length_scale
    rows = np.array([1.0 / L if r in ("x", "y", "z") else 1.0 for r in robot.task])
    cols = np.array([L if p else 1.0 for p in robot.prismatic])
    np.testing.assert_allclose(
        robot.jacobian(q),
        J_fd * rows[:, None] * cols[None, :],
        rtol=0,
        atol=_fd_tol(J_fd) * max(1.0, L),
    )


def test_builtin_2r_is_the_default_robot():
    robot = load_robot()
    assert robot.n == 2 and robot.task == ("x", "y")
    assert robot.length_scale == pytest.approx(2.0)
    q = np.array([0.4, -1.1])
    np.testing.assert_allclose(
        robot.placement(q).translation[:2], planar_2r_fk(q, 1, 1), atol=1e-12
    )


def test_puma_limits_from_spec(puma):
    np.testing.assert_allclose(
        np.degrees(puma.limits),
        [[-160, 160], [-45, 225], [-225, 45], [-110, 170], [-100, 100], [-266, 266]],
        atol=1e-9,
    )


# ---------------------------------------------------------------------------
# Every loader: Jacobian == finite differences of the forward kinematics
# ---------------------------------------------------------------------------
TMP_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l4"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l5"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.1 0.05 0.4" rpy="0.2 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l2"/><child link="l3"/><origin xyz="0.35 0 0" rpy="0 0.3 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.25" effort="1" velocity="1"/>
  </joint>
  <joint name="fixed1" type="fixed">
    <parent link="l3"/><child link="l4"/><origin xyz="0.05 0 0.02" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="l4"/><child link="l5"/><origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="0.6 0 0.8"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="l5"/><child link="tool"/><origin xyz="0.12 -0.03 0.07" rpy="0.4 -0.2 0.9"/>
  </joint>
</robot>
"""

TMP_MJCF = """<mujoco model="tiny">
  <compiler angle="radian"/>
  <worldbody>
    <body name="b1" pos="0 0 0.1">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <joint name="h1" type="hinge" axis="0 0 1" range="-3 3"/>
      <body name="b2" pos="0.3 0 0" euler="0.3 0 0">
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <joint name="h2" type="hinge" axis="0 1 0" range="-2 2"/>
        <body name="b3" pos="0.25 0 0.05">
          <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
          <joint name="s3" type="slide" axis="1 0 0" range="0 0.2"/>
          <body name="b4" pos="0.1 0.02 0" euler="0 0.4 0">
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <joint name="h4" type="hinge" axis="1 1 0" range="-2 2"/>
            <body name="tip" pos="0.08 0 0.03">
              <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _configs(robot, count, seed):
    """Random configurations strictly inside the limits (FD steps stay within)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    margin = 0.05 * (hi - lo)
    return lo + margin + (hi - lo - 2 * margin) * rng.random((count, robot.n))


@pytest.mark.parametrize(
    "name", ["planar_2r.yaml", "planar_2r_unequal.yaml", "planar_3r.yaml", "puma560_dh.yaml"]
)
def test_yaml_spec_jacobian_matches_finite_differences(name):
    robot = load_robot(ROBOTS / name)
    for q in _configs(robot, 5, 7):
        assert_jacobian_matches_fd(robot, q)


def test_planar_yaml_full_task_jacobian_matches_finite_differences(tmp_path):
    path = write_planar_spec(tmp_path, [0.9, 0.6, 0.4], name="p3full", task="full")
    robot = load_robot(path)
    assert robot.task == ("x", "y", "z", "wx", "wy", "wz")
    for q in _configs(robot, 5, 8):
        assert_jacobian_matches_fd(robot, q)


def test_urdf_file_jacobian_matches_finite_differences(tmp_path):
    path = tmp_path / "tiny.urdf"
    path.write_text(TMP_URDF)
    robot = load_robot(path)
    assert robot.joints == ["j1", "j2", "j3", "j4"]
    assert list(robot.prismatic) == [False, False, True, False]
    assert list(robot.continuous) == [False, False, False, True]
    np.testing.assert_allclose(robot.limits[:3], [[-2.5, 2.5], [-2, 2], [0, 0.25]])
    for q in _configs(robot, 6, 9):
        assert_jacobian_matches_fd(robot, q)
    # A continuous joint is one angle: q and q + 2 pi give the same pose.
    q = _configs(robot, 1, 10)[0]
    q2 = q.copy()
    q2[3] += 2 * math.pi
    np.testing.assert_allclose(
        robot.placement(q).homogeneous, robot.placement(q2).homogeneous, atol=1e-12
    )


def test_urdf_file_frame_and_task_options(tmp_path):
    path = tmp_path / "tiny.urdf"
    path.write_text(TMP_URDF)
    robot = load_robot(path, frame="l3", task="position")
    assert robot.frame == "l3" and robot.joints == ["j1", "j2", "j3"]
    assert robot.task == ("x", "y", "z")
    for q in _configs(robot, 4, 11):
        assert_jacobian_matches_fd(robot, q)


def test_mjcf_file_jacobian_matches_finite_differences(tmp_path):
    path = tmp_path / "tiny.xml"
    path.write_text(TMP_MJCF)
    robot = load_robot(path, frame="tip")
    assert robot.joints == ["h1", "h2", "s3", "h4"]
    assert list(robot.prismatic) == [False, False, True, False]
    np.testing.assert_allclose(robot.limits, [[-3, 3], [-2, 2], [0, 0.2], [-2, 2]])
    for q in _configs(robot, 6, 12):
        assert_jacobian_matches_fd(robot, q)


def test_ur5_urdf_file_jacobian_matches_finite_differences(ur5_urdf_path):
    robot = load_robot(ur5_urdf_path, frame="tool0")
    assert robot.n == 6
    for q in _configs(robot, 5, 13):
        assert_jacobian_matches_fd(robot, q)


def _erd_spec(directory, robot, frame=None):
    path = directory / f"erd_{robot}.yaml"
    path.write_text(
        f"type: example-robot-data\nrobot: {robot}\n" + (f"frame: {frame}\n" if frame else "")
    )
    return path


def test_example_robot_data_ur5_through_a_spec(tmp_path):
    robot = load_robot(_erd_spec(tmp_path, "ur5", "tool0"))
    assert robot.joints == [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ]
    for q in _configs(robot, 4, 14):
        assert_jacobian_matches_fd(robot, q)


def test_example_robot_data_bare_name():
    # "ur5" and "panda" are shadowed by the built-in specs of the same name;
    # "ur5_limited" goes straight to example-robot-data.
    robot = load_robot("ur5_limited", frame="tool0")
    assert robot.n == 6 and robot.source == "ur5_limited"
    for q in _configs(robot, 3, 18):
        assert_jacobian_matches_fd(robot, q)


def test_ur5_spec(ur5):
    assert ur5.frame == "tool0" and ur5.n == 6
    np.testing.assert_allclose(ur5.limits, [[-math.pi, math.pi]] * 6)
    for q in _configs(ur5, 4, 15):
        assert_jacobian_matches_fd(ur5, q)


def test_builtin_names_load_the_shipped_specs():
    ur5 = load_robot("ur5")
    assert ur5.frame == "tool0"
    np.testing.assert_allclose(ur5.limits, [[-math.pi, math.pi]] * 6)
    panda = load_robot("panda")
    assert panda.frame == "panda_hand" and panda.n == 7


def test_example_robot_data_panda_hand_has_seven_joints(panda):
    assert panda.frame == "panda_hand"
    assert panda.joints == [f"panda_joint{k}" for k in range(1, 8)]
    for q in _configs(panda, 4, 16):
        assert_jacobian_matches_fd(panda, q)


def test_example_robot_data_panda_through_a_spec(tmp_path):
    robot = load_robot(_erd_spec(tmp_path, "panda", "panda_hand"))
    assert robot.joints == [f"panda_joint{k}" for k in range(1, 8)]
    q = _configs(robot, 1, 17)[0]
    assert_jacobian_matches_fd(robot, q)


def test_joints_option_selects_and_orders_moving_joints(tmp_path, ur5):
    robot = load_robot(
        _erd_spec(tmp_path, "ur5", "tool0"),
        joints=["elbow_joint", "shoulder_lift_joint"],
        task="position",
    )
    assert robot.joints == ["elbow_joint", "shoulder_lift_joint"]
    q = np.array([0.7, -1.1])
    J = robot.jacobian(q, scaled=False)
    # Columns are the derivatives w.r.t. the listed joints, others at the reference 0.
    full = np.zeros(6)
    full[2], full[1] = q
    J_ur5 = fd_jacobian(ur5, full)[:3]
    np.testing.assert_allclose(J, J_ur5[:, [2, 1]], atol=1e-7)


def test_joints_option_on_a_spec_with_limits(ur5):
    """`--joints` on the shipped UR5 spec (which lists limits for its 6 default joints)
    must still load: the user picked a subset of joints, not new limits."""
    robot = load_robot(ROBOTS / "ur5.yaml", joints=["shoulder_lift_joint", "elbow_joint"])
    assert robot.joints == ["shoulder_lift_joint", "elbow_joint"]
    q = np.array([-1.1, 0.7])
    full = np.zeros(6)
    full[1:3] = q
    np.testing.assert_allclose(
        robot.jacobian(q, scaled=False), fd_jacobian(ur5, full)[:, 1:3], atol=1e-7
    )


# ---------------------------------------------------------------------------
# Bad input is refused with a SingscanError (the CLI maps it to exit 2)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "type: planar\nlinks: [1.0, -0.5]\n",
        "type: planar\nlinks: [1.0, 0.0]\n",
        "type: planar\nlinks: []\n",
        "type: planar\n",
        "type: planar\nlinks: [1.0, abc]\n",
        "type: planar\nlinks: [1.0, .nan]\n",
        "type: planar\nlinks: [1, 1]\ncolour: red\n",
        "type: spaceship\nlinks: [1, 1]\n",
        "links: [1, 1]\n",
        "type: planar\nlinks: [1, 1\n",
        "- just\n- a list\n",
        "type: planar\nlinks: [1, 1]\ntask: nonsense\n",
        "type: planar\nlinks: [1, 1]\nlength_scale: 0\n",
        "type: planar\nlinks: [1, 1]\nlimits: [[1, -1], [0, 1]]\n",
        "type: planar\nlinks: [1, 1]\nlimits: [[-1, 1]]\n",
        "type: dh\ndh: [{a: 1, alpha: 0, d: 0, theta: 0, bogus: 1}]\n",
        "type: dh\ndh: [{a: 1, joint: spherical}]\n",
        "type: example-robot-data\nrobot: no_such_robot_xyz\n",
        "type: urdf\npath: does_not_exist.urdf\n",
    ],
)
def test_bad_specs_raise_singscan_error(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(RobotSpecError):
        load_robot(path)


def test_bad_sources_raise_singscan_error(tmp_path):
    with pytest.raises(RobotSpecError):
        load_robot(tmp_path / "missing.yaml")
    (tmp_path / "dir.yaml").mkdir()
    with pytest.raises(RobotSpecError):
        load_robot(tmp_path / "dir.yaml")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(RobotSpecError):
        load_robot(bad)
    with pytest.raises(RobotSpecError):
        load_robot("no_such_robot_xyz")
    with pytest.raises(RobotSpecError):
        load_robot(ROBOTS / "planar_2r.yaml", frame="no_such_frame")
    with pytest.raises(RobotSpecError):
        load_robot(ROBOTS / "planar_2r.yaml", joints=["no_such_joint"])
    with pytest.raises(SingscanError):
        load_robot(ROBOTS / "planar_2r.yaml", joints=["joint1", "joint1"])


def test_available_robots_lists_the_shipped_specs_and_example_robot_data():
    builtin, erd = available_robots()
    shipped = Path(singscan.__file__).parent / "robots"
    assert sorted(builtin) == sorted(p.stem for p in shipped.glob("*.yaml"))
    assert set(builtin) == set(builtin_specs())
    for name, desc in builtin.items():
        first = (shipped / f"{name}.yaml").read_text().splitlines()[0]
        assert first.startswith("#") and desc and desc in first
    assert "ur5" in erd and "panda" in erd and erd == sorted(erd)


def test_spec_limits_follow_their_joints_by_name(tmp_path):
    path = write_planar_spec(tmp_path, [1.0, 1.0, 1.0], name="p3lim")
    path.write_text(path.read_text() + "limits: [[-1, 1], [-2, 2], [-3, 3]]\n")
    robot = load_robot(path, joints=["joint3", "joint1"])
    np.testing.assert_array_equal(robot.limits, [[-3, 3], [-1, 1]])
    assert not robot.limits.flags.writeable
    # Joints not listed in the spec keep their model limits.
    path.write_text(
        path.read_text().replace(
            "limits: [[-1, 1], [-2, 2], [-3, 3]]",
            "joints: [joint1, joint2]\nlimits: [[-1, 1], [-2, 2]]",
        )
    )
    robot = load_robot(path, joints=["joint3", "joint2"])
    np.testing.assert_array_equal(robot.limits, [[-math.pi, math.pi], [-2, 2]])


def test_a_missing_spec_named_like_a_built_in_one_says_its_name(tmp_path, monkeypatch):
    # The README's robots/ur5.yaml exists only in a checkout; elsewhere `ur5` is the name.
    monkeypatch.chdir(tmp_path)
    with pytest.raises(RobotSpecError, match=r"not found: robots/ur5.yaml \(.*name: ur5\)"):
        load_robot("robots/ur5.yaml")
    with pytest.raises(RobotSpecError, match=r"^robot spec not found: mine.yaml$"):
        load_robot("mine.yaml")


@pytest.mark.parametrize("name", ["ur5", "panda", "solo12", "talos", "ur3_gripper", "baxter"])
def test_example_robot_data_model_without_geometry_is_the_loaders_model(name):
    """singscan builds an example-robot-data model without its meshes (a fixed-base
    arm, free-flyer legged robots, SRDF rotor parameters, two-arm trees): the model
    must equal, by Pinocchio's own comparison (names, placements, limits, inertias,
    frames, rotor parameters), the one ``example_robot_data.load`` builds."""
    erd = pytest.importorskip("example_robot_data")
    from example_robot_data.robots_loader import ROBOTS

    from singscan.model.loading import _kinematic_model

    model = _kinematic_model(ROBOTS[name])
    assert model is not None
    assert model == erd.load(name).model


def test_a_loader_with_its_own_construction_goes_through_example_robot_data():
    """``human``'s loader builds its model its own way: no shortcut is taken for it."""
    pytest.importorskip("example_robot_data")
    from example_robot_data.robots_loader import ROBOTS

    from singscan.model.loading import _kinematic_model

    assert _kinematic_model(ROBOTS["human"]) is None


def test_a_spec_parse_is_kept_and_a_bad_one_is_not(tmp_path, monkeypatch):
    """A YAML spec's parse comes from the on-disk cache on a later read (equal to
    PyYAML's, without importing it); a text that fails to parse fails every time."""
    import os
    import subprocess
    import sys

    import yaml

    from singscan.exceptions import RobotSpecError
    from singscan.model.loading import _read_spec

    monkeypatch.setenv("SINGSCAN_CACHE_DIR", str(tmp_path / "cache"))
    spec = tmp_path / "arm.yaml"
    spec.write_text("type: planar\nlinks: [1.0, 0.5]\nname: two links\n")
    first = _read_spec(spec)
    assert first == yaml.safe_load(spec.read_text())
    code = (
        "import sys; from pathlib import Path; from singscan.model.loading import _read_spec; "
        f"s = _read_spec(Path({str(spec)!r})); print(s['links'], 'yaml' in sys.modules)"
    )
    env = {**os.environ, "SINGSCAN_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert done.stdout.split() == ["[1.0,", "0.5]", "False"], done.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("type: planar\nlinks: [1.0, 0.5\n")
    for _ in range(2):
        with pytest.raises(RobotSpecError, match="malformed YAML"):
            _read_spec(bad)
