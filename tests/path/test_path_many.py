"""`singscan path ROBOT a.csv b.csv …`: many trajectories in one process.

Each trajectory's entry must be what `singscan path ROBOT FILE --json` gives
for it alone, and the 2R facts decide the verdicts independently: a path
through θ2 = 0 is singular (det J = l1 l2 sin θ2), one with θ2 ∈ [0.5, 2.5]
is not and keeps a certified clearance above 0.
"""

from __future__ import annotations

import json

import pytest

from singscan.cli import main

CROSS = [[0.2, 0.8], [0.3, -0.6], [0.4, -0.9]]  # θ2 crosses 0 on segment 0
CLEAR = [[0.0, 0.5], [0.5, 1.5], [1.0, 2.5]]


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def write(path, rows):
    path.write_text("\n".join(",".join(repr(v) for v in row) for row in rows) + "\n")
    return path


@pytest.fixture()
def folder(tmp_path):
    d = tmp_path / "motions"
    d.mkdir()
    write(d / "a_cross.csv", CROSS)
    write(d / "b_clear.csv", CLEAR)
    (d / "notes.txt").write_text("not a trajectory\n")
    return d


def test_each_entry_is_the_single_file_result(capsys, folder, robot_2r):
    spec = "planar_2r"
    code, out, _ = run(
        capsys, "path", spec, folder / "a_cross.csv", folder / "b_clear.csv", "--json"
    )
    assert code == 0
    doc = json.loads(out)
    assert doc["schema"] == "singscan.paths/1"
    assert [t["status"] for t in doc["trajectories"]] == ["ok", "ok"]
    for entry in doc["trajectories"]:
        _, alone, _ = run(capsys, "path", spec, entry["source"], "--json")
        assert entry["result"] == json.loads(alone)
    cross, clear = (t["result"] for t in doc["trajectories"])
    assert cross["summary"][0]["events"] == 1 and cross["clearance"]["certified_radius"] == 0
    assert clear["events"] == [] and clear["clearance"]["certified_radius"] > 0
    assert doc["summary"]["events"]["singular"] == 1
    assert doc["summary"]["trajectories"] == doc["summary"]["ok"] == 2


def test_directory_glob_and_exit_codes(capsys, folder):
    # A directory: its .csv files (not notes.txt), sorted; --fail-on singular fails one.
    code, out, _ = run(capsys, "path", "planar_2r", folder, "--json", "--fail-on", "singular")
    assert code == 1
    doc = json.loads(out)
    assert [t["source"].rsplit("/", 1)[1] for t in doc["trajectories"]] == [
        "a_cross.csv",
        "b_clear.csv",
    ]
    assert [t["status"] for t in doc["trajectories"]] == ["failed", "ok"]
    # A glob naming one file (and the same file again): one entry, the many-form.
    code, out, _ = run(
        capsys, "path", "planar_2r", str(folder / "b_*.csv"), folder / "b_clear.csv", "--json"
    )
    assert code == 0 and len(json.loads(out)["trajectories"]) == 1
    # A bad file is reported and the others are still checked: exit 2.
    (folder / "c_bad.csv").write_text("0.1,abc\n")
    code, out, err = run(capsys, "path", "planar_2r", folder)
    assert code == 2
    assert err.count("error:") == 1 and "c_bad.csv" in err and "Traceback" not in err
    assert "3 trajectories: 2 ok, 0 failed, 1 could not be checked" in out


def test_bad_sources_are_one_error_line(capsys, tmp_path, folder):
    empty = tmp_path / "empty"
    empty.mkdir()
    for args in ([empty], [str(tmp_path / "none*.csv")], [folder, "--waypoints"]):
        code, _, err = run(capsys, "path", "planar_2r", *args)
        assert code == 2
        assert err.startswith("error:") and err.count("\n") == 1


