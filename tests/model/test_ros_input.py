"""xacro files and robot descriptions on standard input.

The truth: a two-macro xacro arm (an argument, ``$(arg)``, a ``$(find pkg)``
include, a ``package://`` mesh that does not exist) and the same arm written
by hand as plain URDF, here; their analyses must agree exactly.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import SINGSCAN, strict_loads
from singscan.exceptions import MissingExtraError, RobotSpecError
from singscan.model.loading import load_robot
from singscan.model.ros_input import STDIN_LIMIT, find_package, read_stdin

pytest.importorskip("xacro")

PACKAGE_XML = """<?xml version="1.0"?>
<package format="3"><name>arm_pkg</name><version>0.1.0</version>
<description>test</description><maintainer email="a@b.c">a</maintainer>
<license>BSD</license></package>
"""

MACROS = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="segment" params="name length">
    <link name="${name}">
      <visual><geometry>
        <mesh filename="package://arm_meshes/meshes/${name}.stl"/>
      </geometry></visual>
      <inertial><origin xyz="0 0 ${length/2}"/><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    </link>
  </xacro:macro>
  <xacro:macro name="revolute" params="name parent child z axis">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="0 0 ${z}" rpy="0 0 0"/><axis xyz="${axis}"/>
      <limit lower="${-pi}" upper="${pi}" effort="10" velocity="1"/>
    </joint>
  </xacro:macro>
</robot>
"""

ARM_XACRO = """<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="upper" default="0.5"/>
  <xacro:include filename="$(find arm_pkg)/urdf/macros.xacro"/>
  <link name="base"/>
  <xacro:segment name="l1" length="0.3"/>
  <xacro:segment name="l2" length="$(arg upper)"/>
  <xacro:segment name="l3" length="0.4"/>
  <link name="tip"/>
  <xacro:revolute name="j1" parent="base" child="l1" z="0.1" axis="0 0 1"/>
  <xacro:revolute name="j2" parent="l1" child="l2" z="0.3" axis="0 1 0"/>
  <xacro:revolute name="j3" parent="l2" child="l3" z="$(arg upper)" axis="0 1 0"/>
  <joint name="tip_joint" type="fixed">
    <parent link="l3"/><child link="tip"/><origin xyz="0 0 0.4"/>
  </joint>
</robot>
"""


def plain_urdf(upper: float) -> str:
    """The arm as plain URDF, written out by hand (no xacro involved)."""

    def link(name, length):
        return (
            f'<link name="{name}"><inertial><origin xyz="0 0 {length / 2}"/><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
            "</inertial></link>"
        )

    def joint(name, parent, child, z, axis):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="0 0 {z}" rpy="0 0 0"/>'
            f'<axis xyz="{axis}"/><limit lower="-3.141592653589793" '
            'upper="3.141592653589793" effort="10" velocity="1"/></joint>'
        )

    return (
        '<?xml version="1.0"?><robot name="arm"><link name="base"/>'
        + link("l1", 0.3)
        + link("l2", upper)
        + link("l3", 0.4)
        + '<link name="tip"/>'
        + joint("j1", "base", "l1", 0.1, "0 0 1")
        + joint("j2", "l1", "l2", 0.3, "0 1 0")
        + joint("j3", "l2", "l3", upper, "0 1 0")
        + '<joint name="tip_joint" type="fixed"><parent link="l3"/><child link="tip"/>'
        '<origin xyz="0 0 0.4"/></joint></robot>'
    )


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Path:
    """A workspace: the package ``pkgs/arm_pkg``, the xacro arm, its plain twin."""
    root = tmp_path_factory.mktemp("xacro")
    pkg = root / "pkgs" / "arm_pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text(PACKAGE_XML)
    (pkg / "urdf" / "macros.xacro").write_text(MACROS)
    (root / "arm.urdf.xacro").write_text(ARM_XACRO)
    (root / "plain").mkdir()
    (root / "plain" / "arm.urdf").write_text(plain_urdf(0.6))
    return root


def run(*args, cwd: Path, stdin: bytes | None = None, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(SINGSCAN), *map(str, args)],
        input=stdin,
        capture_output=True,
        cwd=str(cwd),
        timeout=120,
        env=env,
    )


#: Fields that differ between two runs of the same input (timings), or name the input.
VARYING = {"source", "elapsed_s", "configs_per_s"}


