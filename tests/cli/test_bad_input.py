"""Odd inputs found in review: each is one line on stderr and exit 2, never a traceback."""

import subprocess
import sys

import numpy as np
import pytest

import singscan

SINGSCAN = [sys.executable, "-m", "singscan.cli"]


def run(*args, cwd=None):
    return subprocess.run(
        SINGSCAN + list(args), capture_output=True, text=True, timeout=120, cwd=cwd
    )


def assert_one_line_error(proc, text):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert text in lines[0], lines[0]
    assert "Traceback" not in proc.stderr


def spec(tmp_path, text, name="r.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_grid_of_one_point_is_the_middle_of_the_range():
    from singscan.sampling.plan import chunk, make_plan

    plan = make_plan(np.array([[-1.0, 3.0], [0.0, 2.0]]), "grid", None, [1, 3], 0)
    Q = chunk(plan, 0)
    assert Q.shape == (3, 2)
    assert np.all(Q[:, 0] == 1.0) and list(Q[:, 1]) == [0.0, 1.0, 2.0]
    assert run("sweep", "--grid", "1", "--quiet").returncode == 0


@pytest.mark.parametrize(
    "args, text",
    [
        (["sweep", "--seed", "-1", "--method", "random", "--samples", "10"], "--seed must be"),
        (["sweep", "--grid", "5", "--out", "/nonexistent-dir/x.npz"], "does not exist"),
        (["check", "--q", "0", "0", "--task", "wx"], "generic rank 0"),
    ],
)
def test_cli_refusals(args, text):
    assert_one_line_error(run(*args), text)


@pytest.mark.parametrize(
    "body, text",
    [
        ("type: planar\nlinks: [1, 1]\nframe: 5\n", "frame must be a frame name"),
        ("type: planar\nlinks: [1, 1]\njoints: joint1\n", "joints must be a list"),
        ("type: planar\nlinks: [true, 1]\n", "must be a number"),
        ("type: planar\nlinks: [1e308, 1e308]\n", "sensible size"),
    ],
)
def test_spec_refusals(tmp_path, body, text):
    assert_one_line_error(run("check", spec(tmp_path, body), "--q", "0", "0"), text)


def test_single_row_task_from_the_cli():
    # One row given by name: x alone for a planar 2R has generic rank 1.
    proc = run("check", "--q", "0.3", "1.0", "--task", "x", "--json")
    assert proc.returncode == 0, proc.stderr
    assert '"generic_rank": 1' in proc.stdout


def test_zero_joint_axis_in_a_urdf(tmp_path):
    urdf = """<robot name="bad">
  <link name="base"/><link name="l1"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>"""
    path = tmp_path / "bad.urdf"
    path.write_text(urdf)
    proc = run("check", str(path), "--q", "0")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_plot_from_an_empty_file(tmp_path):
    (tmp_path / "empty.npz").write_bytes(b"")
    assert_one_line_error(run("plot", "--from", str(tmp_path / "empty.npz")), "not a readable")


def test_plot_refuses_the_same_joint_twice():
    assert_one_line_error(run("plot", "--joints", "joint1", "joint1"), "names a joint twice")


def test_q_outside_the_limits_is_said():
    robot = singscan.load_robot("robots/puma560_dh.yaml")
    a = singscan.analyze(robot, [0, 0, 0, 0, 3.0, 0])  # joint 5 is limited to ±100°
    assert a.outside_limits and a.to_json()["outside_limits"] is True
    assert not singscan.analyze(robot, [0, 0, 0, 0, 1.0, 0]).outside_limits
