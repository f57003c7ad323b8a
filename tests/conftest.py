"""Shared fixtures and independent reference computations for the singscan tests.

Everything here that produces an *expected* value is computed directly with
numpy / pinocchio (finite differences, closed-form kinematics), never with
singscan's own analysis code.
"""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

# In-process CLI runs print tables as wide as the subprocess ones (run_cli): rich reads
# COLUMNS once, when its console is made, which is whenever the first test imports the CLI.
os.environ.setdefault("COLUMNS", "200")

import singscan.cli  # noqa: E402
from singscan.model.loading import load_robot
from singscan.report.schema import validate

# The suite never reads or fills the user's cache: one fresh directory per run,
# inherited by the `singscan` subprocesses the tests start.
if "SINGSCAN_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["SINGSCAN_CACHE_DIR"] = tempfile.mkdtemp(prefix="singscan-test-cache-")
# Under pytest-xdist (`pytest -n 2`) each worker process inherits the controller's
# directory; a subdirectory per worker keeps every worker's cache as a serial run's.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["SINGSCAN_CACHE_DIR"] = os.path.join(
        os.environ["SINGSCAN_CACHE_DIR"], os.environ["PYTEST_XDIST_WORKER"]
    )

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
SINGSCAN = Path(sys.executable).with_name("singscan")

ROW_INDEX = {"x": 0, "y": 1, "z": 2, "wx": 3, "wy": 4, "wz": 5}

# PUMA 560 standard DH parameters (Corke), metres / radians.
PUMA_A2, PUMA_A3, PUMA_D3, PUMA_D4 = 0.4318, 0.0203, 0.15005, 0.4318
PUMA_DH = [  # (a, alpha, d, theta offset)
    (0.0, math.pi / 2, 0.0, 0.0),
    (PUMA_A2, 0.0, 0.0, 0.0),
    (PUMA_A3, -math.pi / 2, PUMA_D3, 0.0),
    (0.0, math.pi / 2, PUMA_D4, 0.0),
    (0.0, -math.pi / 2, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0),
]


# ---------------------------------------------------------------------------
# Spec writers
# ---------------------------------------------------------------------------
def write_planar_spec(directory: Path, links, name: str = "planar", **extra) -> Path:
    """A ``type: planar`` YAML spec with the given link lengths."""
    path = directory / f"{name}.yaml"
    lines = [
        f"name: {name}",
        "type: planar",
        "links: [" + ", ".join(repr(float(v)) for v in links) + "]",
    ]
    for key, value in extra.items():
        lines.append(f"{key}: {value}")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_dh_spec(directory: Path, rows, name: str = "dh", limits=None) -> Path:
    path = directory / f"{name}.yaml"
    text = [f"name: {name}", "type: dh", "dh:"]
    for a, alpha, d, theta in rows:
        text.append(f"  - {{a: {a!r}, alpha: {alpha!r}, d: {d!r}, theta: {theta!r}}}")
    if limits is not None:
        text.append("limits:")
        for lo, hi in limits:
            text.append(f"  - [{lo!r}, {hi!r}]")
    path.write_text("\n".join(text) + "\n")
    return path