def test_ur5_entries_analysed_together_are_the_single_results(tmp_path):
    # The events, worst points and nearest searches of every trajectory are
    # analysed together (one batch of probes, one round of searches for all):
    # each entry must still be the JSON of the trajectory checked alone.  The
    # wrist crosses wrist_2 = 0 (sin θ5 = 0: the UR5 Jacobian loses rank) in
    # some files and stays clear of it in others.
    import numpy as np

    from singscan import load_robot
    from singscan.path.check import check_path
    from singscan.path.many import check_paths
    from singscan.trajectory.waypoints import open_trajectory

    robot = load_robot("ur5")
    t = np.linspace(0.0, 1.0, 60)[:, None]
    base = np.array([0.3, -1.2, 1.4, -1.0, 0.0, 0.2])
    files = []
    for k, (w0, w1) in enumerate([(0.4, -0.3), (0.9, 1.3), (-0.5, 0.2), (1.1, 0.7)]):
        Q = base + 0.2 * np.sin(3 * t + k)
        Q[:, 4] = w0 + (w1 - w0) * t[:, 0]
        path = tmp_path / f"m{k}.csv"
        np.savetxt(path, Q, fmt="%.9f", delimiter=",")
        files.append(path)
    bad = tmp_path / "m2_bad.csv"
    bad.write_text("0.1,0.2,0.3,0.4,0.5,0.6\n0.1,oops,0.3,0.4,0.5,0.6\n")
    files.insert(2, bad)
    many = check_paths(robot, files, clearance_margin=0.02)
    assert [o.status for o in many.outcomes] == ["failed", "ok", "error", "failed", "ok"]
    for o, f in zip(many.outcomes, files):
        if o.result is None:
            assert o.error is not None and "line 2" in o.error
            continue
        alone = check_path(robot, open_trajectory(f, robot), clearance=True, clearance_margin=0.02)
        assert o.result.to_json() == alone.to_json()
    assert sum(many.events.values()) >= 2


def test_files_shared_among_helpers_give_one_process_results(capsys, tmp_path):
    """`--workers 2`: runs of 25 files go to forked helpers and come back in order;
    the JSON is byte for byte that of one process (the 2R facts: files whose θ2
    crosses 0 are singular, the others are not), errors included."""
    from singscan.engines.workers import start_method

    if start_method() != "fork":
        pytest.skip("helpers need fork")
    d = tmp_path / "many"
    d.mkdir()
    for k in range(60):
        write(d / f"m{k:02d}.csv", CROSS if k % 3 == 0 else CLEAR)
    (d / "m07.csv").write_text("0.1,0.2\n0.1,oops\n")
    one = run(capsys, "path", "planar_2r", d, "--json")
    two = run(capsys, "path", "planar_2r", d, "--json", "--workers", "2")
    assert one == two and one[0] == 2  # exit 2: one file could not be read
    doc = json.loads(one[1])
    assert doc["summary"]["trajectories"] == 60 and doc["summary"]["errors"] == 1
    assert doc["summary"]["events"]["singular"] == 20  # k = 0, 3, …, 57
    assert [t["source"] for t in doc["trajectories"]] == [str(f) for f in sorted(d.iterdir())]


def test_workers_must_be_positive(capsys, tmp_path):
    from singscan.exceptions import OptionError
    from singscan.model.loading import load_robot
    from singscan.path.many import check_paths

    with pytest.raises(OptionError, match="workers"):
        check_paths(load_robot("planar_2r"), [], workers=0)
    code, out, err = run(capsys, "path", "planar_2r", tmp_path, "--workers", "0")
    assert code == 2 and out == "" and err.startswith("error: --workers")


def test_an_interrupt_after_the_walks_keeps_the_events_the_paths_end_in(
    tmp_path, robot_2r, monkeypatch
):
    """2R paths whose last waypoint has θ2 = 0 (singular: det J = sin θ2): each ends in a
    dip, whose event is the last waypoint.  A Ctrl-C in the nearest searches, after every
    walk is done, cuts no path: each keeps that event, and its reached point is its end."""
    import singscan.path.many as many
    from singscan.classify.analysis import Settings

    files = [
        write(tmp_path / f"end_{i}.csv", [[0.1 * i, 0.6], [0.1 * i, 0.3], [0.1 * i, 0.0]])
        for i in range(2)
    ]
    job = many._Job(Settings(), 0.05, None, None, False, ())
    whole = many._check_here(robot_2r, files, job)
    kinds = [[(e.kind, e.waypoint) for e in o.result.events] for o in whole.outcomes]
    assert kinds == [[("singular", 2)], [("singular", 2)]] and not whole.interrupted

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(many, "_search_nearest", interrupted)
    cut = many._check_here(robot_2r, files, job)
    assert cut.interrupted
    assert [[(e.kind, e.waypoint) for e in o.result.events] for o in cut.outcomes] == kinds
    assert [o.result.reached for o in cut.outcomes] == [2.0, 2.0]
