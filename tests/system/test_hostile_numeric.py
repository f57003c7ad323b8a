"""Issue 24, numeric defects: every one reproduced as a user types it, each answered by
one ``error:`` line (exit 2) or a correct result, never an internal error (exit 3)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from singscan.cli import main


def run(argv, capfd):
    with pytest.raises(SystemExit) as ex:
        main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return ex.value.code, out, err


def one_error_line(code, err, text):
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert text in lines[0], lines[0]


# --- defect 4: length scales far from the arm's reach --------------------------------------
@pytest.mark.parametrize("scale", ["1e-5", "1e-10", "1e-100", "1e-300", "1e4"])
@pytest.mark.parametrize("command", ["check", "sweep"])
def test_planar_length_scale_out_of_range_is_one_error_line(command, scale, capfd):
    """The 2R (reach 2) refuses a scale beyond three decades as the UR5 does: one line."""
    argv = [command, "planar_2r", "--length-scale", scale]
    argv += ["--q", "0.3", "1"] if command == "check" else ["--samples", "64"]
    code, _, err = run(argv, capfd)
    one_error_line(code, err, "too far from the arm's size")
    assert "0.002 … 2e+03" in err


@pytest.mark.parametrize("scale", ["2e-3", "0.05", "1", "1e3"])
def test_planar_length_scale_in_range_keeps_the_geometry(scale, capfd):
    """Within range the unit-free answers do not depend on the scale: at θ₂ = 1 the 2R's
    nearest singularity is θ₂ = 0, 1 rad away (a boundary), whatever ℓ."""
    code, out, err = run(
        ["check", "planar_2r", "--q", "0.3", "1", "--length-scale", scale, "--json"], capfd
    )
    assert code == 0, err
    near = json.loads(out)["clearance"]["nearest"]
    assert near["distance"] == pytest.approx(1.0, abs=1e-6)
    assert near["classification"] == "boundary"


def test_links_of_1e_200_say_the_size_is_out_of_range(tmp_path, capfd):
    """Links of 1e-200 m do move the task rows (by 1e-200 m): the message says the arm's
    size is out of range, not that the joints never move the task."""
    (tmp_path / "tiny.yaml").write_text("name: tiny\ntype: planar\nlinks: [1e-200, 1e-200]\n")
    code, _, err = run(["check", str(tmp_path / "tiny.yaml"), "--q", "0.3", "1"], capfd)
    one_error_line(code, err, "reach 2e-200")
    assert "never move" not in err


def test_a_small_arm_within_range_gets_its_reach_as_length_scale(tmp_path):
    """A 2R of 1 µm links: reach 2e-6 (not 0 from squared lengths underflowing)."""
    from singscan.model.loading import load_robot

    (tmp_path / "um.yaml").write_text("name: um\ntype: planar\nlinks: [1e-6, 1e-6]\n")
    assert load_robot(str(tmp_path / "um.yaml")).length_scale == pytest.approx(2e-6)


# --- defect 5: --tilt on a one-joint robot -------------------------------------------------
def test_tilt_on_a_one_joint_robot(tmp_path, capfd):
    """A one-joint arm about z with a tip 1 m out and task xyz: J = (-sin θ, cos θ, 0)ᵀ of
    norm 1, rank 1 everywhere: no family, and --tilt runs (it used to raise IndexError)."""
    (tmp_path / "one.yaml").write_text("name: one\ntype: planar\nlinks: [1.0]\n")
    code, out, err = run(
        ["sweep", str(tmp_path / "one.yaml"), "--tilt", "--samples", "64", "--json"], capfd
    )
    assert code == 0, err
    assert json.loads(out)["families"] == []


def test_joint_axis_of_a_one_joint_model():
    """structure._joint_axis on a one-joint model: its own z axis (a 6 x 1 Jacobian that
    Pinocchio hands back as a vector)."""
    from singscan.model.builders import planar_model
    from singscan.singular_set.structure import _joint_axis

    model = planar_model([1.0])
    assert np.allclose(np.abs(_joint_axis(model, 1)), [0, 0, 1])
    assert math.isclose(np.linalg.norm(_joint_axis(model, 1)), 1.0)


# --- defect 14: messages -------------------------------------------------------------------
def test_q_and_q_file_together_say_not_both(tmp_path, capfd):
    (tmp_path / "p.csv").write_text("0.3,1\n")
    code, _, err = run(
        ["check", "planar_2r", "--q-file", tmp_path / "p.csv", "--q", "0", "0"], capfd
    )
    one_error_line(code, err, "not both")


def test_explain_with_a_q_file_is_refused_not_ignored(tmp_path, capfd):
    (tmp_path / "p.csv").write_text("0.3,1\n")
    code, _, err = run(["check", "planar_2r", "--q-file", tmp_path / "p.csv", "--explain"], capfd)
    one_error_line(code, err, "--explain")


def test_one_moving_joint_is_singular(capfd):
    code, _, err = run(["check", "ur5", "--joints", "elbow_joint", "--q", "0", "0"], capfd)
    one_error_line(code, err, "has 1 moving joint (elbow_joint) but 2 q values were given")


def test_one_column_csv_for_two_joints_counts_in_the_singular(tmp_path, capfd):
    (tmp_path / "p.csv").write_text("0.3,1\n")
    code, _, err = run(
        ["check", "ur5", "--joints", "elbow_joint", "--q-file", tmp_path / "p.csv"], capfd
    )
    one_error_line(code, err, "has 1 moving joint (")


@pytest.mark.parametrize("sep", [" ", "  "])
def test_a_row_read_as_a_header_hints_at_the_separator(sep, tmp_path, capfd):
    (tmp_path / "p.csv").write_text(f"0.3{sep}1\n0.2{sep}0.5\n")
    code, _, err = run(["check", "planar_2r", "--q-file", tmp_path / "p.csv"], capfd)
    one_error_line(code, err, "separate the values of each row with commas")


def test_a_real_unknown_header_gets_no_separator_hint(tmp_path, capfd):
    (tmp_path / "p.csv").write_text("shoulder,elbow\n0.3,1\n")
    code, _, err = run(["check", "planar_2r", "--q-file", tmp_path / "p.csv"], capfd)
    one_error_line(code, err, "unknown joints shoulder, elbow")
    assert "commas" not in err


def test_margin_with_a_prismatic_joint_is_not_called_degrees(tmp_path, capfd):
    """An RP arm (revolute, then a prismatic joint along the rotated x): the certified
    radius mixes rad and length units, so the verdict may not read "1°"."""
    spec = "name: rp\ntype: dh\ndh:\n  - {a: 0.5, alpha: 0}\n  - {d: 0.2, joint: prismatic}\n"
    (tmp_path / "rp.yaml").write_text(spec)
    code, out, err = run(
        ["check", tmp_path / "rp.yaml", "--q", "0.3", "0.1", "--margin-deg", "1"], capfd
    )
    assert code in (0, 1), err
    text = " ".join(out.split())  # the console may wrap the line
    assert "margin 1°" not in text
    assert "margin 0.0175 (--margin-deg 1 as a unit-free joint distance" in text


# --- defect 10: a mimic last joint carries the end effector --------------------------------
MIMIC_URDF = """<robot name="mimic3">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="{ee}"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="{ee}"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j2" multiplier="-0.5" offset="0.3"/></joint>
</robot>
"""


@pytest.mark.parametrize("tip", ["ee", "link3"])
def test_mimic_last_joint_keeps_the_tip_as_end_effector(tip, tmp_path):
    """j3 (child ``tip``) mimics j2: θ3 = 0.3 - 0.5 θ2, no DOF of its own.  The tip sits at
    j3's origin p = R(θ1)(1, 0) + R(θ1+θ2)(0.5, 0) and turns by φ = θ1 + θ2 + θ3, so by hand
    J = [[-s1 - 0.5 s12, -0.5 s12], [c1 + 0.5 c12, 0.5 c12], 0, 0, 0, [1, 1 - 0.5]]
    (the frame before it, l2, would have a last row [1, 1]).  Pinocchio 4.1's
    ``buildModelFromUrdf(path, mimic=True)`` makes j3 a JointModelMimic (nv = 0) whose
    child frames hang on it; singscan must still pick ``tip``."""
    from singscan.model.loading import load_robot

    path = tmp_path / "m.urdf"
    path.write_text(MIMIC_URDF.format(ee=tip))
    # The full task: the rotation row shows the mimic's share (a planar arm's default
    # task is the in-plane one, x y, since every axis is parallel).
    robot = load_robot(str(path), task="full")
    assert robot.frame == tip and list(robot.joints) == ["j1", "j2"]
    assert robot.length_scale == pytest.approx(1.5)  # the reach to the tip, not to l2
    t1, t2 = 0.4, -1.1
    s1, c1, s12, c12 = math.sin(t1), math.cos(t1), math.sin(t1 + t2), math.cos(t1 + t2)
    expected = np.array(
        [
            [-s1 - 0.5 * s12, -0.5 * s12],
            [c1 + 0.5 * c12, 0.5 * c12],
            [0, 0],
            [0, 0],
            [0, 0],
            [1, 0.5],
        ]
    )
    np.testing.assert_allclose(
        robot.jacobian(np.array([t1, t2]), scaled=False), expected, atol=1e-12
    )


def test_mimic_last_joint_check_cli(tmp_path, capfd):
    path = tmp_path / "m.urdf"
    path.write_text(MIMIC_URDF.format(ee="ee"))
    code, out, err = run(["check", path, "--q", "0.4", "-1.1", "--json"], capfd)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["robot"]["frame"] == "ee"


# --- defect 8: check --q-file streams --------------------------------------------------------
def _pose_file(path, K, singular_every=7):
    rng = np.random.default_rng(3)
    Q = rng.uniform(-3.0, 3.0, size=(K, 2))
    Q[::singular_every, 1] = 0.0  # θ₂ = 0: the 2R's stretched singularity, exactly
    path.write_text(
        "joint1,joint2\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in Q) + "\n"
    )
    return Q


def test_q_file_json_streamed_equals_the_in_memory_document(tmp_path, capfd):
    from singscan.clearance.poses import check_poses
    from singscan.model.loading import load_robot

    robot_2r = load_robot("planar_2r")
    Q = _pose_file(tmp_path / "p.csv", 30)
    code, out, err = run(["check", "planar_2r", "--q-file", tmp_path / "p.csv", "--json"], capfd)
    assert code == 0, err
    doc = json.loads(out)
    assert doc == json.loads(json.dumps(check_poses(robot_2r, tmp_path / "p.csv").to_json()))
    # independent truth: the singular poses are exactly the rows with θ₂ = 0
    assert doc["counts"]["singular"] == int(np.sum(Q[:, 1] == 0.0)) == 5
    assert doc["min_certified_radius"] == 0.0 and doc["min_certified_radius_index"] == 0


def test_q_file_bad_last_row_writes_no_partial_document(tmp_path, capfd):
    _pose_file(tmp_path / "p.csv", 20)
    with (tmp_path / "p.csv").open("a") as fh:
        fh.write("0.1,x\n")
    code, out, err = run(["check", "planar_2r", "--q-file", tmp_path / "p.csv", "--json"], capfd)
    one_error_line(code, err, "'x' is not a number")
    assert out == ""


def test_iter_poses_is_lazy(tmp_path, robot_2r):
    """The results come one at a time: taking the first analyses one pose, not the file."""
    import singscan.clearance.poses as poses_mod

    _pose_file(tmp_path / "p.csv", 50)
    seen = []
    real = poses_mod.analyze

    def counting(*a, **k):
        seen.append(1)
        return real(*a, **k)

    poses_mod.analyze = counting
    try:
        _, results = poses_mod.iter_poses(robot_2r, tmp_path / "p.csv")
        first = next(results)
    finally:
        poses_mod.analyze = real
    assert first.index == 0 and len(seen) == 1


def test_q_file_text_of_more_than_one_table(tmp_path, capfd, monkeypatch):
    import singscan.clearance.poses as poses_mod

    monkeypatch.setattr(poses_mod, "TABLE_ROWS", 8)
    Q = _pose_file(tmp_path / "p.csv", 20)
    code, out, err = run(["check", "planar_2r", "--q-file", tmp_path / "p.csv"], capfd)
    assert code == 0, err
    text = " ".join(out.split())
    assert "poses 0–7 from" in text and "poses 8–15 from" in text and "poses 16–19 from" in text
    assert f"20 poses: {int(np.sum(Q[:, 1] == 0.0))} singular" in text


def test_activity_counter_draws_only_after_its_delay():
    import io

    from rich.console import Console

    from singscan._util.progress import activity

    buf = io.StringIO()
    con = Console(file=buf, force_terminal=True, width=80)
    with activity(True, "checking poses", "poses", con, delay=3600) as tick:
        assert tick is not None
        tick(5, 0)
    assert buf.getvalue() == ""  # a quick run prints nothing
    with activity(True, "checking poses", "poses", con, delay=0) as tick:
        assert tick is not None
        tick(5, 10)
    assert "checking poses" in buf.getvalue()
    with activity(False, "x", "y", con) as tick:
        assert tick is None


# --- defect 9: the nearest search has a budget that shrinks with the chain -----------------
def test_search_budget_scales_with_the_chain(ur5):
    from singscan.clearance.distance import DEFAULT_STARTS, MIN_ROUNDS, SEARCH_WORK, search_budget

    assert search_budget(ur5) == SEARCH_WORK // 42
    floor = MIN_ROUNDS * (DEFAULT_STARTS + 1)
    sizes = [search_budget(_planar(n)) for n in (3, 12, 60, 200)]
    assert sizes == sorted(sizes, reverse=True) and sizes[-1] == floor


def _planar(n):
    from singscan.model.builders import build_robot, planar_model

    return build_robot(planar_model([0.01] * n), name=f"planar-{n}")


def test_a_six_joint_search_is_not_cut(capfd):
    code, out, err = run(
        ["check", "ur5", "--q", "0.3", "-1", "1.2", "-0.7", "0.9", "0.4", "--json"], capfd
    )
    assert code == 0, err
    c = json.loads(out)["clearance"]
    assert c["search_cut"] is False and c["search_budget"] == 200_000 // 42
    assert "cut" not in err


def test_long_planar_chain_check_reports_the_cut(tmp_path, capfd):
    """60 links: the default budget (54 points of 61 Jacobians) cuts the search; the run
    ends, the JSON says so, stderr says so in one note, and the certified radius is kept."""
    n = 60
    (tmp_path / "long.yaml").write_text(
        "name: long\ntype: planar\nlinks: [" + ", ".join(["0.01"] * n) + "]\n"
    )
    q = ["0.1"] * n
    code, out, err = run(["check", tmp_path / "long.yaml", "--q", *q, "--json"], capfd)
    assert code == 0, err
    c = json.loads(out)["clearance"]
    assert c["search_cut"] is True and c["search_budget"] == 200_000 // (n * (n + 1))
    assert c["certified_radius"] > 0
    assert "search was cut after its budget of 54 points" in " ".join(err.split())


def test_a_cut_search_returns_a_singular_point_it_reached(robot_2r):
    """Cut in its slide, a search keeps the singular point it landed on: σ₂ of the 2R's
    Jacobian there (by hand: |ℓ1ℓ2 sin θ₂| / ℓ² unit-free) is ~0."""
    from singscan.classify.analysis import Settings
    from singscan.clearance.distance import nearest_singularity, nearest_within

    q = np.array([0.3, 1.0])
    full = nearest_singularity(robot_2r, q)
    same, cut = nearest_within(robot_2r, q, budget=None)
    assert not cut and same is not None and full is not None
    assert same.distance == full.distance
    for budget in (7, 30, 80):
        near, cut = nearest_within(robot_2r, q, Settings(), budget=budget)
        assert cut
        if near is not None:
            assert abs(math.sin(near.q[1])) < 1e-6  # on θ₂ = 0 or ±π
            assert near.distance >= full.distance - 1e-9


@pytest.mark.parametrize("budget", [0, -1, 1.5, True, "many"])
def test_a_bad_budget_names_its_parameter(robot_2r, budget):
    from singscan.clearance.distance import clearance
    from singscan.exceptions import SingscanError

    with pytest.raises(SingscanError, match="budget"):
        clearance(robot_2r, [0.3, 1.0], budget=budget)


# --- seeded bug (a): the radius from σ at the generic rank, not the smallest σ --------------
def test_rank_deficient_task_radius_uses_sigma_at_the_generic_rank(capfd):
    """planar_3r (links 1, 0.8, 0.5) with task x y z: the z row is zero, so the generic rank
    is 2 < min(m, n) = 3 and σ₃ = 0 everywhere.  At a regular pose the certificate uses σ₂
    of the unit-free Jacobian (own FK, numpy SVD) and the chain bound by hand: joint 1 is
    rotation-invariant (x y z about z), ρ = (1.3, 0.5) for joints 2, 3, ℓ = 2.3:
    M₂² = (1.3² + 1.3² + 0.5²)/ℓ², M₃² = 3·0.5²/ℓ², L = √(M₂² + M₃²)."""
    from singscan.classify.analysis import Settings
    from singscan.measures.metrics import RANK_FLOOR

    links, ell = np.array([1.0, 0.8, 0.5]), 2.3
    q = np.array([0.3, 0.8, -0.5])
    phi = np.cumsum(q)
    J = np.zeros((3, 3))
    for k in range(3):
        J[0, k] = -np.sum(links[k:] * np.sin(phi[k:]))
        J[1, k] = np.sum(links[k:] * np.cos(phi[k:]))
    s = np.linalg.svd(J / ell, compute_uv=False)
    assert s[2] < 1e-15 < 0.05 < s[1]
    L = math.sqrt(1.3**2 + 1.3**2 + 0.5**2 + 3 * 0.5**2) / ell
    tol = Settings().tol
    radius = (s[1] - tol * max(s[0], RANK_FLOOR)) / ((1 + tol) * L)
    argv = ["check", "planar_3r", "--task", "position", "--q", *map(str, q), "--json"]
    code, out, err = run(argv, capfd)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["generic_rank"] == 2 and doc["rank"] == 2
    c = doc["clearance"]
    assert c["sigma_min"] == pytest.approx(s[1], rel=1e-9)
    assert c["lipschitz"] == pytest.approx(L, rel=1e-12)
    # check's radius is the local one (singscan.clearance.local_radius), never below σ_rg/L.
    assert c["certified_radius"] >= radius * (1 - 1e-9) and radius > 0.1


def test_rank_deficient_task_radius_in_a_pose_file(tmp_path, capfd):
    """The same certificate through check --q-file (one more caller of radii)."""
    (tmp_path / "p.csv").write_text("0.3,0.8,-0.5\n")
    argv = ["check", "planar_3r", "--task", "position", "--q-file", tmp_path / "p.csv", "--json"]
    code, out, err = run(argv, capfd)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["min_certified_radius"] > 0.1
    assert doc["poses"][0]["clearance"]["sigma_min"] > 0.05


# --- seeded bug (b): fixed-joint values wrapped on a UR5 with ±2π limits --------------------
UR5_2PI = """name: ur5-2pi
type: example-robot-data
robot: ur5
frame: tool0
limits: [[-6.283185307179586, 6.283185307179586], [-6.283185307179586, 6.283185307179586],
  [-6.283185307179586, 6.283185307179586], [-6.283185307179586, 6.283185307179586],
  [-6.283185307179586, 6.283185307179586], [-6.283185307179586, 6.283185307179586]]
