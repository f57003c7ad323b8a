"""MoveIt Servo, exactly: singscan's κ and scaling against an independent
re-implementation of moveit_servo's ``velocityScalingFactorForSingularity``
(2.15.0, ``src/utils/common.cpp``), written here from the published source;
the shares of joint space by our own Monte Carlo; the thresholds against an
independent estimate on an arm whose singular sets are coordinate planes.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
import yaml

import singscan.clearance.servo as servo_mod
from conftest import dh_fk, strict_loads, write_dh_spec
from singscan.clearance.servo import (
    servo_condition_numbers,
    servo_thresholds,
    servo_velocity_scale,
)
from singscan.exceptions import OptionError
from singscan.model.loading import load_robot

# A 4-joint arm: a base yaw, then three parallel pitch joints (a planar arm on a turntable).
ARM4 = [(0.0, math.pi / 2, 0.3, 0.0), (0.4, 0.0, 0.0, 0.0), (0.35, 0.0, 0.0, 0.0), (0.1, 0, 0, 0)]


# -- the independent truth ---------------------------------------------------
def dh_jacobian(q) -> np.ndarray:
    """6 x 4 world Jacobian of ARM4's last frame: column i = [z_i x (p_n - p_i); z_i]."""
    frames = dh_fk(ARM4, q)
    p_n = frames[-1][:3, 3]
    cols = []
    for T in frames[:-1]:
        z, p = T[:3, 2], T[:3, 3]
        cols.append(np.r_[np.cross(z, p_n - p), z])
    return np.array(cols).T


def ur5_jacobian_fn(ur5_urdf_path):
    model = pin.buildModelFromUrdf(str(ur5_urdf_path))
    data = model.createData()
    fid = model.getFrameId("tool0")

    def jac(q):
        return pin.computeFrameJacobian(model, data, np.asarray(q), fid, pin.LOCAL_WORLD_ALIGNED)

    return jac


def reference_servo_scale(jac, q, command, lower, hard_stop, leaving, step=0.01):
    """Servo's singularity scaling, re-derived from its published description.

    SVD of the 6 x n Jacobian; κ = first / last singular value used (index
    min(6, n), the PR #3750 reading for n < 6); the last left singular vector
    is the direction towards the singularity, its sign fixed by a trial step
    through the pseudoinverse (κ must grow along it); a command with a positive
    component along it approaches; the scale falls linearly from 1 at `lower`
    to 0 at `upper` (hard stop when approaching, lower + (hard - lower) *
    leaving when leaving); at or past the hard stop it is 0.
    """
    J = jac(q)
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    k = min(command.size, s.size)
    kappa = s[0] / s[k - 1]
    towards_dir = U[:, k - 1].copy()
    pinv = Vt.T @ np.diag(1.0 / s) @ U.T
    s_next = np.linalg.svd(jac(q + pinv @ (towards_dir * step)), compute_uv=False)
    if s_next[0] / s_next[k - 1] <= kappa:
        towards_dir = -towards_dir
    towards = float(towards_dir @ command) > 0
    upper = hard_stop if towards else lower + (hard_stop - lower) * leaving
    if lower < kappa < hard_stop:
        scale = 1.0 - (kappa - lower) / (upper - lower)
    elif kappa >= hard_stop:
        scale = 0.0
    else:
        scale = 1.0
    return scale, kappa, towards


@pytest.fixture(scope="module")
def arm4(tmp_path_factory):
    path = write_dh_spec(tmp_path_factory.mktemp("arm4"), ARM4, name="arm4")
    return load_robot(path, task="full")


@pytest.fixture(scope="module")
def ur5_res(ur5):
    return servo_thresholds(ur5, 2.0, 10.0, starts=24, samples=20000, seed=3)


@pytest.fixture(scope="module")
def arm4_res(arm4):
    return servo_thresholds(arm4, 2.0, 10.0, starts=24, samples=20000, seed=3)


def sampled_configurations(robot, rng, count, near):
    """Uniform configurations, and as many put within a few degrees of `near` (joint, value)."""
    Q = robot.sample(rng, count)
    Qn = robot.sample(rng, count)
    joint, value = near
    Qn[:, joint] = value + np.radians(rng.uniform(-6, 6, count))
    return np.vstack([Q, Qn])


def check_against_reference(robot, res, jac, near, rng):
    Q = sampled_configurations(robot, rng, 60, near)
    kappas = servo_condition_numbers(robot, Q)
    branches = set()
    for q, kappa in zip(Q, kappas):
        command = rng.standard_normal(6)
        for lower, hard in ((res.lower, res.hard_stop), servo_mod.SERVO_DEFAULTS):
            want, k_ref, towards = reference_servo_scale(jac, q, command, lower, hard, 2.0)
            assert kappa == pytest.approx(k_ref, rel=1e-8)
            got = servo_velocity_scale(kappa, towards, lower, hard, res_leaving(res))
            assert got == pytest.approx(want, abs=1e-9)
            branches.add("halt" if want == 0 else "full" if want == 1 else "slowed")
    # Every branch of Servo's function was met.
    assert branches == {"halt", "full", "slowed"}


