"""Issue 24, bounded work: the path's nearest search has check's chain-scaled budget and
says when it is cut; long work shows progress on a terminal, and only there."""

from __future__ import annotations

import io
import json
import math
import os
import pty
import subprocess
import sys
import time

import numpy as np
import pytest

from singscan.classify.analysis import Settings
from singscan.cli import main


def run(argv, capfd):
    with pytest.raises(SystemExit) as ex:
        main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return ex.value.code, out, err


def _long(tmp_path, n, q0=0.1, q1=0.12):
    spec = tmp_path / "long.yaml"
    spec.write_text("name: long\ntype: planar\nlinks: [" + ", ".join(["0.01"] * n) + "]\n")
    traj = tmp_path / "t.csv"
    traj.write_text(",".join([str(q0)] * n) + "\n" + ",".join([str(q1)] * n) + "\n")
    return spec, traj


def _budget(n):
    """check's default budget, by hand: 200 000 Jacobian columns over n (n + 1) a point,
    and never fewer than two rounds of the 7 starts."""
    return max(200_000 // (n * (n + 1)), 2 * 7)


# --- the budget of path's clearance search ------------------------------------------------
def test_long_planar_path_search_is_cut_and_says_so(tmp_path, capfd):
    """150 links (each 0.01 m), a short straight path: the search from the lowest point is
    cut at the floor budget; the run ends, the JSON and one stderr note say so, and the
    --margin-deg verdict rests on the certified radius (kept)."""
    n = 150
    spec, traj = _long(tmp_path, n)
    code, out, err = run(["path", spec, traj, "--margin-deg", "0.1", "--json"], capfd)
    assert code == 0, err
    c = json.loads(out)["clearance"]
    assert c["searched"] is True
    assert c["search_cut"] is True and c["search_budget"] == _budget(n) == 14
    assert c["certified_radius"] > math.radians(0.1) and c["below_margin"] is False
    note = " ".join(err.split())
    assert err.count("note:") == 1
    assert "search from the path's lowest point was cut after its budget of 14 points" in note
    assert f"each {n + 1} Jacobians" in note


def test_long_planar_path_text_says_cut(tmp_path, capfd):
    n = 120
    spec, traj = _long(tmp_path, n)
    code, out, err = run(["path", spec, traj], capfd)
    assert code == 0, err
    assert f"search cut after its budget of {_budget(n)} points" in " ".join(out.split())


@pytest.mark.parametrize(
    ("robot", "q0", "q1"),
    [
        ("planar_2r", [0.3, 1.0], [0.5, 0.6]),
        ("ur5", [0.3, -1.0, 1.2, -0.7, 0.9, 0.4], [0.4, -1.1, 1.0, -0.5, 0.7, 0.3]),
    ],
)
def test_short_arms_are_never_cut_and_unchanged(robot, q0, q1, tmp_path, capfd):
    """2R and UR5: the budget (33 333 and 4 761 points) is not reached; the nearest found
    is exactly the unbudgeted search's from the same point."""
    from singscan import load_robot
    from singscan.clearance.distance import nearest_singularity

    traj = tmp_path / "t.csv"
    traj.write_text(",".join(map(str, q0)) + "\n" + ",".join(map(str, q1)) + "\n")
    code, out, err = run(["path", robot, traj, "--margin-deg", "0.5", "--json"], capfd)
    assert code in (0, 1), err
    assert "cut" not in err
    c = json.loads(out)["clearance"]
    r = load_robot(robot)
    assert c["search_cut"] is False and c["search_budget"] == 200_000 // (r.n * (r.n + 1))
    full = nearest_singularity(r, np.array(c["q"]))
    assert full is not None and c["nearest"] is not None
    assert c["nearest"]["distance"] == full.distance
    assert np.array_equal(c["nearest"]["q"], full.q)
    if robot == "planar_2r":  # by hand: the 2R is singular at θ₂ = 0 or π only
        assert abs(math.sin(c["nearest"]["q"][1])) < 1e-6


def test_path_clearance_budget_parameter(robot_2r):
    """The library route: the default budget is check's; an explicit small one cuts the
    search (and says so in the JSON); a bad one names its parameter."""
    from singscan.exceptions import SingscanError
    from singscan.path.clearance import ClearanceScan, path_clearance
    from singscan.path.line import Line, checked_parameters

    P = np.array([[0.3, 1.0], [0.5, 0.6]])
    s = checked_parameters(Line(P, robot_2r.joint_scale), 0.05)
    free = path_clearance(robot_2r, P, s)
    assert not free.cut and free.budget == 200_000 // 6
    scan = ClearanceScan(robot_2r, Settings(), None)
    scan.add(Line(P, robot_2r.joint_scale), s)
    cut = scan.result(2, budget=3)
    assert cut.cut and cut.budget == 3 and cut.radius == free.radius
    assert cut.to_json(robot_2r)["search_cut"] is True
    assert scan.result(2, search=False).budget is None
    with pytest.raises(SingscanError, match="budget"):
        scan.result(2, budget="lots")


# --- progress on a terminal -----------------------------------------------------------------
def _terminal():
    from rich.console import Console

    buf = io.StringIO()
    return buf, Console(file=buf, force_terminal=True, width=100)


def test_busy_spinner_draws_only_after_its_delay():
    from singscan._util.progress import busy

    buf, con = _terminal()
    with busy(True, "analysing the pose", con, delay=3600):
        time.sleep(0.05)
    assert buf.getvalue() == ""  # a quick step prints nothing
    buf, con = _terminal()
    with busy(True, "analysing the pose", con, delay=0.01):
        time.sleep(0.5)
    assert "analysing the pose" in buf.getvalue()
    buf, con = _terminal()
    with pytest.raises(KeyError), busy(True, "x", con, delay=0.01):  # stopped on errors too
        time.sleep(0.3)
        raise KeyError
    assert "x" in buf.getvalue()
    with busy(False, "x", con):
        pass


def _pty_run(argv, env, out_file):
    """``singscan ARGV`` with stderr on a pseudo-terminal and stdout a file."""
    master, slave = pty.openpty()
    with open(out_file, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "singscan.cli", *map(str, argv)],
            stdout=out,
            stderr=slave,
            stdin=subprocess.DEVNULL,
            env=env,
        )
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=600)
    os.close(master)
    with open(out_file) as f:
        return proc.returncode, f.read(), b"".join(chunks).decode(errors="replace")


