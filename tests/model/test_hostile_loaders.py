"""Hostile robot inputs, table-driven, through the CLI's entry point in-process.

Bad files give one ``error:`` line on stderr and exit 2 (never a traceback,
never the C++ parsers' diagnostics); one-joint robots work in every command.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from singscan.cli import main
from singscan.model.loading import load_robot
from singscan.report.schema import load_schema

LIMIT = 'effort="1" velocity="1"'


def urdf(*joints: str, links: int = 2) -> str:
    names = "".join(f'<link name="l{k}"/>' for k in range(links))
    return f'<robot name="r">{names}{"".join(joints)}</robot>'


def joint(name, parent, child, extra="", kind="revolute", xyz="1 0 0"):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/>{extra}</joint>'
    )


def limited(lower, upper, axis="0 0 1"):
    return f'<axis xyz="{axis}"/><limit lower="{lower}" upper="{upper}" {LIMIT}/>'


GOOD_LIMIT = limited(-1, 1)

#: (case, {file name: contents (str or bytes) or a symlink target "->name"},
#:  argv, text the one error line must contain)
BAD = [
    ("non-UTF-8 spec", {"b.yaml": b"\xff\xfe\x00\x01binary"}, ["check", "b.yaml", "--q", "0", "0"],
     "not UTF-8"),
    ("inverted URDF limits",
     {"r.urdf": urdf(joint("j", "l0", "l1", limited(1, -1)))},
     ["info", "r.urdf"], "lower 1 > upper -1"),
    ("zero URDF axis",
     {"r.urdf": urdf(joint("j", "l0", "l1", limited(-1, 1, "0 0 0")))},
     ["info", "r.urdf"], "zero axis"),
    ("non-numeric URDF axis",
     {"r.urdf": urdf(joint("j", "l0", "l1", limited(-1, 1, "0 nan 1")))},
     ["info", "r.urdf"], "axis xyz must be 3 finite numbers"),
    ("two URDF roots", {"r.urdf": urdf(joint("j", "l0", "l1", GOOD_LIMIT), links=3)},
     ["info", "r.urdf"], "Two root links found"),
    ("URDF revolute without limit",
     {"r.urdf": urdf(joint("j", "l0", "l1", '<axis xyz="0 0 1"/>'))},
     ["info", "r.urdf"], "does not specify limits"),
    ("URDF loop",
     {"r.urdf": urdf(joint("j", "l0", "l1", GOOD_LIMIT), joint("k", "l1", "l0", GOOD_LIMIT))},
     ["info", "r.urdf"], "Pinocchio could not build a model"),
    ("URDF mimic of no joint",
     {"r.urdf": urdf(joint("j", "l0", "l1", GOOD_LIMIT + '<mimic joint="nope"/>'))},
     ["info", "r.urdf"], "mimics 'nope', which is not a joint"),
    ("non-robot XML as URDF", {"r.urdf": "<foo/>"}, ["info", "r.urdf"], "not a URDF file"),
    ("URDF named .xml", {"r.xml": urdf(joint("j", "l0", "l1", GOOD_LIMIT))}, ["info", "r.xml"],
     "not an MJCF (MuJoCo) file: root element <robot>"),
    ("non-MuJoCo XML", {"r.xml": "<scene><thing/></scene>"}, ["info", "r.xml"],
     "root element <scene>, not <mujoco>"),
    ("missing MJCF include",
     {"r.xml": '<mujoco><include file="gone.xml"/><worldbody/></mujoco>'}, ["info", "r.xml"],
     "included file not found"),
    ("nonlinear MJCF joint equality",
     {"r.xml": '<mujoco><worldbody><body><joint name="a"/><geom size="0.1"/><body pos="1 0 0">'
               '<joint name="b"/><geom size="0.1"/></body></body></worldbody><equality>'
               '<joint joint1="b" joint2="a" polycoef="0 1 0.5 0 0"/></equality></mujoco>'},
     ["info", "r.xml"], "joint equality 'b' = f('a') is not supported"),
    ("symlink loop URDF", {"a.urdf": "->b.urdf", "b.urdf": "->a.urdf"}, ["info", "a.urdf"],
     "symbolic link loop"),
    ("symlink loop spec", {"a.yaml": "->b.yaml", "b.yaml": "->a.yaml"}, ["info", "a.yaml"],
     "symbolic link loop"),
    ("directory URDF", {"d.urdf/x": ""}, ["info", "d.urdf"], "is a directory"),
    *[
        (f"length scale {scale}", {}, ["check", "ur5", "--q", *"0.1 0.2 0.3 0.4 0.5 0.6".split(),
                                       "--length-scale", scale, "--json"],
         "too far from the arm's size")
        for scale in ("1e7", "1e-7", "1e-300")
    ],
    ("length scale in a spec",
     {"s.yaml": "type: planar\nlinks: [1, 1]\ntask: [x, wz]\nlength_scale: 1e-9\n"},
     ["info", "s.yaml"], "generic rank would be"),
]  # fmt: skip


def write(tmp_path, files):
    for name, body in files.items():
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(body, str) and body.startswith("->"):
            p.symlink_to(body[2:])
        elif isinstance(body, bytes):
            p.write_bytes(body)
        else:
            p.write_text(body)


def run(argv, capfd):
    with pytest.raises(SystemExit) as ex:
        main(argv)
    out, err = capfd.readouterr()
    return ex.value.code, out, err


@pytest.mark.parametrize("case,files,argv,text", BAD, ids=[row[0] for row in BAD])
def test_bad_robot_file_is_one_error_line(case, files, argv, text, tmp_path, capfd, monkeypatch):
    write(tmp_path, files)
    monkeypatch.chdir(tmp_path)
    code, out, err = run(argv, capfd)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert text in lines[0], lines[0]
    assert out == ""


# -- one-joint robots --------------------------------------------------------
ONE_R = {
    "planar.yaml": "type: planar\nlinks: [1.0]\n",
    "dh.yaml": "type: dh\ndh:\n  - {a: 1.0, alpha: 0.0, d: 0.0, theta: 0.0}\n",
    "one.urdf": urdf(
        joint("j", "l0", "l1", limited(-3.14159, 3.14159),
              xyz="0 0 0"),
        joint("tip", "l1", "l2", kind="fixed"),
        links=3,
    ),
    "one.xml": '<mujoco><compiler angle="radian"/><worldbody><body name="b"><joint name="h" '
               'type="hinge" axis="0 0 1" range="-3.14159 3.14159"/><geom size="0.1"/>'
               '<site name="tip" pos="1 0 0"/></body></worldbody></mujoco>',
}  # fmt: skip


@pytest.fixture()
def one_r(tmp_path, monkeypatch):
    write(tmp_path, ONE_R)
    (tmp_path / "t.csv").write_text("-1\n0.5\n1\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("source", list(ONE_R))
def test_one_joint_robot_kinematics_by_hand(source, one_r):
    """A link of length 1 along x at θ = 0: p = (cos θ, sin θ), ṗ = (-sin θ, cos θ) θ̇."""
    robot = load_robot(source, task="planar")
    assert robot.n == 1
    for theta in (-2.0, 0.0, 0.7, math.pi / 2):
        J = robot.jacobian(np.array([theta]), scaled=False)
        assert J.shape == (2, 1)
        np.testing.assert_allclose(J[:, 0], [-math.sin(theta), math.cos(theta)], atol=1e-12)
        np.testing.assert_allclose(
            robot.placement(np.array([theta])).translation[:2],
            [math.cos(theta), math.sin(theta)],
            atol=1e-12,
        )


@pytest.mark.parametrize(
    "argv",
    [
        ["info", "{src}"],
        ["check", "{src}", "--q", "0.3", "--json"],
        ["sweep", "{src}", "--samples", "50", "--json"],
        ["path", "{src}", "t.csv", "--json"],
    ],
    ids=["info", "check", "sweep", "path"],
)
@pytest.mark.parametrize("source", list(ONE_R))
def test_one_joint_robot_in_every_command(argv, source, one_r, capfd):
    code, out, err = run([a.format(src=source) for a in argv], capfd)
    assert code == 0, err
    assert "Traceback" not in err
    if "--json" in argv:
        doc = json.loads(out)
        import jsonschema

        jsonschema.validate(doc, load_schema(doc["schema"]))
        assert doc["robot"]["nq"] == 1


def test_length_scale_near_the_reach_is_kept_and_valid(capfd):
    """Two decades from the reach changes no rank: accepted, and the JSON is valid."""
    import jsonschema

    q = "0.1 0.2 0.3 0.4 0.5 0.6".split()
    code, out, err = run(["check", "ur5", "--q", *q, "--length-scale", "100", "--json"], capfd)
    assert code == 0, err
    doc = json.loads(out)
    jsonschema.validate(doc, load_schema(doc["schema"]))
    assert doc["generic_rank"] == 6 and doc["robot"]["length_scale"] == 100.0


def check_json(argv, capfd):
    code, out, err = run(argv + ["--json"], capfd)
    assert code in (0, 1), err
    return json.loads(out)


def test_one_joint_planar_task_never_singular(one_r, capfd):
    """Task x y: J = (-sin θ, cos θ)ᵀ has norm 1, so rank 1 at every θ."""
    for theta in ("0", "1.5707963267948966", "3.141592653589793"):
        doc = check_json(["check", "planar.yaml", "--q", theta], capfd)
        assert doc["rank"] == 1 and doc["generic_rank"] == 1
    doc = check_json(["sweep", "planar.yaml", "--samples", "400"], capfd)
    assert doc["families"] == []


def test_one_joint_x_task_singular_where_x_velocity_vanishes(one_r, capfd):
    """Task x: ẋ = -sin θ · θ̇ vanishes at θ = 0 and θ = ±π (not at ±π/2)."""
    for theta, rank in (("0", 0), ("3.141592653589793", 0), ("1.5707963267948966", 1), ("0.3", 1)):
        doc = check_json(["check", "planar.yaml", "--task", "x", "--q", theta], capfd)
        assert doc["rank"] == rank, (theta, doc["rank"])
    doc = check_json(["sweep", "planar.yaml", "--task", "x", "--samples", "1000"], capfd)
    values = sorted(abs(f["fixed"][0]["value"]) for f in doc["families"])
    assert len(values) == 2
    np.testing.assert_allclose(values, [0.0, math.pi], atol=1e-6)


def test_one_joint_wz_task_never_singular(one_r, capfd):
    """Task wz: ω_z = θ̇, rank 1 everywhere."""
    doc = check_json(["check", "dh.yaml", "--task", "wz", "--q", "0"], capfd)
    assert doc["rank"] == 1


def test_one_joint_plot(one_r, capfd):
    pytest.importorskip("matplotlib")
    code, out, err = run(["plot", "planar.yaml", "--task", "x", "--out", "p.png"], capfd)
    assert code == 0, err
    assert os.path.getsize(one_r / "p.png") > 0