def res_leaving(res):
    return res.to_json()["leaving_singularity_threshold_multiplier"]


def test_ur5_matches_servo_reference(ur5, ur5_res, ur5_urdf_path):
    jac = ur5_jacobian_fn(ur5_urdf_path)
    check_against_reference(ur5, ur5_res, jac, (4, 0.0), np.random.default_rng(11))


def test_four_joint_arm_matches_servo_reference_with_pr_3750(arm4, arm4_res):
    check_against_reference(arm4, arm4_res, dh_jacobian, (2, 0.0), np.random.default_rng(12))
    # Servo through 2.15 divides by sigma_6, which a 6 x 4 SVD does not have: warned.
    assert len(arm4_res.warnings) == 1
    assert "#3750" in arm4_res.warnings[0] and "sigma_1/sigma_4" in arm4_res.warnings[0]


# -- the shares of joint space: our own Monte Carlo with our own κ ---------
def own_shares(jac, limits, lower, hard, count, seed):
    rng = np.random.default_rng(seed)
    lo, hi = limits[:, 0], limits[:, 1]
    Q = lo + (hi - lo) * rng.random((count, lo.size))
    k = np.empty(count)
    for i, q in enumerate(Q):
        s = np.linalg.svd(jac(q), compute_uv=False)
        k[i] = s[0] / s[min(6, q.size) - 1]
    return float(np.mean((k > lower) & (k < hard))), float(np.mean(k >= hard))


@pytest.mark.parametrize("which", ["ur5", "arm4"])
def test_slowed_and_stopped_shares_by_own_monte_carlo(which, request, ur5_urdf_path):
    robot = request.getfixturevalue(which)
    res = request.getfixturevalue(f"{which}_res")
    jac = ur5_jacobian_fn(ur5_urdf_path) if which == "ur5" else dh_jacobian
    slowed, stopped = own_shares(jac, robot.limits, res.lower, res.hard_stop, 20000, seed=99)
    doc = res.to_json()
    for own, got in ((slowed, doc["slowed_fraction"]), (stopped, doc["stopped_fraction"])):
        # Two independent samples of 20000: 5 standard errors of the difference.
        se = math.sqrt(2 * own * (1 - own) / 20000) + 1e-4
        assert abs(got - own) < 5 * se, (got, own)
    # The slowed share leaves out the stopped poses: the two never overlap.
    assert doc["slowed_fraction"] + doc["stopped_fraction"] <= 1.0
    assert f"slow {doc['slowed_fraction']:.1%} and stop" in res.to_yaml()


# -- the thresholds on both sides of each singular set ----------------------
UR5_BOXED = [
    [-math.pi, math.pi],
    [-0.5, 0.5],
    [-0.5, 0.5],
    [-0.5, 0.5],
    [-math.pi, math.pi],
    [-math.pi, math.pi],
]


def test_thresholds_against_independent_estimate(ur5_urdf_path):
    """Within these limits the UR5's singular sets are elbow = 0 and wrist_2 = 0, ±π:
    coordinate planes, whose unit normal is the coordinate axis.  κ at ±d along
    it, with the other joints uniform, is the independent estimate; mixed in the
    proportions singscan found the families."""
    robot = load_robot("ur5", frame="tool0", limits=UR5_BOXED)
    q_level = 0.25
    res = servo_thresholds(robot, 2.0, 10.0, q_level, starts=200, samples=500, seed=1)
    planes = {"elbow_joint = 0.000": (2, 0.0), "wrist_2_joint = 0.000": (4, 0.0),
              "wrist_2_joint = ±π": (4, math.pi)}  # fmt: skip
    assert {f.family for f in res.families} <= set(planes)
    jac = ur5_jacobian_fn(ur5_urdf_path)
    rng = np.random.default_rng(5)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    estimate = {}
    for d_deg, name in ((2.0, "hard_stop"), (10.0, "lower")):
        pooled, weights = [], []
        for f in res.families:
            joint, value = planes[f.family]
            M = 600
            Q = lo + (hi - lo) * rng.random((M, 6))
            for sign in (1.0, -1.0):
                Q[:, joint] = value + sign * math.radians(d_deg)
                for q in Q:
                    s = np.linalg.svd(jac(q), compute_uv=False)
                    pooled.append(s[0] / s[5])
                    weights.append(f.points / (2 * M))
        order = np.argsort(pooled)
        cdf = np.cumsum(np.array(weights)[order]) / np.sum(weights)
        estimate[name] = float(np.array(pooled)[order][np.searchsorted(cdf, q_level)])
    assert res.hard_stop == pytest.approx(estimate["hard_stop"], rel=0.08)
    assert res.lower == pytest.approx(estimate["lower"], rel=0.08)


