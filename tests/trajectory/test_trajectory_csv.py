"""CSV trajectories read block by block: the same waypoints and the same refusals
as reading the whole file, in memory that does not grow with the file."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import singscan.trajectory.waypoints as trajectory_module
from singscan.exceptions import TrajectoryError
from singscan.trajectory.waypoints import (
    Trajectory,
    TrajectoryFile,
    open_trajectory,
    read_trajectory,
)


def write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_blocks_are_the_whole_file_in_order(tmp_path, robot_2r):
    rows = [f"{k / 10!r},{-k / 7!r},{0.5 * k!r}" for k in range(11)]
    text = "# comment\njoint2,joint1,time\n" + "\n".join(rows[:5]) + "\n\n" + "\n".join(rows[5:])
    path = write(tmp_path, "t.csv", text + "\n")
    f = open_trajectory(path, robot_2r, deg=True)
    assert isinstance(f, TrajectoryFile) and f.has_time
    blocks = list(f.blocks(3))
    assert [b.start for b in blocks] == [0, 3, 6, 9] and len(blocks[-1].points) == 2
    points = np.concatenate([b.points for b in blocks])
    times = np.concatenate([b.times for b in blocks])
    k = np.arange(11)
    # Columns reordered to (joint1, joint2), degrees to radians.
    np.testing.assert_allclose(points, np.radians(np.stack([-k / 7, k / 10], axis=1)), rtol=1e-15)
    np.testing.assert_array_equal(times, 0.5 * k)
    whole = read_trajectory(path, robot_2r, deg=True)
    np.testing.assert_array_equal(whole.points, points)
    # Read again: a file can be walked as often as needed.
    np.testing.assert_array_equal(np.concatenate([b.points for b in f.blocks(4)]), points)


def test_json_is_read_in_one_piece(tmp_path, robot_2r):
    f = open_trajectory(write(tmp_path, "t.json", "[[0.1, 0.2], [0.3, 0.4]]"), robot_2r)
    assert isinstance(f, Trajectory) and len(f) == 2 and not f.has_time


def test_a_bad_row_far_down_is_found_when_reached_and_named(tmp_path, robot_2r):
    rows = ["0.1,0.2"] * 20
    rows[16] = "0.1,oops"  # line 17
    f = open_trajectory(write(tmp_path, "late.csv", "\n".join(rows) + "\n"), robot_2r)
    blocks = f.blocks(5)
    for _ in range(3):  # lines 1-15 are fine
        next(blocks)
    with pytest.raises(
        TrajectoryError, match=r"late\.csv: line 17, joint2: 'oops' is not a number"
    ):
        next(blocks)


def test_ragged_and_backwards_rows_across_a_block_boundary(tmp_path, robot_2r):
    f = open_trajectory(write(tmp_path, "r.csv", "0.1,0.2\n0.1,0.2\n0.3\n"), robot_2r)
    with pytest.raises(TrajectoryError, match="ragged rows: line 3 has 1 value, line 1 has 2"):
        list(f.blocks(2))
    text = "joint1,joint2,t\n0,0,0.0\n0,0,1.0\n0,0,0.5\n"
    f = open_trajectory(write(tmp_path, "b.csv", text), robot_2r)
    with pytest.raises(TrajectoryError, match=r"time goes backwards at line 4 \(0.5 after 1\)"):
        list(f.blocks(2))  # the second block starts at line 4


def test_the_header_and_first_row_are_checked_on_opening(tmp_path, robot_2r):
    with pytest.raises(TrajectoryError, match="unknown joint elbow"):
        open_trajectory(write(tmp_path, "h.csv", "joint1,elbow\n0,0\n"), robot_2r)
    with pytest.raises(TrajectoryError, match="3 columns per waypoint"):
        open_trajectory(write(tmp_path, "w.csv", "0,0,0\n"), robot_2r)
    with pytest.raises(TrajectoryError, match="empty trajectory"):
        open_trajectory(write(tmp_path, "e.csv", "joint1,joint2\n# nothing\n"), robot_2r)


def test_a_document_over_the_limit_is_refused(tmp_path, robot_2r, monkeypatch):
    monkeypatch.setattr(trajectory_module, "MAX_DOCUMENT_BYTES", 16)
    path = write(tmp_path, "big.yaml", "- [0.1, 0.2]\n- [0.3, 0.4]\n")
    with pytest.raises(TrajectoryError, match=r"parsed in one piece.*\.csv, which is read row"):
        open_trajectory(path, robot_2r)


def test_reading_memory_does_not_grow_with_the_file(tmp_path, robot_2r):
    peaks = []
    for K in (3_000, 30_000):
        path = tmp_path / f"{K}.csv"
        k = np.arange(K)[:, None]
        np.savetxt(path, np.hstack([np.sin(k), np.cos(k)]), fmt="%.9f", delimiter=",")
        f = open_trajectory(path, robot_2r)
        tracemalloc.start()
        total = sum(len(b.points) for b in f.blocks(512))
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert total == K
    # 27,000 more rows: as Python lists they would be several MB.
    assert peaks[1] - peaks[0] < 16 * 1024, peaks