def test_long_chain_commands_show_progress_on_a_terminal_only(tmp_path):
    """120 links: check and path, stderr on a pty: the spinner appears there; stdout, a
    pipe, gets exactly the JSON of a run without a terminal, whose stderr has no spinner."""
    # No delay before the display: on a fast machine the path's work may end within 2 s.
    env = {**os.environ, "COLUMNS": "100", "TERM": "xterm", "SINGSCAN_PROGRESS_DELAY": "0"}
    env.pop("NO_COLOR", None)
    # 120 links: long enough that the search is cut at the floor budget of 14 points (as in
    # test_long_planar_path_text_says_cut), for half the CPU of check at 150 links.
    n = 120
    assert _budget(n) == 14 and 200_000 // (n * (n + 1)) < 14
    spec, traj = _long(tmp_path, n, q1=0.6)
    for argv, label in (
        (["check", spec, "--q", *["0.1"] * n, "--json"], "checking the pose"),
        (["path", spec, traj, "--json"], "checking the path"),
    ):
        code, out, err = _pty_run(argv, env, tmp_path / "out.json")
        plain = subprocess.run(
            [sys.executable, "-m", "singscan.cli", *map(str, argv)],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert code == plain.returncode == 0, err
        assert label in err and label not in plain.stderr
        assert "was cut after its budget" in plain.stderr  # the note is said either way
        assert "was cut after its budget" in err
        assert json.loads(out) == json.loads(plain.stdout)
