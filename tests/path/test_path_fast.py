"""The batched path check against its per-point reference route.

``check_path(..., per_point=True)`` reads a CSV file cell by cell, searches
every flagged interval without the batched screens, takes every clearance
radius from Pinocchio and classifies the events one at a time: the route
before the batched shortcuts.  The default route must give the same JSON,
byte for byte, on trajectories that cross singularities between waypoints,
pass near them, and lock the Euler angles.  Independently of singscan's
analysis, each crossing is checked where geometry puts it: the 2R at
θ2 = 0 (det J = l1 l2 sin θ2), the UR5 wrist at wrist_2 = 0 and elbow at
elbow = 0 (sin θ5 = 0, sin θ3 = 0 make its Jacobian lose rank), located by
linear interpolation of the joint that crosses.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from singscan import Settings
from singscan.path.check import check_path
from singscan.report import write_path_json
from singscan.trajectory.waypoints import open_trajectory

UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]


def both(robot, points, settings=None, margin=None, clearance_margin=None) -> list[str]:
    """JSON of the default route and of the per-point route."""
    out = []
    for per_point in (False, True):
        res = check_path(
            robot,
            points,
            settings,
            margin=margin,
            clearance=True,
            clearance_margin=clearance_margin,
            per_point=per_point,
        )
        buf = io.StringIO()
        write_path_json(res, buf, False)
        out.append(buf.getvalue())
    return out


def smooth(start, stop, count, wobble=0.0):
    """``count`` waypoints from ``start`` to ``stop`` with a sine wobble on every joint."""
    t = np.linspace(0.0, 1.0, count)[:, None]
    start, stop = np.asarray(start, float), np.asarray(stop, float)
    return start + t * (stop - start) + wobble * np.sin(7.0 * np.pi * t)


def crossings(points, joint):
    """Path parameters where ``points[:, joint]`` changes sign, by linear interpolation."""
    x = points[:, joint]
    out = []
    for i in np.flatnonzero(x[:-1] * x[1:] < 0):
        out.append(i + x[i] / (x[i] - x[i + 1]))
    return out


def events(text, kind="singular"):
    return [e for e in json.loads(text)["events"] if e["kind"] == kind]


def test_2r_crossings_and_near_misses_match(robot_2r):
    # θ2 goes +0.6 → -0.6 → +0.0004 → -0.5: two crossings, then a near miss
    # down to 4e-4 (near-singular, not singular), then a third crossing.
    P = np.concatenate(
        [
            smooth([0.1, 0.6], [0.4, -0.6], 40),
            smooth([0.4, -0.6], [0.5, 0.7], 40)[1:],
            smooth([0.5, 0.7], [0.6, 4e-4], 30)[1:],
            smooth([0.6, 4e-4], [0.8, 0.6], 30)[1:],
            smooth([0.8, 0.6], [0.9, -0.5], 25)[1:],
        ]
    )
    fast, ref = both(robot_2r, P, clearance_margin=0.01)
    assert fast == ref
    found = [e["s"] for e in events(fast)]
    truth = crossings(P, 1)
    assert len(found) == len(truth) == 3
    # θ2 is linear on each segment, so the crossing is at its interpolated zero.
    assert np.allclose(found, truth, atol=1e-7)
    near = events(fast, "near-singular")
    assert len(near) == 1 and abs(near[0]["q"][1] - 4e-4) < 1e-9


def test_2r_gimbal_lock_matches(robot_2r):
    # XZY: the middle angle is θ1 + θ2, locked at ±π/2.
    P = smooth([1.0, 1.0], [0.2, 1.0], 50)
    fast, ref = both(robot_2r, P, Settings(euler="XZY"))
    assert fast == ref
    (g,) = events(fast, "gimbal-lock")
    assert abs(g["q"][0] + g["q"][1] - np.pi / 2) < 1e-7


@pytest.mark.parametrize(
    ("start", "stop", "joint"),
    [
        ([0.0, -1.6, 1.6, -1.2, 0.8, 0.0], [0.9, -1.0, 1.2, -0.8, -0.7, 0.6], 4),  # wrist
        ([0.2, -1.4, 0.5, -1.0, 1.0, 0.3], [0.7, -1.0, -0.6, -0.7, 1.2, 0.9], 2),  # elbow
    ],
)
def test_ur5_crossings_match(ur5, start, stop, joint):
    P = smooth(start, stop, 300, wobble=0.05)
    fast, ref = both(ur5, P, clearance_margin=0.02)
    assert fast == ref
    found = [e["s"] for e in events(fast)]
    truth = crossings(P, joint)
    assert len(found) == len(truth) >= 1
    assert np.allclose(found, truth, atol=1e-6)
    assert json.loads(fast)["clearance"]["certified_radius"] == 0.0


def test_ur5_near_miss_and_clear_path_match(ur5):
    # wrist_2 comes down to 2e-3 and goes back up: no crossing, a certified clearance > 0.
    P = np.concatenate(
        [
            smooth([0.0, -1.5, 1.5, -1.2, 0.8, 0.0], [0.3, -1.3, 1.4, -1.0, 2e-3, 0.2], 200),
            smooth([0.3, -1.3, 1.4, -1.0, 2e-3, 0.2], [0.6, -1.1, 1.3, -0.9, 0.9, 0.5], 200)[1:],
        ]
    )
    fast, ref = both(ur5, P, clearance_margin=0.05)
    assert fast == ref
    data = json.loads(fast)
    assert not events(fast)
    gap = data["clearance"]
    # wrist_2 = 0 is singular, so no certified radius exceeds the distance to it.
    assert 0.0 < gap["certified_radius"] <= 2e-3 + 1e-12
    assert gap["below_margin"]


def test_csv_fast_reader_matches_the_exact_one(ur5, tmp_path):
    # Comments, blank lines, a time column and degrees: the fast reader takes
    # them; a quoted cell sends the rest of the file to the exact reader.
    P = smooth([0.0, -1.6, 1.6, -1.2, 0.8, 0.0], [0.9, -1.0, 1.2, -0.8, -0.7, 0.6], 9000)
    lines = ["# a comment", "time," + ",".join(UR5_JOINTS)]
    for k, row in enumerate(np.degrees(P)):
        lines.append(f"{0.001 * k:.3f}," + ",".join(f"{v:.9f}" for v in row))
        if k % 1000 == 7:
            lines += ["", "  # another"]
    path = tmp_path / "t.csv"
    path.write_text("\n".join(lines) + "\n")
    quoted = tmp_path / "q.csv"
    head, rest = lines[6000].split(",", 1)
    lines[6000] = f'"{head}",{rest}'
    quoted.write_text("\n".join(lines) + "\n")
    for p in (path, quoted):
        traj = open_trajectory(p, ur5, True)
        fast, exact = list(traj.blocks()), list(traj.exact_blocks())
        assert [b.start for b in fast] == [b.start for b in exact]
        for a, b in zip(fast, exact):
            assert np.array_equal(a.points, b.points) and np.array_equal(a.times, b.times)
    assert np.allclose(np.concatenate([b.points for b in fast]), P, atol=1e-9)


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("0.005,1,2,3,4,5,1_0", None),  # float() takes 1_0, loadtxt does not
        ("0.005,1,2,3,4,5,nan", "line"),
        ("0.005,1,2,3,4,5", "ragged rows"),
        ("0.001,1,2,3,4,5,6", "time goes backwards"),
    ],
)
def test_csv_bad_rows_found_as_by_the_exact_reader(ur5, tmp_path, row, message):
    from singscan.exceptions import TrajectoryError

    lines = ["time," + ",".join(UR5_JOINTS)]
    lines += [f"{0.001 * k:.3f},0.1,-1,1,-1,0.5,0.2" for k in range(5)]
    lines.append(row)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    traj = open_trajectory(path, ur5, False)
    if message is None:
        assert np.array_equal(
            np.concatenate([b.points for b in traj.blocks()]),
            np.concatenate([b.points for b in traj.exact_blocks()]),
        )
        return
    with pytest.raises(TrajectoryError) as fast:
        list(traj.blocks())
    with pytest.raises(TrajectoryError) as exact:
        list(traj.exact_blocks())
    assert str(fast.value) == str(exact.value)
    assert message in str(fast.value) and "line 7" in str(fast.value)


def test_the_bounded_minimiser_is_scipys_bit_for_bit():
    # singscan's port of scipy's bounded Brent (no scipy.optimize import on a
    # path that crosses nothing) must take the same steps: the same x, to the bit.
    from scipy.optimize import minimize_scalar

    from singscan.path.search import minimize_bounded

    rng = np.random.default_rng(5)
    funcs = [
        lambda x: (x - 0.3) ** 2,
        lambda x: abs(x + 1e-7),
        lambda x: np.cos(3 * x) + 0.1 * x,
        lambda x: 1.0,  # flat: golden steps only
        lambda x: -x,  # minimum at the bound
        lambda x: float(np.sin(x) ** 2 * np.exp(x)),
    ]
    for f in funcs:
        for _ in range(20):
            lo = float(rng.uniform(-2, 0))
            hi = lo + float(rng.uniform(1e-9, 3))
            xatol = float(10.0 ** rng.uniform(-12, -3))
            want = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
            assert minimize_bounded(f, lo, hi, xatol) == float(want.x)


def test_the_root_finder_is_scipys_brentq_bit_for_bit():
    # The port of scipy's brentq (no scipy.optimize import on a path whose det J changes
    # sign) must take the same steps: the same root, to the bit, and the same refusals.
    from scipy.optimize import brentq

    from singscan.path.brent import find_root

    rng = np.random.default_rng(8)
    funcs = [
        lambda x: x - 0.3,
        lambda x: (x - 0.1) ** 3,  # a triple root: many bisections
        lambda x: math.tanh(50 * (x + 0.2)),  # steep
        lambda x: math.sin(7 * x) + 0.3,
        lambda x: x * abs(x) - 1e-10,  # a root at 1e-5, flat there
        lambda x: math.copysign(1.0, x - 0.05),  # a jump: bisection only
        lambda x: 1e-110 * (x**3 - 0.2),  # tiny values: the extrapolation divides by 0
    ]
    for f in funcs:
        for _ in range(40):
            lo = float(rng.uniform(-2, 0))
            hi = float(rng.uniform(0, 2))
            xtol = float(10.0 ** rng.uniform(-14, -3))
            try:
                want = brentq(f, lo, hi, xtol=xtol)
            except (ValueError, RuntimeError) as exc:
                with pytest.raises(type(exc)):
                    find_root(f, lo, hi, xtol)
                continue
            assert find_root(f, lo, hi, xtol) == want
    # A root at an end is that end; no sign change and a NaN are refused, as scipy refuses.
    assert find_root(lambda x: x, 0.0, 1.0, 1e-12) == 0.0
    with pytest.raises(ValueError):
        find_root(lambda x: x * x + 1, -1.0, 1.0, 1e-12)
    with pytest.raises(ValueError):
        find_root(lambda x: math.nan, -1.0, 1.0, 1e-12)
    for bad in ({"xtol": 0.0}, {"xtol": 1e-12, "rtol": 1e-17}, {"xtol": 1e-12, "maxiter": -1}):
        with pytest.raises(ValueError):
            brentq(lambda x: x, -1.0, 1.0, **bad)
        with pytest.raises(ValueError):
            find_root(lambda x: x, -1.0, 1.0, **bad)