def test_thresholds_do_not_depend_on_the_sign_of_the_normal(ur5, monkeypatch):
    """Both sides of each set are sampled: flipping every normal changes nothing."""
    a = servo_thresholds(ur5, starts=12, samples=200, seed=2)
    real = servo_mod.normal_direction
    monkeypatch.setattr(servo_mod, "normal_direction", lambda *args: -real(*args))
    b = servo_thresholds(ur5, starts=12, samples=200, seed=2)
    assert (a.lower, a.hard_stop) == (b.lower, b.hard_stop)


# -- what the thresholds mean in degrees ------------------------------------
def test_degrees_from_each_family(ur5, ur5_res):
    """At the distance it reports, κ along the elbow = 0 normal is at the threshold."""
    elbow = next(f for f in ur5_res.families if f.family == "elbow_joint = 0.000")
    doc = elbow.to_json(ur5_res.lower, ur5_res.hard_stop)
    assert 0 < doc["stops_within_deg"] < doc["slows_within_deg"] <= 45
    # Independent: κ at elbow = ±d over random other joints; Servo halts within
    # `stops_within_deg` for at least half of them (the reported value is a median).
    rng = np.random.default_rng(4)
    Q = ur5.sample(rng, 400)
    for key, threshold in (("stops_within_deg", ur5_res.hard_stop),
                           ("slows_within_deg", ur5_res.lower)):  # fmt: skip
        d = math.radians(doc[key])
        inside, outside = Q.copy(), Q.copy()
        inside[:, 2] = 0.8 * d
        outside[:, 2] = 1.25 * d
        assert np.mean(servo_condition_numbers(ur5, inside) >= threshold) > 0.5
        assert np.mean(servo_condition_numbers(ur5, outside) >= threshold) < 0.5
    assert "elbow_joint = 0.000: slows from" in ur5_res.to_yaml()


# -- the command line ---------------------------------------------------------
def test_moveit_format_nesting(cli):
    proc = cli("servo-thresholds", "ur5", "--starts", "8", "--samples", "500", "--format", "moveit")
    assert proc.returncode == 0, proc.stderr
    doc = yaml.safe_load(proc.stdout)
    params = doc["servo_node"]["ros__parameters"]["moveit_servo"]
    assert set(params) == {
        "lower_singularity_threshold",
        "hard_stop_singularity_threshold",
        "leaving_singularity_threshold_multiplier",
    }
    assert 1 < params["lower_singularity_threshold"] < params["hard_stop_singularity_threshold"]
    assert params["leaving_singularity_threshold_multiplier"] == 2.0
    # ROS 2 parameters are typed: Servo's are doubles, so each value must read as a float.
    assert all(type(v) is float for v in params.values()), params
    assert "moveit_servo 2.15.0, src/utils/common.cpp, velocityScalingFactorForSingularity" in (
        proc.stdout
    )
    json_run = cli("servo-thresholds", "ur5", "--starts", "8", "--samples", "500", "--json")
    assert "velocityScalingFactorForSingularity" in strict_loads(json_run.stdout)["reproduces"]


def test_four_joint_arm_warns_on_stderr(cli, tmp_path):
    spec = write_dh_spec(tmp_path, ARM4, name="arm4")
    proc = cli("servo-thresholds", spec, "--starts", "8", "--samples", "300", "--json")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.startswith("warning: ") and "#3750" in proc.stderr
    assert strict_loads(proc.stdout)["servo_condition_number"] == "sigma_1/sigma_4"


def test_planar_six_link_arm_never_full_rank(cli, tmp_path):
    """Issue 24 defect 2: the 6x6 Jacobian of a planar arm has rank 3 at most."""
    spec = tmp_path / "p6.yaml"
    spec.write_text("name: p6\ntype: planar\nlinks: [1, 1, 1, 1, 1, 1]\n")
    for extra in ([], ["--json"], ["--format", "moveit"]):
        proc = cli("servo-thresholds", spec, "--starts", "8", "--samples", "300", *extra)
        assert proc.returncode == 2 and proc.stdout == ""
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: p6:"), proc.stderr
        assert "never has rank 6 (generic rank 3)" in lines[0]
        assert "nan" not in lines[0] and "RuntimeWarning" not in proc.stderr
        assert "--slow-deg" not in lines[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way
        with pytest.raises(OptionError, match="infinite at every configuration"):
            servo_thresholds(load_robot(spec, task="full"), starts=4, samples=10)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--seed", "-1"], "--seed must be an integer from 0 to 2**63 - 1"),
        (["--starts", "1e9"], "--starts must be an integer from 1 to 100,000"),
        (["--samples", "1e12"], "--samples must be an integer from 1 to 10,000,000"),
        (["--format", "ros"], "--format must be yaml or moveit"),
    ],
)
def test_bounds(cli, args, words):
    """Issue 24 defect 7: a clear bound, exit 2, no MemoryError."""
    proc = cli("servo-thresholds", "ur5", *args)
    line = proc.stderr.strip()
    assert proc.returncode == 2 and len(line.splitlines()) == 1
    assert line.startswith("error: ") and words in line
    assert "MemoryError" not in line and "internal error" not in line