def without_source(doc):
    if isinstance(doc, dict):
        return {k: without_source(v) for k, v in doc.items() if k not in VARYING}
    if isinstance(doc, list):
        return [without_source(v) for v in doc]
    return doc


XACRO = ["arm.urdf.xacro", "--xacro-arg", "upper:=0.6", "--package-path", "arm_pkg=pkgs/arm_pkg"]


@pytest.mark.parametrize(
    "command",
    [
        ["check", "--q", "0.1", "0.2", "0.3"],
        ["check", "--q", "0.4", "-0.7", "0"],  # elbow straight: singular
        ["sweep", "--grid", "13", "--quiet"],
        ["info"],
    ],
)
def test_xacro_analysis_equals_plain_urdf(ws, command):
    name, rest = command[0], command[1:]
    a = run(name, *XACRO, *rest, "--json", cwd=ws)
    b = run(name, "plain/arm.urdf", *rest, "--json", cwd=ws)
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    da, db = strict_loads(a.stdout), strict_loads(b.stdout)
    assert without_source(da) == without_source(db)
    assert json.dumps(da).count("arm.urdf.xacro") >= 1


def test_xacro_argument_changes_the_arm(ws):
    default = load_robot(ws / "arm.urdf.xacro", package_paths={"arm_pkg": ws / "pkgs/arm_pkg"})
    longer = load_robot(
        ws / "arm.urdf.xacro",
        xacro_args={"upper": "0.6"},
        package_paths={"arm_pkg": ws / "pkgs/arm_pkg"},
    )
    q = [0.0, 0.0, 0.0]
    # Straight up: the tip is at z = 0.1 + 0.3 + upper + 0.4.
    assert default.placement(q).translation[2] == pytest.approx(1.3)
    assert longer.placement(q).translation[2] == pytest.approx(1.4)
    assert default.name == longer.name == "arm"


def test_ros_package_path_and_ament_prefix(ws, monkeypatch, tmp_path):
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(ws / "pkgs"))
    assert find_package("arm_pkg", {}) == ws / "pkgs" / "arm_pkg"
    assert list(load_robot(ws / "arm.urdf.xacro").joints) == ["j1", "j2", "j3"]
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    share = tmp_path / "install" / "share" / "arm_pkg"
    (share / "urdf").mkdir(parents=True)
    (share / "urdf" / "macros.xacro").write_text(MACROS)
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"/nonexistent:{tmp_path / 'install'}")
    assert find_package("arm_pkg", {}) == share
    assert list(load_robot(ws / "arm.urdf.xacro").joints) == ["j1", "j2", "j3"]
    assert find_package("no_such_pkg", {}) is None
    # An explicit path wins over the environment.
    assert find_package("arm_pkg", {"arm_pkg": ws / "pkgs" / "arm_pkg"}) == ws / "pkgs/arm_pkg"


def test_spec_type_xacro(ws):
    (ws / "spec.yaml").write_text(
        "name: arm_spec\ntype: xacro\npath: arm.urdf.xacro\nargs: {upper: 0.6}\n"
        "package_paths: {arm_pkg: pkgs/arm_pkg}\nframe: tip\n"
    )
    r = load_robot(ws / "spec.yaml")
    assert r.name == "arm_spec" and r.frame == "tip"
    assert r.placement([0, 0, 0]).translation[2] == pytest.approx(1.4)
    # The command line's arguments go over the spec's.
    r2 = load_robot(ws / "spec.yaml", xacro_args=["upper:=0.5"])
    assert r2.placement([0, 0, 0]).translation[2] == pytest.approx(1.3)
    (ws / "stray.yaml").write_text("type: planar\nlinks: [1, 1]\nargs: {a: 1}\n")
    with pytest.raises(RobotSpecError, match="args belong to type xacro, not planar"):
        load_robot(ws / "stray.yaml")