"""


def _wrap(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


def test_ur5_two_turn_limits_keep_elbow_zero_and_pi_apart(tmp_path, capfd):
    """Limits of ±2π, as in the real UR5 URDF: q₃ = 0 (arm stretched) and q₃ = ±π (folded)
    are two sets, whatever turn they are sampled on (q₃ = ±2π is q₃ = 0).  Every example
    of each family lies on its set (own wrap).  Its classes, by an independent IK
    (scipy least squares within the ±2π limits, tests/conftest.py): the interior example
    of each family reaches both sides of its lost direction (own SVD of a finite-
    difference Jacobian)."""
    from conftest import displaced_pose, fd_jacobian, ik_reaches
    from singscan.model.loading import load_robot

    path = tmp_path / "ur5_2pi.yaml"
    path.write_text(UR5_2PI)
    code, out, err = run(["sweep", path, "--samples", "4096", "--json"], capfd)
    assert code == 0, err
    fams = {}
    for f in json.loads(out)["families"]:
        fixed = [x for x in f["fixed"] if x["joint"] == "elbow_joint"]
        if fixed and len(f["fixed"]) == 1:
            v = _wrap(fixed[0]["value"])
            fams.setdefault("folded" if abs(abs(v) - math.pi) < 1e-6 else "stretched", []).append(f)
    assert sorted(fams) == ["folded", "stretched"]
    assert all(len(v) == 1 for v in fams.values()), "one family per set"
    robot = load_robot(str(path))
    for name, (f,) in fams.items():
        target = math.pi if name == "folded" else 0.0
        for q in f["examples"].values():
            assert abs(_wrap(q[2] - target)) < 1e-3, (name, q)
        assert "interior" in f["examples"], (name, f["classification"])
        q = np.array(f["examples"]["interior"])
        J = fd_jacobian(robot, q)
        J[:3] /= robot.length_scale
        U, s, _ = np.linalg.svd(J)
        assert s[-1] < 1e-6 * s[0]
        x = robot.placement(q)
        for sign in (1, -1):
            assert ik_reaches(robot, displaced_pose(robot, x, sign * U[:, -1], 2e-3), seed=2)
    assert fams["folded"][0]["classification"] == "interior"


# --- mutation survivors of radius.py (mutmut), killed by bounds derived by hand --------------
# planar_2r: ℓ1 = ℓ2 = 1, reach ℓ = 2; ρ₁ = 2, ρ₂ = 1 (distance from each axis to the tip).
def _L(**kw):
    from singscan.clearance.radius import lipschitz_bound
    from singscan.model.loading import load_robot

    return lipschitz_bound(load_robot("planar_2r", **kw))


def test_lipschitz_bound_planar_position_by_hand():
    """Task x y: joint 1 is invariant; M₂² = (ρ₂² + ρ₂²)/ℓ² (i = 1 upstream, i = 2 itself)."""
    assert _L() == pytest.approx(math.sqrt(2) * 1 / 2, rel=1e-12)


def test_lipschitz_bound_with_an_angular_row_about_the_axis():
    """Task x y wz: rotations about z keep wz, so joint 1 stays invariant and the angular
    row adds nothing to M₂ (∂z/∂q = 0 for parallel axes): L is that of x y."""
    assert _L(task=["x", "y", "wz"]) == pytest.approx(math.sqrt(2) / 2, rel=1e-12)


def test_lipschitz_bound_with_an_angular_row_off_the_axis():
    """Task x y wx: a turn about z mixes wx with wy, so joint 1 is not invariant, and its
    angular bound counts: M₁² = (ρ₁² + ρ₂²)/ℓ² + 1 (z₁ × z₂ bound 1 for column 2),
    M₂² = 2ρ₂²/ℓ²."""
    M1 = (2**2 + 1**2) / 4 + 1
    M2 = 2 * 1**2 / 4
    assert _L(task=["x", "y", "wx"]) == pytest.approx(math.sqrt(M1 + M2), rel=1e-12)


def test_lipschitz_bound_of_an_orientation_task_is_zero():
    """Task wx wy wz of a planar arm: every angular column is z, constant, and joint 1 is
    invariant: L = 0, so the radius is infinite, without a warning."""
    import warnings

    from singscan.clearance.radius import radii
    from singscan.model.loading import load_robot

    assert _L(task="orientation") == 0.0
    robot = load_robot("planar_2r", task="orientation")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert radii(robot, [[0.3, 1.0]], 1e-9, 1)[0] == math.inf


def test_lipschitz_bound_with_a_held_joint_in_the_chain():
    """planar_3r (1, 0.8, 0.5) moving joint2, joint3 only (joint1 held): ℓ = 0.8 + 0.5,
    joint 2 invariant, M₃² = 2·0.5²/ℓ²."""
    from singscan.clearance.radius import lipschitz_bound
    from singscan.model.loading import load_robot

    robot = load_robot("planar_3r", joints=["joint2", "joint3"])
    assert robot.length_scale == pytest.approx(1.3)
    assert lipschitz_bound(robot) == pytest.approx(math.sqrt(2 * 0.25) / 1.3, rel=1e-12)


def test_invariant_joint_is_the_first_of_the_chain_not_of_q():
    """planar_3r with q ordered joint3, joint2, joint1: the invariant joint is joint1
    (index 2 of q), and L does not depend on the order of q."""
    from singscan.clearance.radius import invariant_joint, lipschitz_bound
    from singscan.model.loading import load_robot

    robot = load_robot("planar_3r", joints=["joint3", "joint2", "joint1"])
    assert invariant_joint(robot) == 2
    assert lipschitz_bound(robot) == pytest.approx(
        lipschitz_bound(load_robot("planar_3r")), rel=1e-12
    )


TILTED = """<robot name="tilted">
  <link name="base"/><link name="l1"/><link name="ee"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="ee"/>
    <origin xyz="1 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def test_a_first_axis_off_the_task_axes_is_not_invariant(tmp_path):
    """Axes along (0, 0.6, 0.8) and task x y: a turn about that axis does not map the x y
    plane onto itself, so joint 1 changes singular values and keeps its bound."""
    from singscan.clearance.radius import invariant_joint
    from singscan.model.loading import load_robot

    (tmp_path / "t.urdf").write_text(TILTED)
    robot = load_robot(str(tmp_path / "t.urdf"), task=["x", "y"])
    assert invariant_joint(robot) is None
    full = load_robot(str(tmp_path / "t.urdf"), task="position")
    assert invariant_joint(full) == 0  # x y z: every rotation keeps the whole block


