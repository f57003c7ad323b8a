"""Euler angles, their rate matrix T and gimbal lock (singscan.measures.euler).

References are built here from scratch: elementary rotations written out by
hand, and the angular velocity recovered from finite differences of the
rotation through skew(ω) = Ṙ Rᵀ.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan.exceptions import OptionError
from singscan.measures.euler import (
    CONVENTIONS,
    PROPER,
    TAIT_BRYAN,
    check_convention,
    euler_report,
    euler_to_matrix,
    matrix_to_euler,
    rate_matrix,
)

ALL = list(CONVENTIONS) + [c.lower() for c in CONVENTIONS]


def rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def reference_matrix(conv: str, angles) -> np.ndarray:
    """Intrinsic ABC: R = R_A(a1) R_B(a2) R_C(a3).  Extrinsic abc: rotate about fixed
    a by a1, then fixed b by a2, then fixed c by a3: R = R_c(a3) R_b(a2) R_a(a1)."""
    a1, a2, a3 = angles
    if conv.isupper():
        return rot(conv[0], a1) @ rot(conv[1], a2) @ rot(conv[2], a3)
    C = conv.upper()
    return rot(C[2], a3) @ rot(C[1], a2) @ rot(C[0], a1)


def vee(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2


def fd_omega(conv: str, angles, rates, h: float = 1e-6) -> np.ndarray:
    """World angular velocity of R(angles + t rates) at t = 0: skew(ω) = Ṙ Rᵀ."""
    angles, rates = np.asarray(angles, float), np.asarray(rates, float)
    Rp = reference_matrix(conv, angles + h * rates)
    Rm = reference_matrix(conv, angles - h * rates)
    Rdot = (Rp - Rm) / (2 * h)
    return vee(Rdot @ reference_matrix(conv, angles).T)


def fd_T(conv: str, angles) -> np.ndarray:
    return np.column_stack([fd_omega(conv, angles, e) for e in np.eye(3)])


def middle_angle_range(conv: str):
    return (-math.pi / 2, math.pi / 2) if conv.upper() in TAIT_BRYAN else (0.0, math.pi)


def random_angles(conv: str, rng, count: int, margin: float = 0.05):
    lo, hi = middle_angle_range(conv)
    out = np.empty((count, 3))
    out[:, 0] = rng.uniform(-math.pi + margin, math.pi - margin, count)
    out[:, 2] = rng.uniform(-math.pi + margin, math.pi - margin, count)
    out[:, 1] = rng.uniform(lo + margin, hi - margin, count)
    return out


def test_there_are_twelve_conventions():
    assert len(TAIT_BRYAN) == 6 and len(PROPER) == 6
    assert all(len(set(c)) == 3 for c in TAIT_BRYAN)
    assert all(c[0] == c[2] and c[0] != c[1] for c in PROPER)


@pytest.mark.parametrize("conv", ALL)
def test_euler_to_matrix_matches_elementary_rotations(conv):
    rng = np.random.default_rng(20)
    for ang in rng.uniform(-math.pi, math.pi, size=(10, 3)):
        R = euler_to_matrix(conv, ang)
        np.testing.assert_allclose(R, reference_matrix(conv, ang), atol=1e-14)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)


def test_extrinsic_is_intrinsic_reversed():
    ang = np.array([0.3, -0.7, 1.9])
    np.testing.assert_allclose(
        euler_to_matrix("xyz", ang), euler_to_matrix("ZYX", ang[::-1]), atol=1e-15
    )


@pytest.mark.parametrize("conv", ALL)
def test_round_trip_random_angles(conv):
    rng = np.random.default_rng(21)
    for ang in random_angles(conv, rng, 20):
        R = reference_matrix(conv, ang)
        back = matrix_to_euler(conv, R)
        # Away from gimbal lock the angles are unique in the principal ranges.
        np.testing.assert_allclose(back, ang, atol=1e-10)
        np.testing.assert_allclose(euler_to_matrix(conv, back), R, atol=1e-12)


@pytest.mark.parametrize("conv", ALL)
def test_round_trip_at_gimbal_lock(conv):
    lo, hi = middle_angle_range(conv)
    rng = np.random.default_rng(22)
    for beta in (lo, hi):
        for a1, a3 in rng.uniform(-math.pi, math.pi, size=(4, 2)):
            ang = np.array([a1, beta, a3])
            R = reference_matrix(conv, ang)
            back = matrix_to_euler(conv, R)
            assert np.all(np.isfinite(back))
            # Only the middle angle is unique at gimbal lock; the rotation must round-trip.
            assert back[1] == pytest.approx(beta, abs=1e-7)
            np.testing.assert_allclose(euler_to_matrix(conv, back), R, atol=1e-10)
            # Documented choice: the third rotation (in intrinsic order) is zero.
            third = back[2] if conv.isupper() else back[0]
            assert third == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("conv", ALL)
def test_rate_matrix_gives_world_angular_velocity(conv):
    """ω = T(angles) · rates, with ω from skew(ω) = Ṙ Rᵀ by finite differences."""
    rng = np.random.default_rng(23)
    for _ in range(8):
        ang = rng.uniform(-math.pi, math.pi, 3)
        rates = rng.standard_normal(3)
        omega = fd_omega(conv, ang, rates)
        np.testing.assert_allclose(rate_matrix(conv, ang) @ rates, omega, atol=1e-8)


@pytest.mark.parametrize("conv", ALL)
def test_det_T_is_cos_or_sin_of_middle_angle(conv):
    rng = np.random.default_rng(24)
    proper = conv.upper() in PROPER
    for ang in rng.uniform(-math.pi, math.pi, size=(10, 3)):
        expected = abs(math.sin(ang[1])) if proper else abs(math.cos(ang[1]))
        det = np.linalg.det(rate_matrix(conv, ang))
        assert abs(det) == pytest.approx(expected, abs=1e-12)
        assert abs(np.linalg.det(fd_T(conv, ang))) == pytest.approx(expected, abs=1e-8)


def test_zyx_det_T_is_cos_pitch():
    """The lesson's ZYX result det T = cos θ, as reported (parity-normalised)."""
    rng = np.random.default_rng(25)
    for ang in rng.uniform(-math.pi / 2, math.pi / 2, size=(10, 3)):
        R = euler_to_matrix("ZYX", ang)
        assert euler_report(R, "ZYX").det_T == pytest.approx(math.cos(ang[1]), abs=1e-12)
    # The raw map ω = T [yaw, pitch, roll]ᵀ has columns [e_z, Rz e_y, Rz Ry e_x]:
    # at zero angles that is [e_z, e_y, e_x], determinant -1 (odd axis order).
    assert np.linalg.det(rate_matrix("ZYX", np.zeros(3))) == pytest.approx(-1.0)
    assert euler_report(np.eye(3), "ZYX").det_T == pytest.approx(1.0)