# ---------------------------------------------------------------------------
# Independent kinematics
# ---------------------------------------------------------------------------
def fd_jacobian(robot, q, h: float = 1e-6) -> np.ndarray:
    """6 x n world-aligned Jacobian of ``robot.placement`` by central differences.

    Linear rows: d translation / dq_j; angular rows: log3(R(q+h e_j) R(q-h e_j)^T) / 2h.
    """
    q = np.asarray(q, dtype=float)
    n = q.size
    J = np.zeros((6, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        Mp = robot.placement(q + e)
        Mm = robot.placement(q - e)
        J[:3, j] = (Mp.translation - Mm.translation) / (2 * h)
        J[3:, j] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)
    return J


def task_rows(robot) -> list[int]:
    return [ROW_INDEX[r] for r in robot.task]


def planar_2r_fk(q, l1, l2) -> np.ndarray:
    t1, t2 = q
    return np.array(
        [l1 * math.cos(t1) + l2 * math.cos(t1 + t2), l1 * math.sin(t1) + l2 * math.sin(t1 + t2)]
    )


def planar_2r_jacobian(q, l1, l2) -> np.ndarray:
    t1, t2 = q
    s1, c1 = math.sin(t1), math.cos(t1)
    s12, c12 = math.sin(t1 + t2), math.cos(t1 + t2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def dh_matrix(a, alpha, d, theta) -> np.ndarray:
    """Standard DH homogeneous transform Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_fk(rows, q) -> list[np.ndarray]:
    """Frames 0..n of a standard-DH chain (list of 4x4), joint values added to theta."""
    T = np.eye(4)
    out = [T]
    for (a, alpha, d, theta), qi in zip(rows, q):
        T = T @ dh_matrix(a, alpha, d, theta + qi)
        out.append(T)
    return out


def puma_rho(t2, t3) -> float:
    """In-plane horizontal coordinate of the PUMA wrist centre (frame-1 x)."""
    return PUMA_A2 * math.cos(t2) + PUMA_A3 * math.cos(t2 + t3) - PUMA_D4 * math.sin(t2 + t3)


# ---------------------------------------------------------------------------
# Fixtures: loading costs time, so robots are loaded once per session.
# Tests must not rely on singscan's caches (derived data it keeps per robot).
# ---------------------------------------------------------------------------
@pytest.fixture(scope="session")
def robots_dir() -> Path:
    return ROBOTS


@pytest.fixture(scope="session")
def spec_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("specs")


@pytest.fixture(scope="session")
def planar_robot(spec_dir):
    """Factory: a planar robot with the given links, loaded from a tmp YAML (cached)."""
    cache: dict = {}

    def make(*links):
        key = tuple(float(v) for v in links)
        if key not in cache:
            name = "planar_" + "_".join(f"{v:g}".replace(".", "p") for v in key)
            cache[key] = load_robot(write_planar_spec(spec_dir, key, name=name))
        return cache[key]

    return make


@pytest.fixture(scope="session")
def robot_2r():
    return load_robot(ROBOTS / "planar_2r.yaml")


@pytest.fixture(scope="session")
def robot_2r_unequal():
    return load_robot(ROBOTS / "planar_2r_unequal.yaml")


@pytest.fixture(scope="session")
def robot_3r():
    return load_robot(ROBOTS / "planar_3r.yaml")


@pytest.fixture(scope="session")
def puma():
    return load_robot(ROBOTS / "puma560_dh.yaml")


@pytest.fixture(scope="session")
def puma_mm(spec_dir, puma):
    rows = [(1000 * a, alpha, 1000 * d, th) for a, alpha, d, th in PUMA_DH]
    path = write_dh_spec(spec_dir, rows, name="puma_mm", limits=puma.limits.tolist())
    return load_robot(path)


@pytest.fixture(scope="session")
def ur5():
    return load_robot(ROBOTS / "ur5.yaml")


@pytest.fixture(scope="session")
def panda():
    return load_robot(ROBOTS / "panda.yaml")


@pytest.fixture(scope="session")
def ur5_urdf_path() -> Path:
    from os.path import join

    from example_robot_data.robots_loader import ROBOTS as ERD
    from example_robot_data.robots_loader import getModelPath

    loader = ERD["ur5"]
    rel = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    path = Path(getModelPath(rel)) / rel
    assert path.is_file(), path
    return path


# ---------------------------------------------------------------------------
# Every JSON document the CLI prints in a test is checked against its schema
# ---------------------------------------------------------------------------
#: How many JSON outputs the check has validated this session (tests/_util/test_json_check.py).
JSON_CHECKED = {"documents": 0}


def strict_loads(text: str) -> Any:
    """``json.loads`` refusing the NaN / Infinity tokens Python would accept."""

    def refuse(token):
        raise AssertionError(f"non-standard JSON constant {token} in the output")

    return json.loads(text, parse_constant=refuse)


def check_output_json(argv, text: str) -> None:
    """Assert that what a ``--json`` run printed is one strict JSON document valid
    against the shipped schema its ``schema`` field names (no output: nothing to check)."""
    argv = [str(a) for a in argv]
    if "--json" not in argv or not text.strip():
        return
    where = "singscan " + " ".join(argv)
    try:
        doc = strict_loads(text)
    except ValueError as exc:
        raise AssertionError(f"{where}: --json output is not JSON ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("schema"), str):
        raise AssertionError(f"{where}: --json output has no 'schema' field")
    import jsonschema

    try:
        validate(doc)
    except jsonschema.ValidationError as exc:
        path = "/".join(map(str, exc.absolute_path))
        raise AssertionError(
            f"{where}: {doc['schema']} invalid at {path!r}: {exc.message}"
        ) from None
    JSON_CHECKED["documents"] += 1


class _Tee(io.TextIOBase):
    """Writes through to ``target`` and keeps a copy."""

    def __init__(self, target) -> None:
        self.target = target
        self.parts: list[str] = []

    def write(self, s) -> int:
        self.parts.append(s.decode(errors="replace") if isinstance(s, bytes) else s)
        return self.target.write(s)

    def flush(self) -> None:
        self.target.flush()

    def isatty(self) -> bool:
        return self.target.isatty()

    def __getattr__(self, name):
        return getattr(self.target, name)


_REAL_MAIN = singscan.cli.main


def checked_main(argv=None) -> None:
    """``singscan.cli.main`` with its stdout checked by :func:`check_output_json`."""
    tee = _Tee(sys.stdout)
    sys.stdout = tee
    try:
        _REAL_MAIN(argv)
    finally:
        sys.stdout = tee.target
        check_output_json(sys.argv[1:] if argv is None else argv, "".join(tee.parts))


# Installed before any test module runs `from singscan.cli import main`.
singscan.cli.main = checked_main  # type: ignore[assignment]

_REAL_RUN = subprocess.run


def _is_singscan(cmd) -> bool:
    if isinstance(cmd, (str, bytes)) or not cmd:
        return False
    parts = [str(c) for c in cmd]
    return Path(parts[0]).name == "singscan" or "singscan.cli" in parts[:3]


def checked_run(cmd, *args, **kwargs):
    """``subprocess.run`` checking the stdout of singscan ``--json`` runs."""
    proc = _REAL_RUN(cmd, *args, **kwargs)
    if _is_singscan(cmd) and isinstance(proc.stdout, (str, bytes)):
        out = proc.stdout.decode() if isinstance(proc.stdout, bytes) else proc.stdout
        parts = [str(c) for c in cmd]
        start = 3 if "singscan.cli" in parts[:3] else 1
        check_output_json(parts[start:], out)
    return proc


subprocess.run = checked_run


# ---------------------------------------------------------------------------
# Running the CLI as a user would
# ---------------------------------------------------------------------------
def run_cli(*args, cwd: Path | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.setdefault("COLUMNS", "200")
    env["NO_COLOR"] = "1"
    return subprocess.run(
        [str(SINGSCAN), *map(str, args)],
        capture_output=True,
        text=True,
        cwd=str(cwd or REPO),
        timeout=timeout,
        env=env,
    )


@pytest.fixture(scope="session")
def cli():
    assert SINGSCAN.is_file(), f"singscan entry point not found next to {sys.executable}"
    return run_cli


# ---------------------------------------------------------------------------
# Special configurations found by root finding on independent geometry
# ---------------------------------------------------------------------------
UR5_BASE_Q = np.array([0.3, -1.0, 1.2, -0.7, 0.9, 0.4])


def roots_on_grid(f, lo, hi, count=361, xtol=1e-15):
    """All sign changes of ``f`` on a grid, refined with brentq."""
    from scipy.optimize import brentq

    grid = np.linspace(lo, hi, count)
    values = [f(x) for x in grid]
    return [
        brentq(f, grid[i], grid[i + 1], xtol=xtol)
        for i in range(count - 1)
        if values[i] * values[i + 1] < 0
    ]


def with_joint(q, k, value):
    out = np.array(q, dtype=float)
    out[k] = value
    return out


@pytest.fixture(scope="session")
def ur5_gimbal_q(ur5):
    """A regular UR5 configuration whose tool ZYX pitch is +pi/2 (R[2,0] = -1).

    Step 1: wrist_1 so that the tool z axis (= the wrist_3 axis) is horizontal.
    Step 2: wrist_3, which turns the tool x axis in the vertical plane normal to
    that axis, so that the tool y axis is horizontal, i.e. x vertical (down).
    """

    def R(q):
        return ur5.placement(q).rotation

    t4 = roots_on_grid(lambda t: R(with_joint(UR5_BASE_Q, 3, t))[2, 2], -math.pi, math.pi)[0]
    q1 = with_joint(UR5_BASE_Q, 3, t4)
    for t6 in roots_on_grid(lambda t: R(with_joint(q1, 5, t))[2, 1], -math.pi, math.pi):
        q = with_joint(q1, 5, t6)
        if R(q)[2, 0] < 0:
            break
    else:  # pragma: no cover - geometry guarantees a root with x pointing down
        raise AssertionError("no gimbal-lock configuration found")
    assert R(q)[2, 0] == pytest.approx(-1.0, abs=1e-12)
    # Well conditioned: the physical 6x6 Jacobian (straight from pinocchio) is far from rank loss.
    data = ur5.model.createData()
    J = pin.computeFrameJacobian(
        ur5.model, data, ur5.to_pinocchio(q), ur5.frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    assert np.linalg.svd(J, compute_uv=False)[-1] > 0.05
    return q


def ik_reaches(
    robot, target: pin.SE3, seed: int = 0, starts: int = 60, accept: float = 1e-9
) -> bool:
    """Independent IK (scipy least squares within the joint limits, random starts):
    True when some configuration puts the frame on ``target`` (task rows only)."""
    from scipy.optimize import least_squares

    rows = task_rows(robot)
    L = robot.length_scale
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]

    def residual(q):
        M = robot.placement(q)
        e = np.concatenate(
            [(M.translation - target.translation) / L, pin.log3(M.rotation @ target.rotation.T)]
        )
        return e[rows]

    rng = np.random.default_rng(seed)
    for _ in range(starts):
        q0 = lo + (hi - lo) * rng.random(robot.n)
        sol = least_squares(residual, q0, bounds=(lo, hi), xtol=1e-14, ftol=1e-14, gtol=1e-14)
        if np.linalg.norm(sol.fun) < accept:
            return True
    return False


def displaced_pose(robot, pose: pin.SE3, u_task: np.ndarray, eps: float) -> pin.SE3:
    """``pose`` moved by ``eps * u`` in unit-free task coordinates (linear part x length scale)."""
    d6 = np.zeros(6)
    d6[task_rows(robot)] = eps * np.asarray(u_task)
    return pin.SE3(pin.exp3(d6[3:]) @ pose.rotation, pose.translation + d6[:3] * robot.length_scale)


# A Stanford-arm-like DH chain with a prismatic third joint (metres).
STANFORD = """name: stanford
type: dh
dh:
  - {a: 0.0, alpha: -1.5707963267948966, d: 0.412, theta: 0.0}
  - {a: 0.0, alpha: 1.5707963267948966, d: 0.154, theta: 0.0}
  - {a: 0.0, alpha: 0.0, d: 0.0, theta: 0.0, joint: prismatic}
  - {a: 0.0, alpha: -1.5707963267948966, d: 0.0, theta: 0.0}
  - {a: 0.0, alpha: 1.5707963267948966, d: 0.0, theta: 0.0}
  - {a: 0.0, alpha: 0.0, d: 0.263, theta: 0.0}
limits:
  - [-3.14, 3.14]
  - [-3.14, 3.14]
  - [0.2, 0.9]
  - [-3.14, 3.14]
  - [-3.14, 3.14]
  - [-3.14, 3.14]
"""


@pytest.fixture(scope="session")
def stanford(tmp_path_factory):
    path = tmp_path_factory.mktemp("specs") / "stanford.yaml"
    path.write_text(STANFORD)
    return load_robot(path)