BRANCHED = """<robot name="branched">
  <link name="base"/><link name="l1"/><link name="ee"/><link name="side"/>
  <joint name="jb" type="revolute"><parent link="base"/><child link="side"/>
    <origin xyz="0 1 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="ee"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def test_a_moving_joint_off_the_chain_leaves_the_bound_alone(tmp_path):
    """jb turns a side branch and never the frame ee: its column is zero, it adds nothing to
    L, and listing it first in q changes nothing.  The ee chain: j1 at the base, j2 1 m out,
    ee at j2's origin; task x y, ℓ = 1 (the reach), ρ(j1) = 1, ρ(j2) = 0, so by hand
    M₁² = (ρ₁² + ρ₂²)/ℓ² = 1 and M₂² = 0 (turning j2 moves ee by ρ₂ = 0)."""
    from singscan.clearance.radius import lipschitz_bound, lipschitz_bounds
    from singscan.model.loading import load_robot

    (tmp_path / "b.urdf").write_text(BRANCHED)
    alone = load_robot(str(tmp_path / "b.urdf"), frame="ee", joints=["j1", "j2"], task=["x", "y"])
    both = load_robot(
        str(tmp_path / "b.urdf"), frame="ee", joints=["jb", "j1", "j2"], task=["x", "y"]
    )
    assert lipschitz_bounds(both)[0] == 0.0
    np.testing.assert_allclose(lipschitz_bounds(both)[1:], lipschitz_bounds(alone), rtol=1e-12)
    assert lipschitz_bound(both) == pytest.approx(lipschitz_bound(alone), rel=1e-12)
    np.testing.assert_allclose(lipschitz_bounds(alone), [1.0, 0.0], atol=1e-12)
