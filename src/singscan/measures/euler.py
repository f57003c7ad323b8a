"""Euler angles and their representation singularity (gimbal lock).

A convention is three axis letters.  Upper case is *intrinsic* (rotations
about the moving axes): ``"ZYX"`` means ``R = Rz(α) Ry(β) Rx(γ)``.  Lower case
is *extrinsic* (about the fixed axes): ``"xyz"`` means ``R = Rz(γ) Ry(β) Rx(α)``,
the same rotation as intrinsic ``"ZYX"`` with the angles reversed.  The 12
sequences are the 6 Tait–Bryan ones (three distinct axes) and the 6 proper
Euler ones (first axis = last axis).

The angular velocity (world axes) is ``ω = T(α, β, γ) [α̇, β̇, γ̇]ᵀ`` with, for
intrinsic ``abc``, ``T = [e_a, R_a(α) e_b, R_a(α) R_b(β) e_c]``.  Its
determinant is ``±cos β`` for Tait–Bryan and ``±sin β`` for proper sequences;
singscan reports it times the parity of the axis order (:func:`parity`), which
makes it exactly ``cos β`` (Tait–Bryan; ZYX gives the lesson's ``cos θ``) or
``sin β`` (proper).  The rates are undefined when it vanishes, even though the
rotation itself is perfectly regular.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from singscan.defaults import DEFAULT_GIMBAL_TOL
from singscan.exceptions import OptionError

_AXIS = {"X": 0, "Y": 1, "Z": 2}
TAIT_BRYAN = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
PROPER = ("XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ")
CONVENTIONS = TAIT_BRYAN + PROPER


def validate_convention(convention: str) -> str:
    """The convention, if it is one of the 12 sequences (either case).

    Args:
        convention: ``"ZYX"`` … (upper case: intrinsic, lower case: extrinsic).

    Returns:
        ``convention`` unchanged.

    Raises:
        OptionError: not one of :data:`CONVENTIONS` in one case.
    """
    if (
        not isinstance(convention, str)
        or convention.upper() not in CONVENTIONS
        or not (convention.isupper() or convention.islower())
    ):
        raise OptionError(
            f"unknown Euler convention {convention!r}: use one of {', '.join(CONVENTIONS)} "
            "(upper case = intrinsic, lower case = extrinsic)"
        )
    return convention


#: Former name of :func:`validate_convention`, kept for existing callers.
check_convention = validate_convention


def axis_rotation(axis: int, angle: float) -> np.ndarray:
    """Rotation matrix about coordinate axis ``axis`` (0, 1, 2) by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _axes(convention: str) -> tuple[str, int, int, int, float]:
    """Intrinsic sequence of a valid convention, its first two axes ``i, j``, the
    third axis ``k`` and the sign ``s`` of the permutation ``i j k``."""
    conv = validate_convention(convention)
    seq = conv.upper() if conv.isupper() else conv.upper()[::-1]
    i, j = _AXIS[seq[0]], _AXIS[seq[1]]
    return seq, i, j, 3 - i - j, 1.0 if (j - i) % 3 == 1 else -1.0


def _intrinsic(convention: str, angles: np.ndarray) -> tuple[str, np.ndarray]:
    if convention.isupper():
        return convention, np.asarray(angles, dtype=float)
    return convention.upper()[::-1], np.asarray(angles, dtype=float)[::-1]


def euler_to_matrix(convention: str, angles: np.ndarray) -> np.ndarray:
    """Rotation matrix of Euler ``angles`` (rad) in ``convention``."""
    seq, ang = _intrinsic(validate_convention(convention), angles)
    R = np.eye(3)
    for letter, a in zip(seq, ang):
        R = R @ axis_rotation(_AXIS[letter], a)
    return R


