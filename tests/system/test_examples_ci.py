"""examples/ci really run: the gate script, the commands of the GitHub Actions
workflow, and the two sample trajectories (crossing → exit 1, clear → exit 0)."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import REPO, fd_jacobian, task_rows

CI = REPO / "examples" / "ci"
CROSSING = CI / "ur5_wrist_crossing.csv"
CLEAR = CI / "ur5_clear.csv"
BIN = Path(sys.executable).parent


def environment(**extra) -> dict:
    env = dict(os.environ)
    # The venv's singscan and python3 first, as `pip install singscan` would give.
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env["NO_COLOR"] = "1"
    env.setdefault("COLUMNS", "200")
    env.update(extra)
    return env


def sh(command: str, cwd: Path = REPO, **extra) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bash", "-c", command],
        capture_output=True,
        text=True,
        cwd=str(cwd),
        env=environment(**extra),
        timeout=120,
    )


def read_rows(path: Path) -> tuple[list[str], np.ndarray]:
    """The sample CSV read with the csv module alone (not singscan's reader)."""
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    rows = list(csv.reader(lines))
    return rows[0], np.array(rows[1:], dtype=float)


def fd_ratio(robot, q) -> float:
    J6 = fd_jacobian(robot, q)
    J6[:3] /= robot.length_scale
    s = np.linalg.svd(J6[task_rows(robot)], compute_uv=False)
    return float(s[-1] / s[0])


# ---------------------------------------------------------------------------
# The sample trajectories, checked without singscan's path code
# ---------------------------------------------------------------------------
def test_sample_trajectories_are_what_they_claim(ur5):
    header, cross = read_rows(CROSSING)
    assert header[0] == "time" and header[1:] == ur5.joints
    q_cross = cross[:, 1:]
    wrist2 = q_cross[:, 4]
    # Every waypoint regular (finite-difference Jacobian)...
    for q in q_cross:
        assert fd_ratio(ur5, q) > 1e-2
    # ... but wrist_2_joint changes sign on exactly one segment, so that straight
    # segment passes through wrist_2_joint = 0, the wrist singularity.
    assert list(np.flatnonzero(np.sign(wrist2[:-1]) != np.sign(wrist2[1:]))) == [1]

    header, clear = read_rows(CLEAR)
    assert header[1:] == ur5.joints
    q_clear = clear[:, 1:]
    assert np.all(q_clear[:, 4] >= 0.6)  # linear segments keep it ≥ 0.6
    # Stays clear of the 0.01 margin all along (independent dense check).
    for a, b in zip(q_clear[:-1], q_clear[1:]):
        for t in np.linspace(0.0, 1.0, 21):
            assert fd_ratio(ur5, a + t * (b - a)) > 0.02


# ---------------------------------------------------------------------------
# gate.sh
# ---------------------------------------------------------------------------
def test_gate_script_is_executable():
    assert os.access(CI / "gate.sh", os.X_OK)


def test_gate_crossing_fails_with_one_line():
    proc = sh(f"examples/ci/gate.sh ur5 {CROSSING.relative_to(REPO)}")
    assert proc.returncode == 1, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("FAIL ur5"), proc.stdout
    assert "1 singular" in lines[0] and "segment 1" in lines[0]


def test_gate_clear_passes():
    proc = sh(f"examples/ci/gate.sh ur5 {CLEAR.relative_to(REPO)} 0.01")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("PASS ur5"), proc.stdout
    assert "events: none" in lines[0]


def test_gate_margin_decides():
    # The clear path's lowest σ_min/σ_max is ≈ 0.0695 (> 0.02 everywhere above):
    # a margin of 0.1 must fail it.
    proc = sh(f"examples/ci/gate.sh ur5 {CLEAR} 0.1")
    assert proc.returncode == 1 and proc.stdout.startswith("FAIL"), proc.stdout


def test_gate_bad_input_exits_2():
    proc = sh("examples/ci/gate.sh ur5 no_such_file.csv")
    assert proc.returncode == 2
    assert proc.stdout == "" and proc.stderr.startswith("error:")
    proc = sh("examples/ci/gate.sh")
    assert proc.returncode == 2 and "usage" in proc.stderr


# ---------------------------------------------------------------------------
# The commands behind the workflow
# ---------------------------------------------------------------------------
def test_cli_gate_command_on_the_crossing():
    # The workflow's own command (run below on the clear trajectory, exit 0).
    proc = sh(f"singscan path ur5 {CROSSING} --fail-on singular --margin 0.01")
    assert proc.returncode == 1, proc.stderr
    assert "1 singular" in proc.stdout and "segment 1" in proc.stdout


@pytest.fixture(scope="module")
def workflow() -> dict:
    return yaml.safe_load((CI / "github-actions.yml").read_text())


def test_workflow_shape(workflow):
    triggers = workflow.get("on", workflow.get(True))  # YAML 1.1 reads `on` as True
    assert "push" in triggers and "pull_request" in triggers
    steps = workflow["jobs"]["gate"]["steps"]
    uses = [s.get("uses", "") for s in steps]
    assert any(u.startswith("actions/checkout@") for u in uses)
    assert any(u.startswith("actions/setup-python@") for u in uses)
    assert any("pip install singscan" in s.get("run", "") for s in steps)


def test_workflow_run_steps_really_run(workflow, tmp_path):
    """Every `run:` step that calls singscan or gate.sh, run as the runner would
    (bash, the workflow's env, from the repository root: here a copy)."""
    shutil.copytree(CI, tmp_path / "examples" / "ci")
    env = {k: str(v) for k, v in workflow.get("env", {}).items()}
    steps = [
        s["run"]
        for s in workflow["jobs"]["gate"]["steps"]
        if "run" in s and ("singscan path" in s["run"] or "gate.sh" in s["run"])
    ]
    assert any("gate.sh" in r for r in steps) and len(steps) >= 2
    for command in steps:
        proc = sh(command, cwd=tmp_path, **env)
        assert proc.returncode == 0, (command, proc.stdout, proc.stderr)
    report = tmp_path / "singscan-path.json"
    if report.exists():
        import json

        assert json.loads(report.read_text())["schema"] == "singscan.path/2"
