"""analyze(): numbers of one configuration, scale invariance, JSON (singscan.classify.analysis)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import (
    PUMA_A3,
    PUMA_D4,
    fd_jacobian,
    planar_2r_fk,
    planar_2r_jacobian,
    puma_rho,
    roots_on_grid,
    task_rows,
    with_joint,
)
from singscan import Settings, analyze
from singscan.exceptions import ConfigurationError, OptionError, SingscanError
from singscan.report import dumps

LINKS = [(1.0, 1.0), (1.0, 0.5), (0.3, 2.0)]


def scaled_fd_jacobian(robot, q):
    J = fd_jacobian(robot, q)[task_rows(robot)]
    lin = [k for k, r in enumerate(robot.task) if r in ("x", "y", "z")]
    J[lin] /= robot.length_scale
    return J


def strict_loads(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


# ---------------------------------------------------------------------------
# 2R closed form
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("l1,l2", LINKS)
@pytest.mark.parametrize("t1", [-2.0, 0.0, 0.8])
def test_2r_null_space_at_stretched(planar_robot, l1, l2, t1):
    """Null space at theta2 = 0 is spanned by (l2, -(l1 + l2)) (not (1, -1))."""
    J = planar_2r_jacobian([t1, 0.0], l1, l2)
    expected = np.array([l2, -(l1 + l2)])
    np.testing.assert_allclose(J @ expected, 0, atol=1e-12 * (l1 + l2) ** 2)
    assert np.linalg.norm(J @ np.array([1.0, -1.0])) > 0.1 * l1  # the lesson's answer is wrong
    a = analyze(planar_robot(l1, l2), [t1, 0.0])
    assert a.null_space.shape == (2, 1)
    v = a.null_space[:, 0]
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12)
    expected /= np.linalg.norm(expected)
    assert abs(v @ expected) == pytest.approx(1.0, abs=1e-12)  # same line, either sign


@pytest.mark.parametrize("l1,l2", LINKS)
def test_2r_singular_values_condition_manipulability(planar_robot, l1, l2):
    robot = planar_robot(l1, l2)
    rng = np.random.default_rng(50)
    for q in rng.uniform(-math.pi, math.pi, (8, 2)):
        a = analyze(robot, q)
        Js = planar_2r_jacobian(q, l1, l2) / (l1 + l2)
        s = np.linalg.svd(Js, compute_uv=False)
        np.testing.assert_allclose(a.singular_values, s, rtol=1e-10, atol=1e-14)
        assert a.condition_number == pytest.approx(s[0] / s[1], rel=1e-9)
        assert a.manipulability == pytest.approx(
            l1 * l2 * abs(math.sin(q[1])) / (l1 + l2) ** 2, abs=1e-14
        )
        assert a.sigma_min == pytest.approx(s[1], rel=1e-10)
        np.testing.assert_allclose(a.position[:2], planar_2r_fk(q, l1, l2), atol=1e-12)
        assert a.ill_conditioned == (s[0] / s[1] > 100.0)


def test_2r_singular_numbers(robot_2r):
    a = analyze(robot_2r, [0.3, 0.0])
    assert a.rank == 1 and a.generic_rank == 2
    assert a.manipulability == pytest.approx(0, abs=1e-15)
    assert a.ill_conditioned
    # sigma_1 of J(theta1, 0)/2: columns 2 (-s, c) and (-s, c) -> sqrt(2^2 + 1^2)/2
    assert a.singular_values[0] == pytest.approx(math.sqrt(5) / 2, rel=1e-12)
    assert a.pinv_truncated_norm == pytest.approx(2 / math.sqrt(5), rel=1e-12)
    assert "singular" in a.flags and "ill-conditioned" in a.flags


# ---------------------------------------------------------------------------
# Pseudoinverse norms
# ---------------------------------------------------------------------------
def _cases(robot_2r, robot_3r, ur5, puma):
    return [
        (robot_2r, [0.3, 1.2]),
        (robot_2r, [0.3, 0.0]),
        (robot_2r, [0.3, 0.02]),
        (robot_3r, [0.2, 0.7, -1.1]),
        (robot_3r, [0.0, 0.0, 0.0]),
        (ur5, [0.3, -1.0, 1.2, -0.7, 0.9, 0.4]),
        (ur5, [0.3, -1.0, 1.2, -0.7, 0.0, 0.4]),
        (puma, [0.4, 0.8, -0.5, 0.5, 0.7, -0.3]),
        (puma, [0.4, 0.8, -0.5, 0.5, 0.0, -0.3]),
        (puma, [0.4, 0.8, -0.5, 0.5, 0.01, -0.3]),
    ]


def test_jacobian_in_analysis_is_the_scaled_fd_jacobian(robot_2r, robot_3r, ur5, puma):
    for robot, q in _cases(robot_2r, robot_3r, ur5, puma):
        a = analyze(robot, q)
        np.testing.assert_allclose(a.jacobian, scaled_fd_jacobian(robot, q), atol=1e-8)


def test_truncated_pinv_norm_is_one_over_sigma_r(robot_2r, robot_3r, ur5, puma):
    for robot, q in _cases(robot_2r, robot_3r, ur5, puma):
        a = analyze(robot, q)
        expected = np.linalg.norm(np.linalg.pinv(a.jacobian, rcond=a.settings.tol), 2)
        assert a.pinv_truncated_norm == pytest.approx(expected, rel=1e-9)
        s = np.linalg.svd(a.jacobian, compute_uv=False)
        assert a.pinv_truncated_norm == pytest.approx(1 / s[a.rank - 1], rel=1e-9)
        if a.rank == a.generic_rank:
            assert a.pinv_norm == pytest.approx(
                np.linalg.norm(np.linalg.pinv(a.jacobian), 2), rel=1e-9
            )


SINGULAR_CASES = [
    ("2r", [0.0, 0.0]),
    ("2r", [0.3, 0.0]),
    ("2r", [-2.1, 0.0]),
    ("2r", [0.3, math.pi]),
    ("3r", [0.3, 0.0, math.pi]),
    ("ur5", [0.3, -1.0, 1.2, -0.7, 0.0, 0.4]),
    ("puma", [0.4, 0.8, -0.5, 0.5, 0.0, -0.3]),
]


@pytest.mark.parametrize(
    "which,q", SINGULAR_CASES, ids=[f"{w}-{i}" for i, (w, _) in enumerate(SINGULAR_CASES)]
)
def test_condition_number_is_infinite_at_singular_configurations(
    which, q, robot_2r, robot_3r, ur5, puma
):
    """rank < generic rank means sigma_rg is zero to working precision: kappa = inf,
    1/sigma_rg = inf, and the JSON says null (not 1e16, a rounding-noise ratio)."""
    robot = {"2r": robot_2r, "3r": robot_3r, "ur5": ur5, "puma": puma}[which]
    a = analyze(robot, q)
    assert a.rank < a.generic_rank and a.singular
    assert a.condition_number == math.inf
    assert a.pinv_norm == math.inf
    data = strict_loads(dumps(a.to_json()))
    assert data["condition_number"] is None
    assert data["pseudoinverse"]["norm"] is None


def test_damped_norm_matches_explicit_damped_inverse(robot_2r, robot_3r, ur5, puma):
    eps, lam_max = Settings().dls_epsilon, Settings().dls_lambda_max
    seen_damped = 0
    for robot, q in _cases(robot_2r, robot_3r, ur5, puma):
        a = analyze(robot, q)
        J = scaled_fd_jacobian(robot, q)
        s = np.linalg.svd(J, compute_uv=False)
        smin = s[a.generic_rank - 1] if s[a.generic_rank - 1] > 1e-8 else 0.0
        lam = 0.0 if smin >= eps else lam_max * math.sqrt(1 - (smin / eps) ** 2)
        assert a.damping == pytest.approx(lam, abs=1e-7)
        if a.damping > 0:
            seen_damped += 1
            m = J.shape[0]
            explicit = J.T @ np.linalg.solve(J @ J.T + a.damping**2 * np.eye(m), np.eye(m))
            assert a.damped_norm == pytest.approx(np.linalg.norm(explicit, 2), rel=1e-6)
            assert a.damped_norm <= 1 / (2 * a.damping) * (1 + 1e-9)
        else:
            assert a.damped_norm == pytest.approx(1 / smin, rel=1e-6)
    assert seen_damped >= 4


def test_ill_conditioned_flag_follows_kappa(robot_2r):
    q = [0.3, 0.05]
    a = analyze(robot_2r, q)
    s = np.linalg.svd(planar_2r_jacobian(q, 1, 1) / 2, compute_uv=False)
    kappa = s[0] / s[1]
    assert 30 < kappa < 100 and not a.singular
    assert not a.ill_conditioned and "ill-conditioned" not in a.flags
    a = analyze(robot_2r, q, Settings(kappa=kappa * 0.99))
    assert a.ill_conditioned and a.flags == ["ill-conditioned"]
    a = analyze(robot_2r, q, Settings(kappa=kappa * 1.01))
    assert not a.ill_conditioned and a.flags == []


def test_rank_tolerance_is_relative(robot_2r):
    # theta2 = 1e-4: sigma_2 / sigma_1 ~ 1e-4 * l1 l2 / |J|^2 -> rank 2 at tol 1e-6, 1 at 1e-3.
    q = [0.3, 1e-4]
    s = np.linalg.svd(planar_2r_jacobian(q, 1, 1), compute_uv=False)
    ratio = s[1] / s[0]
    assert 1e-6 < ratio < 1e-3
    assert analyze(robot_2r, q).rank == 2
    assert analyze(robot_2r, q, Settings(tol=1e-3)).rank == 1


# ---------------------------------------------------------------------------
# Gimbal lock: a representation singularity of a regular configuration
# ---------------------------------------------------------------------------
def test_ur5_gimbal_lock_is_not_a_kinematic_singularity(ur5, ur5_gimbal_q):
    a = analyze(ur5, ur5_gimbal_q)
    R = ur5.placement(ur5_gimbal_q).rotation
    assert -R[2, 0] == pytest.approx(1.0, abs=1e-12)  # ZYX pitch = +pi/2
    assert a.euler.convention == "ZYX"
    assert a.euler.angles[1] == pytest.approx(math.pi / 2, abs=1e-6)
    assert abs(a.euler.det_T) < 1e-6
    assert a.euler.gimbal_lock is True
    assert a.rank == 6 and a.classification.kind == "regular" and not a.singular
    assert "gimbal-lock" in a.flags and "singular" not in a.flags
    assert a.sigma_min > 0.01
    # Another chart is regular at the same pose.
    b = analyze(ur5, ur5_gimbal_q, Settings(euler="ZYZ"))
    sb = math.sqrt(max(0.0, 1 - R[2, 2] ** 2))  # |sin beta_ZYZ|
    assert abs(b.euler.det_T) == pytest.approx(sb, abs=1e-9)
    assert b.euler.gimbal_lock == (sb < 1e-2)


def test_planar_arm_is_gimbal_locked_in_zyz(robot_2r):
    # The tool rotates about z only: ZYZ middle angle is 0, ZYX pitch is 0.
    a = analyze(robot_2r, [0.3, 1.0], Settings(euler="ZYZ"))
    assert a.euler.gimbal_lock and "gimbal-lock" in a.flags and not a.singular
    assert a.euler.angles[0] + a.euler.angles[2] == pytest.approx(1.3, abs=1e-12)
    a = analyze(robot_2r, [0.3, 1.0])
    assert not a.euler.gimbal_lock and abs(a.euler.det_T) == pytest.approx(1.0)
    np.testing.assert_allclose(a.euler.angles, [1.3, 0.0, 0.0], atol=1e-12)


# ---------------------------------------------------------------------------
# Scale invariance: the same arm in millimetres
# ---------------------------------------------------------------------------
def _assert_same(a, b):
    assert a.classification.kind == b.classification.kind
    assert a.rank == b.rank and a.generic_rank == b.generic_rank
    top = a.singular_values[0]
    np.testing.assert_allclose(b.singular_values, a.singular_values, rtol=1e-9, atol=1e-12 * top)
    if a.rank == a.generic_rank:
        assert b.condition_number == pytest.approx(a.condition_number, rel=1e-9)
    # (at singular configurations kappa must be inf in both units, see
    # test_condition_number_is_infinite_at_singular_configurations)
    assert b.manipulability == pytest.approx(a.manipulability, rel=1e-9, abs=1e-12)
    assert b.ill_conditioned == a.ill_conditioned
    assert b.flags == a.flags


@pytest.mark.parametrize("q", [(0.3, 1.1), (-2.0, 0.4), (0.3, 0.0), (1.0, math.pi), (0.5, 1e-3)])
def test_planar_in_millimetres_classifies_identically(planar_robot, q):
    m, mm = planar_robot(1.0, 0.5), planar_robot(1000.0, 500.0)
    assert mm.length_scale == pytest.approx(1000 * m.length_scale, rel=1e-12)
    a, b = analyze(m, q), analyze(mm, q)
    _assert_same(a, b)
    np.testing.assert_allclose(b.position, 1000 * a.position, rtol=1e-12, atol=1e-9)


def _puma_shoulder_q():
    base = np.array([0.4, 0.8, -0.5, 0.5, 0.7, -0.3])
    t2 = roots_on_grid(lambda t: puma_rho(t, base[2]), -0.78, 3.9, count=400)[0]
    return with_joint(base, 1, t2)


@pytest.mark.parametrize(
    "q",
    [
        (0.4, 0.8, -0.5, 0.5, 0.7, -0.3),  # regular
        (0.4, 0.8, -0.5, 0.5, 0.0, -0.3),  # wrist
        (0.4, 0.8, -math.pi / 2 + math.atan2(PUMA_A3, PUMA_D4), 0.5, 0.7, -0.3),  # elbow
        tuple(_puma_shoulder_q()),  # shoulder
        (0.4, 0.8, -0.5, 0.5, 0.02, -0.3),  # near wrist
    ],
    ids=["regular", "wrist", "elbow", "shoulder", "near-wrist"],
)
def test_puma_in_millimetres_classifies_identically(puma, puma_mm, q):
    assert puma_mm.length_scale == pytest.approx(1000 * puma.length_scale, rel=1e-12)
    a, b = analyze(puma, q), analyze(puma_mm, q)
    _assert_same(a, b)
    np.testing.assert_allclose(b.position, 1000 * a.position, rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------------------
# JSON
# ---------------------------------------------------------------------------
REQUIRED = {
    "schema",
    "robot",
    "q",
    "rank",
    "generic_rank",
    "singular_values",
    "condition_number",
    "manipulability",
    "classification",
    "singular",
    "null_space",
    "lost_directions",
    "euler",
    "pseudoinverse",
    "flags",
}


def _check_json(a):
    text = dumps(a.to_json())
    data = strict_loads(text)
    assert REQUIRED <= set(data)
    assert data["schema"] == "singscan.check/1"
    assert {"name", "nq", "joints", "frame", "task"} <= set(data["robot"])
    assert {"convention", "angles", "det_T", "gimbal_lock"} <= set(data["euler"])
    assert {"norm", "ill_conditioned", "damping", "damped_norm"} <= set(data["pseudoinverse"])
    # Round trip: dump what was loaded and load it again.
    assert strict_loads(json.dumps(data, allow_nan=False)) == data
    r = a.robot
    assert data["robot"]["nq"] == r.n and data["robot"]["joints"] == list(r.joints)
    assert data["robot"]["frame"] == r.frame and data["robot"]["task"] == list(r.task)
    assert data["q"] == pytest.approx(list(a.q))
    assert data["rank"] == a.rank and isinstance(data["rank"], int)
    assert len(data["singular_values"]) == min(r.m, r.n)
    assert data["classification"] in ("regular", "boundary", "interior")
    assert data["singular"] is (data["classification"] != "regular")
    assert len(data["null_space"]) == r.n - a.rank
    assert all(len(v) == r.n for v in data["null_space"])
    assert len(data["lost_directions"]) == a.generic_rank - a.rank
    assert all(len(v) == r.m for v in data["lost_directions"])
    assert set(data["flags"]) <= {"singular", "ill-conditioned", "gimbal-lock"}
    assert ("singular" in data["flags"]) is data["singular"]
    return data


def test_json_at_regular_configuration(robot_2r):
    data = _check_json(analyze(robot_2r, [-1.57, 0.3]))
    assert data["q"] == [-1.57, 0.3]
    assert data["classification"] == "regular" and data["rank"] == 2
    s = np.linalg.svd(planar_2r_jacobian([-1.57, 0.3], 1, 1) / 2, compute_uv=False)
    assert data["condition_number"] == pytest.approx(s[0] / s[1], rel=1e-9)
    assert data["null_space"] == [] and data["lost_directions"] == []
    assert data["pseudoinverse"]["norm"] == pytest.approx(1 / s[1], rel=1e-9)


def test_json_at_singular_configuration_has_null_condition_number(robot_2r):
    data = _check_json(analyze(robot_2r, [0.3, 0.0]))
    assert data["condition_number"] is None
    assert data["pseudoinverse"]["norm"] is None


def test_json_at_singular_configuration(robot_2r):
    data = _check_json(analyze(robot_2r, [0.3, 0.0]))
    assert data["manipulability"] == pytest.approx(0.0, abs=1e-15)
    assert data["classification"] == "boundary" and data["singular"] is True
    assert "singular" in data["flags"]


def test_json_for_arms(ur5, puma, robot_3r, ur5_gimbal_q):
    _check_json(analyze(ur5, [0.3, -1.0, 1.2, -0.7, 0.0, 0.4]))
    _check_json(analyze(puma, [0.4, 0.8, -0.5, 0.5, 0.7, -0.3]))
    _check_json(analyze(robot_3r, [0.3, 0.0, math.pi]))
    data = _check_json(analyze(ur5, ur5_gimbal_q))
    assert data["euler"]["gimbal_lock"] is True and data["flags"] == ["gimbal-lock"]


# ---------------------------------------------------------------------------
# Input validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"tol": 0},
        {"tol": -1e-6},
        {"tol": 1.5},
        {"kappa": 0},
        {"kappa": -3},
        {"tol": math.nan},
        {"gimbal_tol": 0},
        {"euler": "ZYx"},
        {"euler": "QQQ"},
    ],
)
def test_settings_refuse_bad_values(kwargs):
    with pytest.raises(OptionError):
        Settings(**kwargs)


@pytest.mark.parametrize("q", [[0.0], [0.0, 0.0, 0.0], [math.nan, 0.0], [0.0, -math.inf]])
def test_analyze_refuses_bad_q(robot_2r, q):
    with pytest.raises(ConfigurationError):
        analyze(robot_2r, q)
    assert issubclass(ConfigurationError, SingscanError)