def matrix_to_euler(convention: str, R: np.ndarray) -> np.ndarray:
    """Euler angles (rad) of rotation ``R``; at gimbal lock the third angle is 0.

    Tait–Bryan ``ijk`` (s = sign of the permutation): ``β = asin(s R_ik)``,
    ``α = atan2(-s R_jk, R_kk)``, ``γ = atan2(-s R_ij, R_ii)``.  Proper ``iji``
    (k the third axis): ``β = acos(R_ii)``, ``α = atan2(R_ji, -s R_ki)``,
    ``γ = atan2(R_ij, s R_ik)``.  When ``cos β`` (resp. ``sin β``) vanishes only
    ``α ± γ`` is defined; with γ = 0, column j of R is ``R_i(α) e_j`` so
    ``α = atan2(s R_kj, R_jj)``.
    """
    seq, i, j, k, s = _axes(convention)
    R = np.asarray(R, dtype=float)
    if seq[0] != seq[2]:
        sb = float(np.clip(s * R[i, k], -1.0, 1.0))
        beta = math.asin(sb)
        degenerate = math.sqrt(max(0.0, 1.0 - sb * sb)) < 1e-12
        if not degenerate:
            alpha = math.atan2(-s * R[j, k], R[k, k])
            gamma = math.atan2(-s * R[i, j], R[i, i])
    else:
        cb = float(np.clip(R[i, i], -1.0, 1.0))
        beta = math.acos(cb)
        degenerate = math.sqrt(max(0.0, 1.0 - cb * cb)) < 1e-12
        if not degenerate:
            alpha = math.atan2(R[j, i], -s * R[k, i])
            gamma = math.atan2(R[i, j], s * R[i, k])
    if degenerate:
        alpha, gamma = math.atan2(s * R[k, j], R[j, j]), 0.0
    out = np.array([alpha, beta, gamma])
    return out if convention.isupper() else out[::-1]


def rate_matrix(convention: str, angles: np.ndarray) -> np.ndarray:
    """``T`` with ``ω = T [α̇, β̇, γ̇]ᵀ`` (ω in world axes; angles in the given order)."""
    seq, ang = _intrinsic(validate_convention(convention), angles)
    a, b, c = (_AXIS[x] for x in seq)
    Ra = axis_rotation(a, ang[0])
    Rab = Ra @ axis_rotation(b, ang[1])
    T = np.column_stack([np.eye(3)[a], Ra[:, b], Rab[:, c]])
    # Extrinsic angles were reversed into intrinsic order; reverse the columns back.
    return T if convention.isupper() else T[:, ::-1]


@dataclass(frozen=True)
class EulerReport:
    """Euler angles of an orientation and whether the chart is singular there."""

    convention: str
    angles: np.ndarray
    det_T: float
    gimbal_lock: bool

    def to_json(self) -> dict:
        return {
            "convention": self.convention,
            "angles": self.angles.tolist(),
            "det_T": self.det_T,
            "gimbal_lock": self.gimbal_lock,
        }


def euler_report(
    R: np.ndarray, convention: str = "ZYX", tol: float = DEFAULT_GIMBAL_TOL
) -> EulerReport:
    """Euler angles of a rotation and whether their chart is singular there.

    Args:
        R: ``(3, 3)`` rotation matrix.
        convention: one of :data:`CONVENTIONS`.
        tol: gimbal-lock threshold on ``|det T|`` (unit-free).

    Returns:
        Angles (rad), ``det T`` (= cos β or sin β with its sign) and ``|det T| < tol``.

    Raises:
        OptionError: an unknown convention.
    """
    angles = matrix_to_euler(convention, R)
    det = parity(convention) * float(np.linalg.det(rate_matrix(convention, angles)))
    return EulerReport(convention, angles, det, abs(det) < tol)


def parity(convention: str) -> float:
    """Sign that turns ``det T`` into ``cos β`` (Tait–Bryan) or ``sin β`` (proper).

    For an intrinsic sequence it is +1 when the axis order ``i j k`` is cyclic
    (XYZ, YZX, ZXY) and -1 otherwise; an extrinsic sequence is the intrinsic
    one reversed, whose ``T`` has its columns reversed, which flips the sign.
    (ZYX: the lesson's ``cos θ``, angles ordered yaw, pitch, roll as returned here.)
    """
    sign = _axes(convention)[4]
    return sign if convention.isupper() else -sign


def abs_det_T(convention: str, R: np.ndarray) -> np.ndarray:
    """``|det T|`` for a stack of rotations ``(N, 3, 3)``, without extracting angles.

    Tait–Bryan ``ijk``: ``|det T| = |cos β| = √(1 - R_ik²)``; proper ``iji``:
    ``|det T| = |sin β| = √(1 - R_ii²)`` (the middle angle's sine or cosine is
    read off one matrix entry, see :func:`matrix_to_euler`).

    Args:
        convention: one of :data:`CONVENTIONS` (upper case intrinsic, lower extrinsic).
        R: ``(N, 3, 3)`` rotation matrices.

    Returns:
        ``(N,)`` values in [0, 1]; gimbal lock where below the gimbal tolerance.

    Raises:
        OptionError: an unknown convention.
    """
    seq, i, _, k, _ = _axes(convention)
    entry = R[:, i, k] if seq[0] != seq[2] else R[:, i, i]
    return np.sqrt(np.clip(1.0 - entry * entry, 0.0, 1.0))