def one_error_line(proc) -> str:
    err = proc.stderr.decode()
    lines = err.strip().splitlines()
    assert proc.returncode == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def test_bad_xacro(ws):
    pkg = ws / "pkgs" / "arm_pkg" / "urdf"
    (pkg / "broken.xacro").write_text(MACROS.replace("</xacro:macro>", "</xacro:macr>", 1))
    (ws / "broken.urdf.xacro").write_text(ARM_XACRO.replace("macros.xacro", "broken.xacro"))
    (ws / "noarg.urdf.xacro").write_text(ARM_XACRO.replace('<xacro:arg name="upper"', "<x"))
    (ws / "noparam.urdf.xacro").write_text(ARM_XACRO.replace('name="l3" length="0.4"', 'name="l3"'))
    pp = ["--package-path", "arm_pkg=pkgs/arm_pkg"]
    line = one_error_line(run("check", "noarg.urdf.xacro", *pp, "--q", "0 0 0", cwd=ws))
    assert "noarg.urdf.xacro" in line and "upper" in line
    line = one_error_line(run("check", "noparam.urdf.xacro", *pp, "--q", "0 0 0", cwd=ws))
    assert "noparam.urdf.xacro" in line and "length" in line and "segment" in line
    line = one_error_line(run("check", "broken.urdf.xacro", *pp, "--q", "0 0 0", cwd=ws))
    # The file and line of the malformed macro (the first </xacro:macro> is on line 11).
    assert "broken.xacro" in line and ":11:" in line and "broken.urdf.xacro" in line
    env = {k: v for k, v in __import__("os").environ.items() if "PACKAGE" not in k}
    env.pop("AMENT_PREFIX_PATH", None)
    line = one_error_line(run("check", "arm.urdf.xacro", "--q", "0 0 0", cwd=ws, env=env))
    assert "arm.urdf.xacro" in line and "arm_pkg" in line and "--package-path" in line
    line = one_error_line(run("info", "arm.urdf.xacro", "--package-path", "arm_pkg", cwd=ws))
    assert "--package-path takes NAME=DIR" in line
    line = one_error_line(run("info", "missing.urdf.xacro", cwd=ws))
    assert "missing.urdf.xacro" in line
    line = one_error_line(run("info", "plain/arm.urdf", "--xacro-arg", "upper:=1", cwd=ws))
    assert "--xacro-arg and --package-path are for a xacro robot" in line