@pytest.mark.parametrize("conv", ["XYZ", "ZYX", "YXZ", "xyz", "zyx", "ZYZ", "XZX", "zyz"])
def test_reported_det_T_is_cos_or_sin_of_middle_angle(conv):
    rng = np.random.default_rng(26)
    proper = conv.upper() in PROPER
    for ang in rng.uniform(0.1, 1.4, size=(10, 3)):
        R = euler_to_matrix(conv, ang)
        expected = math.sin(ang[1]) if proper else math.cos(ang[1])
        assert euler_report(R, conv).det_T == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("conv", ["ZYX", "XYZ", "zyx", "ZYZ", "XZX"])
def test_euler_report_flags_gimbal_lock(conv):
    lo, hi = middle_angle_range(conv)
    for beta in (lo, hi):
        R = reference_matrix(conv, [0.4, beta, -1.2])
        rep = euler_report(R, conv)
        assert rep.gimbal_lock is True
        assert abs(rep.det_T) < 1e-6
        assert rep.convention == conv
    mid = (lo + hi) / 2
    R = reference_matrix(conv, [0.4, mid + 0.3, -1.2])
    rep = euler_report(R, conv)
    assert rep.gimbal_lock is False
    np.testing.assert_allclose(euler_to_matrix(conv, rep.angles), R, atol=1e-12)
    expected = abs(math.sin(mid + 0.3)) if conv.upper() in PROPER else abs(math.cos(mid + 0.3))
    assert abs(rep.det_T) == pytest.approx(expected, abs=1e-12)


def test_gimbal_tolerance_threshold():
    # ZYX pitch pi/2 - 0.005: |cos| ~ 0.005 < 1e-2 (default tol) but > 1e-3.
    R = reference_matrix("ZYX", [0.2, math.pi / 2 - 0.005, 0.1])
    assert euler_report(R, "ZYX").gimbal_lock is True
    assert euler_report(R, "ZYX", tol=1e-3).gimbal_lock is False
    json = euler_report(R, "ZYX").to_json()
    assert set(json) == {"convention", "angles", "det_T", "gimbal_lock"}


@pytest.mark.parametrize("bad", ["ZYx", "ZZY", "XYW", "ZY", "ZYXZ", "", "abc", 3])
def test_bad_conventions_are_refused(bad):
    with pytest.raises(OptionError):
        check_convention(bad)
    R = np.eye(3)
    with pytest.raises(OptionError):
        euler_report(R, bad)
