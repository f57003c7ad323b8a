"""`singscan path`: singularities crossed between waypoints, events, worst point,
ill-conditioned fraction, margins.

Expected values come from geometry: the 2R's det J = l1 l2 sin θ2 (singular
at θ2 = 0, fully stretched = boundary), its closed-form Jacobian, the UR5
wrist singularity at wrist_2_joint = 0 (wrist_1 and wrist_3 axes aligned),
linear interpolation along the straight segment, and finite-difference
Jacobians of the forward kinematics.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import fd_jacobian, planar_2r_jacobian, task_rows
from singscan import Settings, load_robot
from singscan.cli import main
from singscan.path.check import DEFAULT_STEP, NEAR_SINGULAR, SEARCH_TOL, check_path

# UR5 waypoints (robot joint order).  Segment 1 takes wrist_2_joint from 0.735
# to -0.5: it crosses 0 at t* = 0.735 / 1.235, and no waypoint is singular.
UR5_CROSSING = np.array(
    [
        [0.0, -1.6, 1.6, -1.2, 1.0, 0.0],
        [0.4, -1.3, 1.4, -1.0, 0.735, 0.2],
        [0.8, -1.1, 1.3, -0.9, -0.5, 0.4],
        [1.1, -1.2, 1.5, -1.1, -0.9, 0.5],
    ]
)
UR5_T_STAR = 0.735 / 1.235
UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def write_csv(path, header, rows):
    lines = [",".join(header)] if header else []
    lines += [",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def fd_ratio(robot, q) -> float:
    """σ_min/σ_max of the unit-free Jacobian, from finite differences of the FK."""
    J6 = fd_jacobian(robot, q)
    J6[:3] /= robot.length_scale
    s = np.linalg.svd(J6[task_rows(robot)], compute_uv=False)
    return float(s[-1] / s[0])


def ratio_2r(theta2: float) -> float:
    """σ_min/σ_max of the equal-link 2R (independent of θ1 and of the length scale)."""
    s = np.linalg.svd(planar_2r_jacobian([0.0, theta2], 1.0, 1.0), compute_uv=False)
    return float(s[1] / s[0])


# ---------------------------------------------------------------------------
# UR5: a wrist singularity crossed between two regular waypoints
# ---------------------------------------------------------------------------
def test_ur5_waypoints_are_regular_by_finite_differences(ur5):
    for q in UR5_CROSSING:
        assert fd_ratio(ur5, q) > 1e-2, q


@pytest.mark.parametrize("step", [DEFAULT_STEP, 0.5])
def test_ur5_wrist_crossing_found_between_waypoints(ur5, step):
    res = check_path(ur5, UR5_CROSSING, step=step)
    assert all(not w.analysis.singular for w in res.waypoints)
    singular = [e for e in res.events if e.kind == "singular"]
    assert len(singular) == 1
    e = singular[0]
    assert e.waypoint is None and e.segment == 1
    q = e.analysis.q
    assert abs(q[4]) <= SEARCH_TOL  # wrist_2_joint = 0
    # On the straight segment, at the parameter where wrist_2 crosses 0.
    assert abs(e.t - UR5_T_STAR) <= 2 * SEARCH_TOL / 1.235
    expected_q = UR5_CROSSING[1] + UR5_T_STAR * (UR5_CROSSING[2] - UR5_CROSSING[1])
    np.testing.assert_allclose(q, expected_q, atol=2 * SEARCH_TOL)
    assert fd_ratio(ur5, q) < 1e-6  # rank lost, independently
    assert e.analysis.rank == 5
    assert res.worst.s == pytest.approx(1 + UR5_T_STAR, abs=1e-8)
    assert "singular" in res.flags


def test_ur5_cli_fail_on_singular_exits_1(capsys, tmp_path):
    path = write_csv(tmp_path / "ur5.csv", UR5_JOINTS, UR5_CROSSING)
    code, out, _ = run(
        capsys, "path", "ur5", path, "--fail-on", "singular", "--json", "--waypoints"
    )
    assert code == 1
    j = json.loads(out)
    assert [e["kind"] for e in j["events"]] == ["singular"]
    assert j["events"][0]["segment"] == 1
    assert abs(j["events"][0]["q"][4]) <= SEARCH_TOL
    assert all(w["classification"] == "regular" for w in j["waypoints"])
    code, _, _ = run(capsys, "path", "ur5", path)  # no --fail-on: ran, exit 0
    assert code == 0


# ---------------------------------------------------------------------------
# Planar 2R (the default robot)
# ---------------------------------------------------------------------------
def test_2r_through_theta2_zero_is_a_boundary_event(capsys, tmp_path):
    # θ2 from 0.805 to -0.7: zero at t* = 0.805 / 1.505, between checked points.
    path = write_csv(tmp_path / "through.csv", ["joint1", "joint2"], [[0.3, 0.805], [0.3, -0.7]])
    code, out, _ = run(capsys, "path", path, "--json", "--fail-on", "singular", "--waypoints")
    assert code == 1
    j = json.loads(out)
    (e,) = j["events"]
    assert e["kind"] == "singular" and e["classification"] == "boundary"
    assert e["segment"] == 0 and e["t"] == pytest.approx(0.805 / 1.505, abs=1e-8)
    assert abs(e["q"][1]) <= SEARCH_TOL
    # Fully stretched: the tip at distance l1 + l2 = 2 along θ1.
    np.testing.assert_allclose(e["position"][:2], [2 * math.cos(0.3), 2 * math.sin(0.3)], atol=1e-8)
    assert [w["classification"] for w in j["waypoints"]] == ["regular", "regular"]


def test_2r_position_task_non_square_found_by_minimisation(robot_2r):
    # A 3-row task (z row identically zero) makes J non-square: no det sign to
    # follow, the crossing must come from minimising σ_min/σ_max.  A step larger
    # than the segments leaves a single interval per segment, so the second
    # crossing is found only through the Weyl screen, not as the worst point.
    r = load_robot(None, task="position")
    res = check_path(r, [[0.3, 0.805], [0.3, -0.7], [0.4, 0.9]], step=10.0)
    singular = [e for e in res.events if e.kind == "singular"]
    assert [e.segment for e in singular] == [0, 1]
    for e, t_star in zip(singular, (0.805 / 1.505, 0.7 / 1.6)):
        assert abs(e.analysis.q[1]) <= SEARCH_TOL
        assert e.t == pytest.approx(t_star, abs=1e-8)
    assert res.checked_points == 3


def test_2r_clear_path_no_event_exit_0(capsys, tmp_path, robot_2r):
    pts = [[0.0, 0.5], [1.0, 1.5], [-0.5, 2.5], [0.2, 1.0]]
    path = write_csv(tmp_path / "clear.csv", ["joint2", "joint1"], [[b, a] for a, b in pts])
    code, out, _ = run(
        capsys, "path", path, "--json", "--fail-on", "singular,ill-conditioned,gimbal-lock"
    )
    assert code == 0
    j = json.loads(out)
    assert j["events"] == [] and j["flags"] == []
    assert j["ill_conditioned_fraction"] == 0.0
    # The worst point: the lowest closed-form ratio over θ2 ∈ [0.5, 2.5] (θ2 is
    # linear along each segment, so the path covers exactly that range).
    grid = np.linspace(0.5, 2.5, 20001)
    expected = min(ratio_2r(t) for t in grid)
    assert j["min_ratio"] == pytest.approx(expected, rel=1e-6)
    assert j["worst"]["q"][1] == pytest.approx(0.5, abs=1e-6)
    code, _, _ = run(capsys, "path", path)
    assert code == 0


def test_2r_ill_conditioned_fraction(robot_2r):
    # θ1 fixed, θ2 from -1 to 1: ill-conditioned (κ > 100) where |θ2| < θc,
    # ratio_2r(θc) = 0.01; path length 2, so the fraction is θc.
    theta_c = brentq(lambda t: ratio_2r(t) - 0.01, 1e-6, 1.0)
    res = check_path(robot_2r, [[0.4, -1.0], [0.4, 1.0]])
    assert res.ill_conditioned_fraction == pytest.approx(theta_c, abs=1e-4)
    assert res.length == pytest.approx(2.0)
    kinds = [e.kind for e in res.events]
    assert kinds == ["singular"]


def test_2r_margin_and_near_singular(capsys, tmp_path):
    # On θ2 ∈ [0.5, 2.5] the lowest ratio is ratio_2r(0.5) ≈ 0.102.
    low = ratio_2r(0.5)
    path = write_csv(tmp_path / "clear.csv", None, [[0.0, 0.5], [1.0, 2.5]])
    code, out, _ = run(capsys, "path", path, "--margin", "0.2", "--json")
    assert code == 1
    j = json.loads(out)
    assert j["below_margin"] and j["settings"]["near_singular"] == 0.2
    (e,) = j["events"]
    assert e["kind"] == "near-singular" and e["waypoint"] == 0
    assert e["ratio"] == pytest.approx(low, rel=1e-9)
    code, out, _ = run(capsys, "path", path, "--margin", str(low * 0.9), "--json")
    assert code == 0 and json.loads(out)["events"] == []
    code, out, _ = run(capsys, "path", path, "--json")
    assert json.loads(out)["settings"]["near_singular"] == NEAR_SINGULAR


def test_near_singular_band_without_margin(robot_2r):
    # ratio_2r(θ2) ≈ |θ2| / 2.24 near 0: θ2 ∈ [1e-3, 0.5] dips to ≈ 4.5e-4 at its
    # start, below NEAR_SINGULAR = 1e-3 but not singular (tol = 1e-6).
    res = check_path(robot_2r, [[0.0, 1e-3], [0.0, 0.5]])
    (e,) = res.events
    assert e.kind == "near-singular" and e.waypoint == 0
    assert e.ratio == pytest.approx(ratio_2r(1e-3), rel=1e-9)


def test_gimbal_lock_event_between_waypoints(robot_2r):
    # XZY Euler angles of the 2R's Rz(θ1 + θ2): the middle angle is θ1 + θ2 and
    # det T = ±cos(θ1 + θ2), zero at θ1 + θ2 = π/2 (here θ1 = π/2 - 1).
    res = check_path(robot_2r, [[1.0, 1.0], [0.2, 1.0]], Settings(euler="XZY"))
    (e,) = [e for e in res.events if e.kind == "gimbal-lock"]
    assert e.analysis.euler.gimbal_lock and not e.analysis.singular
    # The rotation entry behind |det T| rounds to 1 within ~1e-8 rad of the lock.
    assert e.analysis.q.sum() == pytest.approx(math.pi / 2, abs=1e-7)
    assert e.t == pytest.approx((2.0 - math.pi / 2) / 0.8, abs=2e-7)
    assert "gimbal-lock" in res.flags


def test_separate_dips_are_separate_events(robot_2r):
    # θ2 crosses 0 on segment 0 and again on segment 2; segment 1 stays clear.
    res = check_path(robot_2r, [[0.0, 0.6], [0.0, -0.6], [0.5, -1.4], [0.5, 0.7]])
    singular = [e for e in res.events if e.kind == "singular"]
    assert [e.segment for e in singular] == [0, 2]
    assert singular[0].t == pytest.approx(0.5, abs=1e-8)
    assert singular[1].t == pytest.approx(1.4 / 2.1, abs=1e-8)
    for s in singular:
        assert s.analysis.classification.kind == "boundary"


def test_singular_waypoint_and_degenerate_paths(robot_2r):
    # A waypoint exactly at θ2 = 0 is the event itself.
    res = check_path(robot_2r, [[0.2, 0.7], [0.2, 0.0], [0.9, 0.7]])
    (e,) = [e for e in res.events if e.kind == "singular"]
    assert e.waypoint == 1 and e.segment is None and e.t is None
    # One waypoint, and a repeated waypoint (zero-length segment).
    one = check_path(robot_2r, [[0.2, 1.0]])
    assert one.events == [] and one.length == 0 and one.checked_points == 1
    rep = check_path(robot_2r, [[0.2, 1.0], [0.2, 1.0], [0.3, 1.2]])
    assert rep.events == [] and rep.length == pytest.approx(0.2)


def test_times_are_interpolated(capsys, tmp_path):
    path = write_csv(
        tmp_path / "timed.csv",
        ["time", "joint1", "joint2"],
        [[10.0, 0.3, 0.805], [13.0, 0.3, -0.7]],
    )
    code, out, _ = run(capsys, "path", path, "--json", "--waypoints")
    j = json.loads(out)
    assert j["events"][0]["time"] == pytest.approx(10.0 + 3.0 * 0.805 / 1.505, abs=1e-7)
    assert [w["time"] for w in j["waypoints"]] == [10.0, 13.0]


def test_rich_output_names_the_event(capsys, tmp_path):
    path = write_csv(tmp_path / "through.csv", None, [[0.3, 0.805], [0.3, -0.7]])
    code, out, _ = run(capsys, "path", path)
    assert code == 0
    assert "1 EVENT" in out and "singular" in out and "boundary" in out
    assert "segment 0" in out


# ---------------------------------------------------------------------------
# Streaming: blocks of checked points, summary, waypoints on request
# ---------------------------------------------------------------------------
def small_blocks(monkeypatch, size):
    import singscan.path.walk as walk_module
    from singscan.path.search import checked_blocks

    monkeypatch.setattr(
        walk_module, "checked_blocks", lambda line, step: checked_blocks(line, step, size)
    )


def test_checked_blocks_share_their_ends_and_cover_the_path(robot_2r):
    from singscan.path.search import Line, checked_blocks

    P = np.array([[0.0, 0.0], [0.0, 0.1], [0.35, 0.1], [0.35, 0.1]])
    line = Line(P, robot_2r.joint_scale)
    blocks = list(checked_blocks(line, 0.01, size=7))
    assert all(b.size <= 8 for b in blocks)
    assert all(a[-1] == b[0] for a, b in zip(blocks, blocks[1:]))
    S = np.concatenate([blocks[0]] + [b[1:] for b in blocks[1:]])
    # 10, 35 and 1 (a zero-length segment) equal intervals, waypoints included.
    expected = np.concatenate([[0.0], np.arange(1, 11) / 10, 1 + np.arange(1, 36) / 35, [3.0]])
    np.testing.assert_allclose(S, expected, atol=1e-15)


def test_small_blocks_find_the_same_events(monkeypatch, robot_2r):
    # θ2 swings ±0.5 about 0: each segment crosses the 2R singularity θ2 = 0
    # once, at its middle; waypoint 4 sits on it (a dip over a block boundary).
    theta2 = [0.5, -0.5, 0.5, -0.5, 0.0, 0.5, -0.5]
    P = np.array([[0.3 + 0.05 * k, t] for k, t in enumerate(theta2)])
    whole = check_path(robot_2r, P)
    small_blocks(monkeypatch, 50)  # 100 intervals per full segment: ends at waypoints
    split = check_path(robot_2r, P)
    small_blocks(monkeypatch, 13)  # boundaries everywhere
    split13 = check_path(robot_2r, P)
    for res in (whole, split, split13):
        assert [e.kind for e in res.events] == ["singular"] * 5
        s = [e.s for e in res.events]
        assert s == pytest.approx([0.5, 1.5, 2.5, 4.0, 5.5], abs=1e-8)
        assert s[3] == 4.0 and res.events[3].waypoint == 4
        assert res.waypoint_counts["singular"] == 1
        assert res.checked_points == whole.checked_points
        assert res.ill_conditioned_fraction == pytest.approx(whole.ill_conditioned_fraction)
        assert res.worst.ratio == pytest.approx(0.0, abs=1e-12)
    assert [e.s for e in split.events] == pytest.approx([e.s for e in whole.events], abs=1e-9)
    assert [e.s for e in split13.events] == pytest.approx([e.s for e in whole.events], abs=1e-9)


def test_streamed_json_equals_the_document(robot_2r):
    import io

    from singscan._util.json_safe import dumps
    from singscan.report import write_path_json

    P = np.array([[0.3, 0.805], [0.3, -0.7], [0.5, 0.2]])
    res = check_path(robot_2r, P, times=[0.0, 1.0, 2.0])
    for waypoints in (False, True):
        fh = io.StringIO()
        write_path_json(res, fh, waypoints)
        assert fh.getvalue() == dumps(res.to_json(waypoints)) + "\n"
        doc = json.loads(fh.getvalue())
        assert ("waypoints" in doc) is waypoints
    assert [w["index"] for w in doc["waypoints"]] == [0, 1, 2]
    # θ2 crosses 0 on both segments (no waypoint on it): two singular events.
    rows = {r["kind"]: r for r in doc["summary"]}
    assert rows["singular"]["events"] == 2 and rows["singular"]["waypoints"] == 0
    assert rows["singular"]["first_s"] == pytest.approx(0.805 / 1.505, abs=1e-8)
    assert rows["singular"]["last_s"] == pytest.approx(1 + 0.7 / 0.9, abs=1e-8)


def test_text_lists_waypoints_only_on_request(capsys, tmp_path):
    path = write_csv(tmp_path / "many.csv", None, [[0.3, 0.2 + 0.01 * k] for k in range(12)])

    def last_rows(out):  # rows of the waypoint table for waypoint 11
        return [line for line in out.splitlines() if line.strip().startswith("│ 11 ")]

    _, out, _ = run(capsys, "path", path)
    assert "summary" in out and last_rows(out) == []
    _, out, _ = run(capsys, "path", path, "--waypoints")
    assert len(last_rows(out)) == 1


@pytest.mark.parametrize("step", [1e-12, 1e-300, 5e-324])
def test_a_step_too_small_for_the_path_is_refused_however_small(step):
    """A 0.1 rad path at ``step`` would check 0.1 / step points: above the cap of
    1e8 for each of these.  1e-300 overflowed the count (0.1 / 1e-300 = 1e299 is
    no int64) and the check ran silently on a wrapped count; 5e-324 divides to inf."""
    from singscan.exceptions import OptionError

    robot = load_robot("ur5")
    Q = np.array([[0.0, -1.0, 1.0, 0.0, 0.5, 0.0], [0.1, -1.0, 1.0, 0.0, 0.6, 0.0]])
    with pytest.raises(OptionError, match="points along the path") as err:
        check_path(robot, Q, step=step)
    assert err.value.parameter == "step"
