"""Many poses in one call (`check --q-file`) and the clearance line of `check`."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from singscan.clearance.poses import check_poses
from singscan.report.schema import validate

THETA2 = [0.4, 0.0, -2.5, 1.2]


class Proc:
    def __init__(self, code, out, err):
        self.returncode, self.stdout, self.stderr = code, out, err


@pytest.fixture
def run(capsys, monkeypatch):
    """In-process `singscan` (fast); the installed entry point is tested once below."""
    from singscan.cli import main

    monkeypatch.setenv("COLUMNS", "200")

    def go(*args):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exc:
            main([str(a) for a in args])
        out, err = capsys.readouterr()
        return Proc(exc.value.code or 0, out, err)

    return go


def truth(t2: float) -> float:
    return min(abs(t2), math.pi - abs(t2))


@pytest.fixture
def pose_csv(tmp_path):
    path = tmp_path / "poses.csv"
    # Header in the other order: columns are matched by joint name.
    path.write_text("joint2,joint1\n" + "\n".join(f"{t2},{0.3 * k}" for k, t2 in enumerate(THETA2)))
    return path


def test_q_file_json_one_result_per_pose(cli, pose_csv):  # the installed command
    proc = cli("check", "--q-file", pose_csv, "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    validate(data)
    assert data["schema"] == "singscan.poses/1" and data["count"] == len(THETA2)
    assert [p["index"] for p in data["poses"]] == list(range(len(THETA2)))
    for k, (p, t2) in enumerate(zip(data["poses"], THETA2)):
        assert p["schema"] == "singscan.check/1"
        assert p["q"] == pytest.approx([0.3 * k, t2])
        assert p["singular"] == (t2 == 0.0)
        assert p["clearance"]["certified_radius"] <= truth(t2) + 1e-12
        assert p["clearance"]["searched"] is False
    assert data["flags"][0] == "singular" and data["counts"]["singular"] == 1
    assert data["min_certified_radius"] == 0.0 and data["min_certified_radius_index"] == 1


def test_q_file_fail_on_any_pose(run, pose_csv, tmp_path):
    assert run("check", "--q-file", pose_csv, "--fail-on", "singular").returncode == 1
    ok = tmp_path / "ok.yaml"
    ok.write_text("joint_names: [joint1, joint2]\npoints:\n  - [0.1, 0.5]\n  - [0.2, -1.0]\n")
    proc = run("check", "--q-file", ok, "--fail-on", "singular")
    assert proc.returncode == 0, proc.stderr
    assert "2 poses: no pose flagged" in proc.stdout


def test_q_file_nearest_and_degrees(run, tmp_path):
    path = tmp_path / "poses.json"
    path.write_text(json.dumps([[10.0, 30.0], [0.0, -150.0]]))
    data = json.loads(run("check", "--q-file", path, "--deg", "--nearest", "--json").stdout)
    for p, t2 in zip(data["poses"], (30.0, -150.0)):
        near = p["clearance"]["nearest"]
        assert near["distance_deg"] == pytest.approx(truth(math.radians(t2)) * 180 / math.pi)


def test_q_file_table(run, pose_csv):
    proc = run("check", "--q-file", pose_csv, "--nearest")
    assert proc.returncode == 0, proc.stderr
    assert "certified" in proc.stdout and "joint2 = ±π" in proc.stdout
    assert "smallest certified radius 0° at pose 1" in proc.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (("--q", "0", "0", "--q-file", "x.csv"), "not both"),
        ((), "one of --q (one pose) or --q-file"),
        (("--q-file", "missing.csv"), "trajectory file not found"),
    ],
)
def test_q_file_bad_input(run, args, message):
    proc = run("check", *args)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and message in proc.stderr
    assert proc.stderr.count("\n") == 1


def test_check_poses_api_matches_single_checks(robot_2r):
    from singscan.classify.analysis import analyze

    P = np.array([[0.1, 0.7], [1.0, math.pi], [-0.5, -0.2]])
    res = check_poses(robot_2r, P)
    for p, q in zip(res.poses, P):
        a = analyze(robot_2r, q)
        assert p.analysis.rank == a.rank and p.analysis.classification.kind == (
            a.classification.kind
        )
    assert res.closest().index == 1


def test_check_reports_clearance(run):
    proc = run("check", "--q", "0.3", "0.5")
    assert proc.returncode == 0, proc.stderr
    line = [ln for ln in proc.stdout.splitlines() if "(certified)" in ln][0]
    assert line.startswith("no singularity within") and "nearest found 28.6° away" in line
    data = json.loads(run("check", "--q", "0.3", "0.5", "--json").stdout)
    validate(data)
    assert data["clearance"]["nearest"]["distance"] == pytest.approx(0.5, abs=1e-6)
    assert data["clearance"]["nearest"]["family"] == "joint2 = 0.000"
    quick = json.loads(run("check", "--q", "0.3", "0.5", "--json", "--no-nearest").stdout)
    assert quick["clearance"]["nearest"] is None
    assert quick["clearance"]["certified_radius"] == data["clearance"]["certified_radius"]


def test_path_margin_deg(run, tmp_path):
    traj = tmp_path / "t.csv"
    traj.write_text("joint1,joint2\n0,30\n60,60\n")
    proc = run("path", traj, "--deg", "--margin-deg", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    validate(data)
    gap = data["clearance"]
    assert 3 < gap["certified_radius_deg"] <= 30 and gap["below_margin"] is False
    assert gap["nearest"]["distance_deg"] == pytest.approx(30, abs=1e-4)
    proc = run("path", traj, "--deg", "--margin-deg", "15")
    assert proc.returncode == 1
    assert "margin 15°: NOT CERTIFIED" in proc.stdout and "(certified)" in proc.stdout
    bad = run("path", traj, "--margin-deg", "-1")
    assert bad.returncode == 2 and "--margin-deg must be a positive" in bad.stderr


def test_new_schemas_are_self_contained():
    """Each schema validates on its own (no $ref to another file, no network); the
    copies of check.json's definitions they carry are kept verbatim."""
    from singscan.report.schema import available, load_schema

    check = load_schema("check")
    poses, path, servo = load_schema("poses"), load_schema("path"), load_schema("servo")
    assert poses["$defs"]["check"] == check
    assert poses["$defs"]["robot"] == servo["$defs"]["robot"] == check["$defs"]["robot"]
    assert path["$defs"]["nearest"] == check["$defs"]["nearest"]
    assert load_schema("info-limbs")["$defs"]["info"] == load_schema("info")
    assert load_schema("sweep-limbs")["$defs"]["sweep"] == load_schema("sweep")
    for name in available():
        refs = re.findall(r'"\$ref": "([^"]*)"', json.dumps(load_schema(name)))
        assert all(r.startswith("#") for r in refs), name


