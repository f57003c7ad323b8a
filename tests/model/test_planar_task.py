"""Planar mechanisms get the in-plane task, and an end-effector frame on the last
joint's axis gets a warning (singscan.model.choices, issue 23 item 7).

Independent truth: a planar 2R with links ℓ1, ℓ2 has det J = ℓ1 ℓ2 sin θ2 for its
in-plane tip position, singular at θ2 = 0 and θ2 = ±π; a frame on joint 2's axis
does not move with θ2, so its position Jacobian has rank 1 everywhere.
"""

from __future__ import annotations

import json
import math

import numpy as np

from singscan.model.loading import load_robot

LINK = """  <link name="{name}"><inertial><mass value="1"/><origin xyz="0 0 0"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
"""


def _urdf(path, tip: bool, axis="0 0 1"):
    text = ['<robot name="arm2">'] + [LINK.format(name=n) for n in ("base", "link1", "link2")]
    text += [
        f'<joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/>'
        f'<origin xyz="0 0 0"/><axis xyz="{axis}"/>'
        f'<limit lower="{-math.pi!r}" upper="{math.pi!r}" effort="1" velocity="1"/></joint>',
        f'<joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>'
        f'<origin xyz="1.0 0 0"/><axis xyz="{axis}"/>'
        f'<limit lower="{-math.pi!r}" upper="{math.pi!r}" effort="1" velocity="1"/></joint>',
    ]
    if tip:
        text += [
            LINK.format(name="tip"),
            '<joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>'
            '<origin xyz="0.8 0 0"/></joint>',
        ]
    path.write_text("\n".join(text + ["</robot>"]) + "\n")
    return path


def test_planar_urdf_without_tip_gets_the_plane_and_a_warning(tmp_path, cli):
    path = _urdf(tmp_path / "arm2.urdf", tip=False)
    robot = load_robot(path)
    assert robot.task == ("x", "y")  # every axis along z: the in-plane position
    for command in (["info"], ["check", "--q", "0.3,0.4"], ["sweep", "--samples", "256"]):
        res = cli(*command[:1], path, *command[1:])
        assert res.returncode == 0, res.stderr
        notes = [line for line in res.stderr.splitlines() if line.startswith("note:")]
        assert any("parallel (to z)" in n and "task x y" in n for n in notes), res.stderr
        assert any("'link2'" in n and "'joint2'" in n and "axis" in n for n in notes)


def test_planar_urdf_with_tip_finds_the_textbook_sets(tmp_path, cli):
    path = _urdf(tmp_path / "arm2tip.urdf", tip=True)
    robot = load_robot(path)
    assert robot.task == ("x", "y") and robot.frame == "tip"
    res = cli("sweep", path, "--samples", "1024", "--json")
    assert res.returncode == 0, res.stderr
    assert not any("lies on the axis" in line for line in res.stderr.splitlines())
    values = sorted(
        abs(f["fixed"][0]["value"])
        for f in json.loads(res.stdout)["families"]
        if f["fixed"] and f["fixed"][0]["joint"] == "joint2"
    )
    assert len(values) == 2
    assert abs(values[0]) < 1e-3 and abs(values[1] - math.pi) < 1e-3
    # Independent check: the in-plane position Jacobian of ℓ1 = 1, ℓ2 = 0.8.
    for t2 in (0.0, math.pi):
        t1 = 0.7
        J = np.array(
            [
                [-math.sin(t1) - 0.8 * math.sin(t1 + t2), -0.8 * math.sin(t1 + t2)],
                [math.cos(t1) + 0.8 * math.cos(t1 + t2), 0.8 * math.cos(t1 + t2)],
            ]
        )
        assert abs(np.linalg.det(J)) < 1e-12


def test_a_frame_off_the_axis_is_named(tmp_path):
    """With a tip frame in the model but link2 chosen, the note names the tip."""
    from singscan.model.choices import robot_notes

    path = _urdf(tmp_path / "arm2tip.urdf", tip=True)
    notes = robot_notes(load_robot(path, frame="link2"))
    assert any("--frame tip" in n for n in notes)


def test_not_planar_keeps_the_full_task(tmp_path):
    path = _urdf(tmp_path / "arm2tip.urdf", tip=True)
    text = path.read_text().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>', 1)
    path.write_text(text)
    assert load_robot(path).task == ("x", "y", "z")  # a "tip" is a point contact: position