def test_without_the_xacro_package(ws, monkeypatch):
    monkeypatch.setitem(sys.modules, "xacro", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'singscan\[ros\]'"):
        load_robot(ws / "arm.urdf.xacro", package_paths={"arm_pkg": ws / "pkgs/arm_pkg"})
    code = (
        "import sys; sys.modules['xacro'] = None; from singscan.cli import main; "
        "main(['info', 'arm.urdf.xacro'])"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, cwd=ws, timeout=60)
    line = one_error_line(proc)
    assert "pip install 'singscan[ros]'" in line


# -- standard input --------------------------------------------------------
MJCF = """<mujoco model="two"><worldbody><body name="a"><joint name="j1" type="hinge"
axis="0 0 1" range="-180 180"/><geom type="capsule" fromto="0 0 0 1 0 0" size="0.05"/>
<body name="b" pos="1 0 0"><joint name="j2" type="hinge" axis="0 0 1" range="-180 180"/>
<geom type="capsule" fromto="0 0 0 1 0 0" size="0.05"/><site name="tip" pos="1 0 0"/>
</body></body></worldbody></mujoco>
"""


def test_stdin_urdf_and_ros2_param_form(ws):
    text = plain_urdf(0.6).encode()
    file_run = run("check", "plain/arm.urdf", "--q", "0.1 0.2 0.3", "--json", cwd=ws)
    expected = without_source(strict_loads(file_run.stdout))
    for data in (text, b"String value is: " + text + b"\n"):
        proc = run("check", "-", "--q", "0.1 0.2 0.3", "--json", cwd=ws, stdin=data)
        assert proc.returncode == 0, proc.stderr
        doc = strict_loads(proc.stdout)
        assert doc["robot"]["source"] == "-"
        got = without_source(doc)
        # The name is the file's stem for a file, "stdin" for standard input.
        got["robot"]["name"] = expected["robot"]["name"]
        assert got == expected


def test_stdin_mjcf(ws):
    proc = run("info", "-", "--json", cwd=ws, stdin=MJCF.encode())
    assert proc.returncode == 0, proc.stderr
    doc = strict_loads(proc.stdout)
    assert [j["name"] for j in doc["joints"]] == ["j1", "j2"]


def test_stdin_robot_of_several_limbs_is_read_once(ws):
    # A robot with two limbs is loaded once per limb: standard input is read once.
    arm = plain_urdf(0.5)
    body = arm[arm.index('<link name="l1"') : arm.index("</robot>")]
    twin = body.replace('name="l', 'name="m').replace('link="l', 'link="m')
    twin = twin.replace('name="j', 'name="k').replace('"tip', '"tip2')
    twin = twin.replace('<parent link="base"/>', '<parent link="base"/>')
    two = arm.replace("</robot>", twin + "</robot>")
    proc = run("info", "-", "--json", cwd=ws, stdin=two.encode())
    assert proc.returncode == 0, proc.stderr.decode()
    assert [lb["robot"]["frame"] for lb in strict_loads(proc.stdout)["limbs"]] == ["tip", "tip2"]


@pytest.mark.parametrize(
    "data, words",
    [
        (b"", "empty"),
        (b"   \n", "empty"),
        (b"String value is: \n", "empty"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary"),
        (b"\xff\xfe<robot/>", "UTF-8"),
        (b"<robot name='x'><link", "not valid XML"),
        (b"<sdf version='1.6'/>", "neither a URDF"),
    ],
)
def test_stdin_bad_input(ws, data, words):
    line = one_error_line(run("check", "-", "--q", "0", cwd=ws, stdin=data))
    assert words in line


def test_stdin_over_the_limit(ws):
    data = b"<robot name='big'>" + b" " * STDIN_LIMIT + b"</robot>"
    line = one_error_line(run("info", "-", cwd=ws, stdin=data))
    assert "more than 16 MiB" in line
    with pytest.raises(RobotSpecError, match="more than"):
        read_stdin(io.BytesIO(b"x" * 2048), limit=1024)
    assert read_stdin(io.BytesIO(b"\xef\xbb\xbf<robot/>"), limit=1024) == "<robot/>"


# -- the xacro features of the real description packages -------------------
# ur_description, franka_description and kortex_description (see docs/guide/ros-and-moveit.md,
# "Validated against") read their kinematics with xacro.load_yaml from a file an argument's
# default finds with $(find), name the robot with $(arg name), pass the mount pose as a
# block, and switch parts with xacro:if / xacro:unless.  A hand-written package with those
# features; the truth is the tip position added up by hand from the YAML numbers.
KIN_YAML = {"small": "kinematics: {d1: 0.2, a2: 0.5}\n", "big": "kinematics: {d1: 0.3, a2: 0.8}\n"}
UR_LIKE_MACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="arm" params="prefix kin_file with_tool *origin">
    <xacro:property name="k" value="${xacro.load_yaml(kin_file)['kinematics']}"/>
    <link name="world"/><link name="${prefix}base"/><link name="${prefix}l1"/>
    <link name="${prefix}l2"/><link name="${prefix}flange"/>
    <joint name="${prefix}mount" type="fixed">
      <parent link="world"/><child link="${prefix}base"/><xacro:insert_block name="origin"/>
    </joint>
    <joint name="${prefix}j1" type="revolute"><parent link="${prefix}base"/>
      <child link="${prefix}l1"/><origin xyz="0 0 ${k['d1']}"/><axis xyz="0 0 1"/>
      <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
    <joint name="${prefix}j2" type="revolute"><parent link="${prefix}l1"/>
      <child link="${prefix}l2"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
      <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
    <joint name="${prefix}j3" type="revolute"><parent link="${prefix}l2"/>
      <child link="${prefix}flange"/><origin xyz="${k['a2']} 0 0"/><axis xyz="0 1 0"/>
      <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
    <xacro:if value="${with_tool}">
      <link name="${prefix}tool0"/>
      <joint name="${prefix}flange-tool0" type="fixed"><parent link="${prefix}flange"/>
        <child link="${prefix}tool0"/><origin xyz="0.1 0 0"/></joint>
    </xacro:if>
    <xacro:unless value="${with_tool}">
      <link name="${prefix}camera_mount"/>
      <joint name="${prefix}camera" type="fixed"><parent link="${prefix}flange"/>
        <child link="${prefix}camera_mount"/><origin xyz="0 0 0"/></joint>
    </xacro:unless>
  </xacro:macro>
</robot>
"""
UR_LIKE = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="$(arg name)">
  <xacro:arg name="name" default="ur_like"/>
  <xacro:arg name="type" default="small"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="with_tool" default="true"/>
  <xacro:arg name="kin" default="$(find ur_like)/config/$(arg type)/kinematics.yaml"/>
  <xacro:include filename="$(find ur_like)/urdf/macro.xacro"/>
  <xacro:arm prefix="$(arg prefix)" kin_file="$(arg kin)" with_tool="$(arg with_tool)">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </xacro:arm>
</robot>
"""


@pytest.fixture(scope="module")
def ur_like(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ur_like")
    pkg = root / "src" / "ur_like"
    (pkg / "urdf").mkdir(parents=True)
    for kind, text in KIN_YAML.items():
        (pkg / "config" / kind).mkdir(parents=True)
        (pkg / "config" / kind / "kinematics.yaml").write_text(text)
    (pkg / "urdf" / "macro.xacro").write_text(UR_LIKE_MACRO)
    (pkg / "urdf" / "ur_like.urdf.xacro").write_text(UR_LIKE)
    return pkg


@pytest.mark.parametrize(
    ("args", "frame", "tip"),
    [
        ({"name": "ur"}, "tool0", (0.5 + 0.1, 0.0, 0.05 + 0.2)),
        ({"type": "big", "name": "left"}, "tool0", (0.8 + 0.1, 0.0, 0.05 + 0.3)),
        ({"type": "big", "with_tool": "false", "name": "ur"}, "flange", (0.8, 0.0, 0.05 + 0.3)),
        ({"prefix": "left_", "name": "ur"}, "left_tool0", (0.6, 0.0, 0.25)),
    ],
)
def test_ur_style_load_yaml_find_insert_block_if_unless(ur_like, args, frame, tip):
    robot = load_robot(
        ur_like / "urdf" / "ur_like.urdf.xacro",
        xacro_args=args,
        package_paths={"ur_like": ur_like},
    )
    prefix = args.get("prefix", "")
    assert list(robot.joints) == [f"{prefix}j1", f"{prefix}j2", f"{prefix}j3"]
    assert robot.frame == frame
    np.testing.assert_allclose(robot.placement(np.zeros(3)).translation, tip, atol=1e-12)
    # j2 = -π/2 points the arm up: the tip rises by the YAML's a2 plus the tool.
    reach = tip[0]
    np.testing.assert_allclose(
        robot.placement(np.array([0.0, -np.pi / 2, 0.0])).translation,
        (0.0, 0.0, tip[2] + reach),
        atol=1e-12,
    )


def test_ur_style_from_the_command_line_and_stdin(ur_like):
    """As a user runs it: --xacro-arg and --package-path, then the expanded text piped in
    the form `ros2 param get` prints; the same result both ways."""
    from singscan.model.ros_input import expand_xacro

    xacro_file = ur_like / "urdf" / "ur_like.urdf.xacro"
    q = ["--q", "0.3", "-0.4", "0.9"]
    pp = ["--package-path", f"ur_like={ur_like}"]
    # As in ur.urdf.xacro, the root's name="$(arg name)" is read before the <xacro:arg> that
    # declares it, so `ros2 run xacro xacro` (and singscan) need name:=... given.
    line = one_error_line(run("check", xacro_file, *pp, *q, cwd=ur_like))
    assert "ur_like.urdf.xacro" in line and "Undefined substitution argument name" in line
    a = run("check", xacro_file, "--xacro-arg", "type:=big", "--xacro-arg", "name:=ur", *pp, *q,
            "--json", cwd=ur_like)  # fmt: skip
    text = expand_xacro(xacro_file, {"type": "big", "name": "ur"}, {"ur_like": ur_like})
    b = run("check", "-", *q, "--json", cwd=ur_like, stdin=f"String value is: {text}\n".encode())
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    da, db = strict_loads(a.stdout), strict_loads(b.stdout)
    assert without_source({**da, "robot": {}}) == without_source({**db, "robot": {}})
    # By hand: the tip in the arm's vertical plane, turned by q1 about z.
    q1, q2, q3 = 0.3, -0.4, 0.9
    r = 0.8 * np.cos(q2) + 0.1 * np.cos(q2 + q3)
    z = 0.05 + 0.3 - 0.8 * np.sin(q2) - 0.1 * np.sin(q2 + q3)
    np.testing.assert_allclose(da["position"], (r * np.cos(q1), r * np.sin(q1), z), atol=1e-12)