def test_a_plain_validator_needs_nothing_but_the_schema(run):
    # A CI consumer validates with jsonschema alone: no registry, no network.
    import jsonschema

    from singscan.report.schema import load_schema

    out = json.loads(run("info", "a1", "--json").stdout)
    jsonschema.Draft202012Validator(load_schema(out["schema"])).validate(out)


def test_check_margin_deg(run, tmp_path):
    # θ2 = 0.5: the Lipschitz radius σ_2/L = 9.05° by hand (L = √0.5 for the 2R) is a floor of
    # the certified radius; det J = ℓ1ℓ2 sin θ2, so the nearest singular configuration is
    # θ2 = 0, 0.5 rad = 28.65° away, a ceiling no certified radius may pass.
    from conftest import planar_2r_jacobian

    s = np.linalg.svd(planar_2r_jacobian([0.3, 0.5], 1.0, 1.0) / 2.0, compute_uv=False)
    radius_deg = math.degrees((s[1] - 1e-6 * max(s[0], 1.0)) / ((1 + 1e-6) * math.sqrt(0.5)))
    assert 8 < radius_deg < 10
    ok = run("check", "--q", "0.3", "0.5", "--no-nearest", "--margin-deg", radius_deg - 0.01)
    assert ok.returncode == 0 and "certified" in ok.stdout and "NOT" not in ok.stdout
    true_deg = math.degrees(0.5)
    bad = run("check", "--q", "0.3", "0.5", "--no-nearest", "--margin-deg", true_deg + 0.01)
    assert bad.returncode == 1 and "NOT CERTIFIED" in bad.stdout
    poses = tmp_path / "p.yaml"
    poses.write_text("- [0.3, 0.5]\n- [1.0, 1.5]\n")
    assert run("check", "--q-file", poses, "--margin-deg", "8").returncode == 0
    assert run("check", "--q-file", poses, "--margin-deg", true_deg + 0.01).returncode == 1
