"""The streaming walk of `singscan path`: blocks of waypoints, bounded memory, interrupts.

Truth: the 2R's det J = l1 l2 sin θ2, singular exactly where θ2 = 0; a
straight segment from θ2 = a to θ2 = b crosses it at t* = a / (a - b).
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import singscan.path.walk as walk_module
from conftest import SINGSCAN
from singscan.path.check import check_path
from singscan.path.search import checked_blocks
from singscan.report import write_path_json
from singscan.report.schema import validate
from singscan.trajectory.waypoints import open_trajectory

# θ2 swings ±0.5 about 0: each full segment crosses θ2 = 0 at its middle;
# waypoint 4 sits on it.
THETA2 = [0.5, -0.5, 0.5, -0.5, 0.0, 0.5, -0.5]
SWING = np.array([[0.3 + 0.05 * k, t] for k, t in enumerate(THETA2)])
CROSSINGS = [0.5, 1.5, 2.5, 4.0, 5.5]


def small(monkeypatch, waypoints: int, intervals: int | None = None) -> None:
    """Windows of ``waypoints`` waypoints (and blocks of ``intervals`` intervals); the
    compiled CSV reader (numba loaded) reads 4 KiB at a time, not 1 MiB."""
    import singscan.trajectory.csv_rows as csv_rows

    monkeypatch.setattr(walk_module, "WAYPOINT_BLOCK", waypoints)
    monkeypatch.setattr(csv_rows, "PARSE_BYTES", 4096)
    if intervals is not None:
        monkeypatch.setattr(
            walk_module, "checked_blocks", lambda line, step: checked_blocks(line, step, intervals)
        )


def interrupt_call(monkeypatch, name: str, n: int) -> None:
    """The ``n``-th call of ``walk_module.<name>`` raises KeyboardInterrupt (a Ctrl-C there)."""
    calls = {"n": 0}
    real = getattr(walk_module, name)

    def counted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == n:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(walk_module, name, counted)


def write_csv(path, P, times=None):
    with path.open("w") as fh:
        fh.write("joint1,joint2" + (",time" if times is not None else "") + "\n")
        for k, q in enumerate(P):
            cells = [repr(float(x)) for x in q] + ([repr(float(times[k]))] if times else [])
            fh.write(",".join(cells) + "\n")
    return path


@pytest.mark.parametrize("waypoints", [1])
def test_windows_of_few_waypoints_find_the_same_path(monkeypatch, robot_2r, tmp_path, waypoints):
    times = [0.5 * k for k in range(len(SWING))]
    whole = check_path(robot_2r, SWING, times=times, clearance=True)
    small(monkeypatch, waypoints)
    f = open_trajectory(write_csv(tmp_path / "swing.csv", SWING, times), robot_2r)
    split = check_path(robot_2r, f, clearance=True)
    for res in (whole, split):
        assert [e.kind for e in res.events] == ["singular"] * 5
        assert [e.s for e in res.events] == pytest.approx(CROSSINGS, abs=1e-8)
        assert res.events[3].waypoint == 4 and res.events[3].time == 2.0
        # Interpolated time at the middle of segment 0: 0.25 s.
        assert res.events[0].time == pytest.approx(0.25, abs=1e-8)
        assert not res.interrupted and res.reached == 6.0 and res.waypoint_total == 7
    assert split.checked_points == whole.checked_points
    assert split.waypoint_counts == whole.waypoint_counts
    assert split.length == pytest.approx(whole.length, rel=1e-12)
    assert split.ill_conditioned_fraction == pytest.approx(whole.ill_conditioned_fraction)
    assert split.clearance is not None and whole.clearance is not None
    assert split.clearance.radius == pytest.approx(0.0, abs=1e-9)
    assert split.clearance.radius <= whole.clearance.radius + 1e-12
    validate(split.to_json())


def regular_csv(path, K: int):
    """A 2R path kept well away from θ2 = 0 (no events, one checked interval each)."""
    k = np.arange(K)[:, None]
    Q = np.hstack([0.3 + 0.001 * k, 1.0 + 0.3 * np.sin(0.004 * k)])
    with path.open("w") as fh:
        np.savetxt(fh, Q, fmt="%.9f", delimiter=",")
    return path


def test_memory_does_not_grow_with_the_trajectory(monkeypatch, robot_2r, tmp_path):
    small(monkeypatch, 256, 256)
    # Compiled kernels, caches and lazy imports first, on a path of a few blocks.
    check_path(robot_2r, open_trajectory(regular_csv(tmp_path / "w.csv", 600), robot_2r))
    peaks = []
    for K in (1_500, 6_000):
        f = open_trajectory(regular_csv(tmp_path / f"r{K}.csv", K), robot_2r)
        tracemalloc.start()
        res = check_path(robot_2r, f, step=1.0, clearance=True)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert res.waypoint_total == K and res.checked_points == K and not res.events
    # 4,500 more waypoints: an array of them alone would be 70 KiB more.
    assert peaks[1] - peaks[0] < 24 * 1024, peaks


def test_an_interrupt_keeps_the_blocks_finished(monkeypatch, robot_2r):
    small(monkeypatch, 2, 50)  # a window per segment, 100 checked intervals each
    interrupt_call(monkeypatch, "measure_checked", 5)
    res = check_path(robot_2r, SWING, clearance=True)
    # Four blocks of 50 intervals: segments 0 and 1, whose crossings are found.
    assert res.interrupted and res.reached == 2.0
    assert [e.s for e in res.events] == pytest.approx(CROSSINGS[:2], abs=1e-8)
    assert res.checked_points == 201 and res.waypoint_total == 4  # read: 0 … 3
    assert res.clearance is not None and res.clearance.radius == pytest.approx(0.0, abs=1e-9)
    assert not res.clearance.searched
    doc = json.loads(json.dumps(res.to_json()))
    validate(doc)
    assert doc["interrupted"] is True and doc["reached"] == {"s": 2.0, "waypoint": 2}


def test_a_dip_open_at_the_cut_is_no_event_yet(monkeypatch, robot_2r):
    """θ2 from 0.5 to -0.5: one crossing, at s = 0.5.  Cut after a first block of 48
    of 100 intervals (θ2 = 0.02 at s = 0.48, ill-conditioned there): the stretch below
    the threshold is still open, its lowest point (the crossing) beyond the cut, so
    it is no event; the worst point still shows it."""
    P = np.array([[0.3, 0.5], [0.3, -0.5]])
    whole = check_path(robot_2r, P)
    assert [(e.kind, e.s) for e in whole.events] == [("singular", pytest.approx(0.5, abs=1e-8))]
    small(monkeypatch, 2, 48)
    interrupt_call(monkeypatch, "measure_checked", 2)
    res = check_path(robot_2r, P)
    assert res.interrupted and res.reached == pytest.approx(0.48)
    assert res.events == []
    assert res.worst.s == pytest.approx(0.48) and res.worst.ratio < 0.01
    validate(res.to_json())


def test_an_interrupt_before_the_first_block_reports_waypoint_0(monkeypatch, robot_2r):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(walk_module, "measure_checked", interrupted)
    P = np.array([[0.3, 0.0], [0.3, 0.5]])  # waypoint 0 is singular (θ2 = 0)
    res = check_path(robot_2r, P, clearance=True)
    assert res.interrupted and res.reached == 0.0 and res.checked_points == 1
    assert [(e.kind, e.waypoint) for e in res.events] == [("singular", 0)]
    assert res.waypoint_counts["singular"] == 1 and res.worst.waypoint == 0
    assert res.clearance is None  # nothing was scanned
    validate(res.to_json())


def test_an_interrupted_waypoint_listing_stays_valid_json(monkeypatch, robot_2r):
    res = check_path(robot_2r, SWING)
    analysed = res.iter_waypoints

    def two_then_interrupt():
        it = analysed()
        yield next(it)
        yield next(it)
        raise KeyboardInterrupt

    monkeypatch.setattr(res, "iter_waypoints", two_then_interrupt)
    fh = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        write_path_json(res, fh, waypoints=True)
    doc = json.loads(fh.getvalue())
    validate(doc)
    assert [w["index"] for w in doc["waypoints"]] == [0, 1]
    assert doc["waypoints_complete"] is False


def _reading(pid: int, path) -> bool:
    """Whether process ``pid`` has ``path`` open: the walk is reading the trajectory."""
    try:
        return any(os.path.realpath(fd) == str(path) for fd in Path(f"/proc/{pid}/fd").iterdir())
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return False


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_path_command_prints_the_path_checked(tmp_path, signum):
    # 200,000 waypoints crossing θ2 = 0 every 157, each crossing located and
    # classified: ~15 s of checking here, interrupted after one.
    K = 200_000
    k = np.arange(K)[:, None]
    path = (tmp_path / "long.csv").resolve()
    np.savetxt(path, np.hstack([0.3 + 0 * k, 0.8 * np.sin(0.02 * k)]), fmt="%.9f", delimiter=",")
    proc = subprocess.Popen(
        [str(SINGSCAN), "path", str(path), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not _reading(proc.pid, path) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(1.0)
    os.killpg(proc.pid, signum)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    assert err.strip().splitlines()[-1] == "interrupted" and "Traceback" not in err
    doc = json.loads(out)
    validate(doc)
    assert doc["interrupted"] is True
    reached = doc["reached"]
    assert 0 <= reached["waypoint"] < K - 1 and reached["waypoint"] == int(reached["s"])
    assert doc["trajectory"]["waypoints"] < K
    # Every event found lies on the part checked, and each is a crossing of θ2 = 0.
    assert all(e["s"] <= reached["s"] and e["kind"] == "singular" for e in doc["events"])
    for e in doc["events"]:
        assert e["q"][1] == pytest.approx(0.0, abs=1e-8)


def test_an_interrupt_in_the_analysis_after_the_walk_keeps_the_end_event(monkeypatch, robot_2r):
    """The whole path walked (θ2 from 0.6 to 0, singular at its end), then a Ctrl-C
    while its events are analysed: the retry still reports the dip the path ends in."""
    from singscan.path.check import walk_path

    P = np.array([[0.3, 0.6], [0.3, 0.0]])
    w = walk_path(robot_2r, P)
    assert not w.interrupted
    interrupt_call(monkeypatch, "analyze_many", 1)
    res = w.result()
    assert res.interrupted and res.reached == 1.0
    assert [(e.kind, e.waypoint) for e in res.events] == [("singular", 1)]
