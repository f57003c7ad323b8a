"""Reading trajectories (CSV / JSON / YAML) and refusing bad ones.

Every bad input must give exit code 2 and exactly one stderr line starting
with ``error:`` — no traceback — through the CLI.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from singscan.cli import main
from singscan.exceptions import TrajectoryError
from singscan.trajectory.waypoints import from_table, read_trajectory

UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]


def write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def run(capsys, *args) -> tuple[int, str, str]:
    """The CLI in-process (as `singscan ARGS`), returning (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def assert_refused(capsys, *args, contains: str = "") -> str:
    code, out, err = run(capsys, "path", *args)
    assert code == 2, (code, out, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert "Traceback" not in err
    assert contains.lower() in err.lower(), err
    return err


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------
def test_csv_header_is_matched_to_joint_names_and_reordered(tmp_path, ur5):
    # Columns shuffled and a time column in the middle; values chosen so the
    # expected (robot-order) rows are obvious: joint k holds k + row/10.
    names = UR5_JOINTS[::-1]
    header = names[:3] + ["time"] + names[3:]
    rows = []
    for r in range(3):
        vals = {j: UR5_JOINTS.index(j) + r / 10 for j in UR5_JOINTS}
        cells = [vals[j] for j in names[:3]] + [2.0 * r] + [vals[j] for j in names[3:]]
        rows.append(",".join(repr(v) for v in cells))
    path = write(
        tmp_path,
        "shuffled.csv",
        "# a comment line\n" + ",".join(header) + "\n" + "\n".join(rows) + "\n\n",
    )
    traj = read_trajectory(path, ur5)
    expected = np.array([[k + r / 10 for k in range(6)] for r in range(3)])
    assert traj.joint_names == UR5_JOINTS
    np.testing.assert_array_equal(traj.points, expected)
    np.testing.assert_array_equal(traj.times, [0.0, 2.0, 4.0])


def test_csv_without_header_is_in_robot_order(tmp_path, robot_2r):
    traj = read_trajectory(write(tmp_path, "plain.csv", "0.1,0.2\n-0.3,0.4\n"), robot_2r)
    np.testing.assert_array_equal(traj.points, [[0.1, 0.2], [-0.3, 0.4]])
    assert traj.times is None


def test_csv_t_column_tabs_and_degrees(tmp_path, robot_2r):
    path = write(tmp_path, "tabs.csv", "t\tjoint2\tjoint1\n0\t90\t-45\n1.5\t0\t180\n")
    traj = read_trajectory(path, robot_2r, deg=True)
    np.testing.assert_allclose(traj.points, [[-math.pi / 4, math.pi / 2], [math.pi, 0.0]])
    np.testing.assert_array_equal(traj.times, [0.0, 1.5])


def test_json_list_mapping_and_yaml_agree(tmp_path, robot_2r):
    pts = [[0.1, 0.2], [0.3, -0.4], [0.5, 0.6]]
    a = read_trajectory(write(tmp_path, "list.json", json.dumps(pts)), robot_2r)
    b = read_trajectory(
        write(
            tmp_path,
            "map.json",
            json.dumps(
                {
                    "joint_names": ["joint2", "joint1"],
                    "points": [[q2, q1] for q1, q2 in pts],
                    "times": [0, 1, 2],
                }
            ),
        ),
        robot_2r,
    )
    c = read_trajectory(
        write(
            tmp_path,
            "map.yaml",
            "joint_names: [joint1, joint2, time]\npoints:\n"
            + "".join(f"  - [{q1}, {q2}, {k}]\n" for k, (q1, q2) in enumerate(pts)),
        ),
        robot_2r,
    )
    d = read_trajectory(
        write(tmp_path, "list.yml", "".join(f"- [{q1}, {q2}]\n" for q1, q2 in pts)), robot_2r
    )
    for t in (a, b, c, d):
        np.testing.assert_array_equal(t.points, pts)
    np.testing.assert_array_equal(b.times, [0, 1, 2])
    np.testing.assert_array_equal(c.times, [0, 1, 2])


def test_from_table_python_api(robot_2r):
    traj = from_table([["1", "2"]], robot_2r, header=["joint2", "joint1"])
    np.testing.assert_array_equal(traj.points, [[2.0, 1.0]])
    with pytest.raises(TrajectoryError):
        from_table([], robot_2r)


# ---------------------------------------------------------------------------
# Bad input through the CLI: exit 2, one line, no traceback
# ---------------------------------------------------------------------------
def test_missing_file(capsys, tmp_path):
    assert_refused(capsys, tmp_path / "nope.csv", contains="not found")


def test_a_fifo_is_refused_not_read(capsys, tmp_path):
    # Reading a FIFO with no writer would block for ever.
    fifo = tmp_path / "traj.csv"
    os.mkfifo(fifo)
    assert_refused(capsys, fifo, contains="is not a regular file")


def test_directory_and_unknown_format(capsys, tmp_path):
    assert_refused(capsys, tmp_path, contains="directory")
    assert_refused(capsys, write(tmp_path, "t.txt", "0,0\n"), contains="format")


@pytest.mark.parametrize(
    "name,text",
    [
        ("empty.csv", ""),
        ("comments.csv", "# nothing but a comment\n\n"),
        ("header_only.csv", "joint1,joint2\n"),
        ("empty.json", "[]"),
        ("no_points.json", '{"joint_names": ["joint1", "joint2"], "points": []}'),
        ("empty.yaml", ""),
        ("blank.yaml", "# only a comment\n"),
    ],
)
def test_empty_trajectory(capsys, tmp_path, name, text):
    assert_refused(capsys, write(tmp_path, name, text), contains="empty trajectory")


@pytest.mark.parametrize(
    "name,text",
    [
        ("ragged.csv", "0.1,0.2\n0.3\n"),
        ("ragged_header.csv", "joint1,joint2\n0.1,0.2\n0.3,0.4,0.5\n"),
        ("ragged.json", "[[0.1, 0.2], [0.3, 0.4, 0.5]]"),
        ("ragged.yaml", "joint_names: [joint1, joint2]\npoints:\n  - [0.1, 0.2]\n  - [0.3]\n"),
    ],
)
def test_ragged_rows(capsys, tmp_path, name, text):
    assert_refused(capsys, write(tmp_path, name, text), contains="ragged")


@pytest.mark.parametrize(
    "name,text,contains",
    [
        ("word.csv", "joint1,joint2\n0.1,abc\n", "'abc' is not a number"),
        ("empty_cell.csv", "0.1,0.2\n0.3,\n", "is not a number"),
        ("mixed_header.csv", "joint1,0.5\n0.1,0.2\n", "is not a number"),
        ("word.json", '[[0.1, "abc"]]', "is not a number"),
        ("bool.json", "[[0.1, true]]", "is not a number"),
        ("nested.json", "[[0.1, [0.2]]]", "is not a number"),
        ("row.json", "[0.1, 0.2]", "must be a list"),
        ("nan.csv", "0.1,nan\n", "not finite"),
        ("inf.csv", "joint1,joint2\ninf,0\n", "not finite"),
        ("nan.json", "[[0.1, NaN]]", "not finite"),
        ("inf.json", "[[0.1, -Infinity]]", "not finite"),
        ("inf.yaml", "- [0.1, .inf]\n", "not finite"),
        ("time.csv", "time,joint1,joint2\n0,0.1,0.2\nnan,0.1,0.2\n", "not finite"),
    ],
)
def test_non_numeric_or_non_finite(capsys, tmp_path, name, text, contains):
    assert_refused(capsys, write(tmp_path, name, text), contains=contains)


@pytest.mark.parametrize(
    "name,text",
    [
        ("three.csv", "0.1,0.2,0.3\n0.4,0.5,0.6\n"),
        ("one.csv", "0.1\n0.2\n"),
        ("three.json", "[[0.1, 0.2, 0.3]]"),
    ],
)
def test_wrong_column_count(capsys, tmp_path, name, text):
    err = assert_refused(capsys, write(tmp_path, name, text), contains="moving joints")
    assert "joint1, joint2" in err


def test_wrong_column_count_ur5(capsys, tmp_path):
    assert_refused(
        capsys, "ur5", write(tmp_path, "five.csv", "0,0,0,0,0\n"), contains="6 moving joints"
    )


@pytest.mark.parametrize(
    "name,text,contains",
    [
        ("unknown.csv", "joint1,elbow\n0.1,0.2\n", "unknown joint elbow"),
        ("missing.csv", "joint1,time\n0.1,0\n", "missing joint joint2"),
        ("twice.csv", "joint1,joint1\n0.1,0.2\n", "listed twice"),
        ("two_times.csv", "time,t,joint1,joint2\n0,0,0.1,0.2\n", "more than one time column"),
        (
            "unknown.json",
            '{"joint_names": ["a", "b"], "points": [[0.1, 0.2]]}',
            "unknown joints a, b",
        ),
        ("unknown.yaml", "joint_names: [joint1, wrist]\npoints: [[0.1, 0.2]]\n", "wrist"),
    ],
)
def test_joint_names_that_do_not_match(capsys, tmp_path, name, text, contains):
    assert_refused(capsys, write(tmp_path, name, text), contains=contains)


@pytest.mark.parametrize(
    "name,text,contains",
    [
        ("backwards.csv", "time,joint1,joint2\n1,0.1,0.2\n0,0.1,0.2\n", "time goes backwards"),
        ("bad.json", "[[0.1, 0.2],", "malformed JSON"),
        ("bad.yaml", "points: [[0.1, 0.2]\n", "malformed YAML"),
        ("keys.json", '{"points": [[0.1, 0.2]], "speed": 1}', "unknown key speed"),
        ("nopoints.json", '{"joint_names": ["joint1", "joint2"]}', "missing key 'points'"),
        ("scalar.yaml", "3\n", "expected a list"),
        (
            "times.json",
            '{"joint_names": ["joint1", "joint2"], "points": [[0, 0]], "times": [0, 1]}',
            "one time per point",
        ),
    ],
)
def test_other_malformed_files(capsys, tmp_path, name, text, contains):
    assert_refused(capsys, write(tmp_path, name, text), contains=contains)


@pytest.mark.parametrize("value", ["0", "-0.01", "nan", "inf", "abc"])
def test_step_not_positive(capsys, tmp_path, value):
    path = write(tmp_path, "ok.csv", "0.1,0.5\n0.2,0.6\n")
    assert_refused(capsys, path, "--step", value, contains="--step")


def test_step_too_small_for_the_path(capsys, tmp_path):
    # 0.1 rad at 1e-9 rad per checked point: 1e8 points, refused up front.
    path = write(tmp_path, "ok.csv", "0.1,0.5\n0.2,0.6\n")
    assert_refused(capsys, path, "--step", "1e-9", contains="use a larger --step")


@pytest.mark.parametrize("value", ["0", "1", "-0.5", "nan"])
def test_margin_outside_zero_one(capsys, tmp_path, value):
    path = write(tmp_path, "ok.csv", "0.1,0.5\n0.2,0.6\n")
    assert_refused(capsys, path, "--margin", value, contains="--margin")


def test_other_options(capsys, tmp_path):
    path = write(tmp_path, "ok.csv", "0.1,0.5\n0.2,0.6\n")
    assert_refused(capsys, path, "--fail-on", "bogus", contains="--fail-on")
    assert_refused(capsys, contains="TRAJECTORY")
    assert_refused(capsys, "no_such_robot.yaml", path, contains="robot spec not found")


def test_bad_input_end_to_end_has_no_traceback(cli, tmp_path):
    """The installed entry point, as a user runs it."""
    for args in ([tmp_path / "missing.csv"], [write(tmp_path, "nan.json", "[[0.1, NaN]]")]):
        proc = cli("path", *args)
        assert proc.returncode == 2
        assert proc.stdout == ""
        assert proc.stderr.startswith("error:") and proc.stderr.count("\n") == 1, proc.stderr
        assert "Traceback" not in proc.stderr
