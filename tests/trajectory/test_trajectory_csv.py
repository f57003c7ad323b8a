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


def test_reading_memory_does_not_grow_with_the_file(tmp_path, robot_2r, monkeypatch):
    # The compiled reader (numba loaded) holds one chunk of PARSE_BYTES: bounded by that,
    # not by the file; a 4 KiB chunk makes the bound visible on files this small.
    import singscan.trajectory.csv_rows as csv_rows

    monkeypatch.setattr(csv_rows, "PARSE_BYTES", 4096)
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


# The compiled parser (numba loaded): the values bit for bit those of Python's
# float() on each cell, and every text outside its strict form read by the
# usual readers (so the same blocks and the same error messages).
CELLS = [
    "0.1",
    "-0.000",
    "+.5",
    "5.",
    "1e-3",
    "-2.5E+2",
    "123456789012345",
    "0.30000000000000004",  # 17 digits: m ≥ 2⁵³, left to the usual reader
    "1.7976931348623157e308",  # |e| > 22, likewise
    "  3.25 ",
    "9007199254740991",
    "7.0e-21",
]


OUTSIDE = ("0.30000000000000004", "1.7976931348623157e308")


def _float_rows(rows: list[list[str]]) -> np.ndarray:
    return np.array([[float(c) for c in r] for r in rows])


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
@pytest.mark.parametrize("header", [False, True])
def test_the_compiled_parser_gives_float_of_every_cell(
    tmp_path, robot_2r, monkeypatch, newline, header
):
    pytest.importorskip("numba")
    import singscan.trajectory.csv_rows as tc
    from singscan.kernels.backend import numba_module
    from singscan.trajectory.parse import parse_rows

    assert numba_module() is not None
    monkeypatch.setattr(tc, "PARSE_BYTES", 4096)  # many chunks, lines cut across them
    rng = np.random.default_rng(3)
    rows = [[f"{x:.15g}" for x in rng.normal(size=2)] for _ in range(700)]
    rows += [[f"{x:.9f}", f"{-x:.3e}"] for x in rng.uniform(-4, 4, 300)]
    inside = [c for c in CELLS if c not in OUTSIDE]
    plain = rows + [[a, b] for a, b in zip(inside, inside[::-1])]
    text = ("joint1,joint2" + newline if header else "") + newline.join(",".join(r) for r in plain)
    path = tmp_path / "p.csv"
    path.write_bytes(("\ufeff" + text + newline).encode())
    f = open_trajectory(path, robot_2r)
    # Plain text: the compiled reader takes all of it.
    monkeypatch.setattr(tc.TrajectoryFile, "_loadtxt_blocks", None)
    got = np.concatenate([b.points for b in f.blocks(256)])
    assert got.tobytes() == _float_rows(plain).tobytes()  # bit for bit, -0.0 included
    monkeypatch.undo()
    monkeypatch.setattr(tc, "PARSE_BYTES", 4096)
    # Numbers outside its exact range from the middle on: the usual reader
    # goes on from the block where the compiled one stopped.
    rows += [[a, b] for a, b in zip(CELLS, CELLS[::-1])] + rows[:100]
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    f = open_trajectory(path, robot_2r)
    got = np.concatenate([b.points for b in f.blocks(256)])
    assert got.tobytes() == _float_rows(rows).tobytes()
    body = "\n".join(",".join(r) for r in rows[:1000]).encode()
    table = parse_rows(body, ",", 2, 1000)
    assert table is not None and table.tobytes() == _float_rows(rows[:1000]).tobytes()
    assert parse_rows(b"0.30000000000000004,1\n", ",", 2, 1) is None
    assert parse_rows(b"1,2,3\n", ",", 2, 1) is None and parse_rows(b"1\n", ",", 2, 1) is None
    assert parse_rows(b"1,\n", ",", 2, 1) is None and parse_rows(b'"1",2\n', ",", 2, 1) is None


def test_the_compiled_route_falls_back_with_the_same_errors(tmp_path, robot_2r):
    pytest.importorskip("numba")
    from singscan.kernels.backend import numba_module

    assert numba_module() is not None
    good = [f"{k / 10!r},{-k / 7!r}" for k in range(40)]
    # A comment and a blank line late in the file: the same blocks as the exact reader.
    rows = good[:25] + ["# note", ""] + good[25:]
    f = open_trajectory(write(tmp_path, "c.csv", "\n".join(rows) + "\n"), robot_2r)
    exact = np.concatenate([b.points for b in f.exact_blocks(8)])
    blocks = list(f.blocks(8))
    assert [b.start for b in blocks] == [0, 8, 16, 24, 32]
    assert np.concatenate([b.points for b in blocks]).tobytes() == exact.tobytes()
    # A bad cell far down is named by its line, as without numba.
    rows = list(good)
    rows[30] = "0.1,1_000"  # float() takes it: the exact reader's value
    rows[36] = "0.1,oops"  # line 37
    f = open_trajectory(write(tmp_path, "late.csv", "\n".join(rows) + "\n"), robot_2r)
    it = f.blocks(8)
    got = [next(it) for _ in range(4)]
    assert got[-1].points[6, 1] == 1000.0
    with pytest.raises(
        TrajectoryError, match=r"late\.csv: line 37, joint2: 'oops' is not a number"
    ):
        next(it)


@pytest.mark.parametrize(
    ("tail", "skipped"),
    [
        ("\n", False),  # the usual last newline: nothing to skip
        ("", False),  # no last newline
        ("\n\n", True),  # a blank last line
        ("\n   \n", True),  # a whitespace-only last line
        ("\n# end\n", True),  # a comment last
        ("\r\n", False),
        ("\n  # indented\n", True),
        ("\n\t\n", True),  # a tab-only last line
    ],
)
def test_the_numpy_reader_filters_lines_only_when_some_are_skipped(
    tmp_path, robot_2r, monkeypatch, tail, skipped
):
    import singscan.trajectory.csv_rows as csv_rows

    values = [(k / 10, -k / 7) for k in range(9)]
    text = "\n".join(f"{a!r},{b!r}" for a, b in values) + tail
    f = open_trajectory(write(tmp_path, "t.csv", text), robot_2r)
    seen = []
    real = csv_rows._has_skipped

    def spy(chunk):
        found = real(chunk)
        seen.append(found)
        return found

    monkeypatch.setattr(csv_rows, "_has_skipped", spy)
    points = np.concatenate([b.points for b in f._loadtxt_blocks(4)])
    # Truth by hand: the nine waypoints (no header: columns in joint order).
    np.testing.assert_array_equal(points, np.array(values))
    assert any(seen) == skipped
