"""Batched evaluation of many configurations: task Jacobians and their
singular-value measures, for sweeps and dense path checks.

``evaluate(robot, Q, generic_rank, tol)`` is the one batched entry point.
Its result agrees with the per-configuration definitions of
:mod:`singscan.metrics` (σ within 1e-6 relative of a full SVD, identical
ranks); ``tests/test_jacobian.py`` holds it to that.

How it is fast
--------------
1. **Kinematics** (:class:`ChainKernel`).  A serial chain of 1-DOF joints
   (revolute or prismatic about any fixed axis, continuous joints included)
   is rewritten once per robot as

       ᵒT_frame(q) = C_1 · Z_1(q_1) · C_2 · Z_2(q_2) ⋯ C_s · Z_s(q_s) · C_tip,

   where every ``C`` is a constant rigid transform (joint placements, the
   joints that do not move at their ``q_ref`` value, a rotation taking the
   joint axis to z, the frame placement) and ``Z`` is a rotation about z
   (revolute) or a translation along z (prismatic).  Forward kinematics is
   then a few multiply-adds per joint on ``(N,)`` arrays (numpy) or in a
   compiled loop (numba), and the frame Jacobian in ``LOCAL_WORLD_ALIGNED``
   follows from the joint axes ``z_k`` and origins ``o_k`` in world axes:
   revolute ``[z_k × (p − o_k); z_k]``, prismatic ``[z_k; 0]``.  Chains the
   rewrite does not cover (helical, mimic or multi-DOF joints that move, …)
   fall back to one Pinocchio call per configuration; the kernel checks itself
   against Pinocchio when it is built and refuses the robot if they differ.

2. **Measures** (exact screen + SVD fallback).  With ``k = min(m, n)`` the
   Gram matrix ``G = J Jᵀ`` (``m ≤ n``) or ``Jᵀ J`` has eigenvalues
   ``λ_i = σ_i²``.  They are found by cyclic Jacobi rotations, vectorised
   over the batch (LAPACK costs ~2.5 µs per 6×6 ``eigvalsh`` and ~4.6 µs per
   ``svd`` here, mostly per-matrix overhead).  Forming ``G`` and rotating it
   move each λ by at most ``δ = ‖offdiag‖_F + GRAM_ERROR·(n + k)·eps·trace G``
   (Weyl; the last term bounds the rounding), so σ_i is known to relative
   ``δ / (2 λ_i)``: excellent where ``σ_{r_g}/σ_1`` is not tiny, useless near
   a singularity.  A sample is therefore *accepted* only if
   ``δ ≤ SCREEN_ACCURACY·λ_{r_g}`` (σ_min, σ_max, manipulability then within
   5e-8 relative) and every ``λ_i`` is farther than ``2δ`` from the rank
   threshold ``tol²·λ_1`` (so the rank is the exact count).  The others --
   near-singular samples, ``σ_{r_g}/σ_1`` below ~4e-4 for a 6×6 arm, about
   1–2 % of a uniform UR5 sweep -- get a full ``numpy.linalg.svd`` of their
   Jacobian, exactly like the reference.

Backends: ``numba`` (compiled, :mod:`singscan._numba_kernels`, installed with
the optional extra ``singscan[fast]``), ``numpy`` (vectorised, always
available) and ``pinocchio`` (the reference: a Pinocchio loop and a full SVD).
The default ``auto`` is numba when it imports, else numpy; the environment
variable ``SINGSCAN_BACKEND`` or :func:`set_backend` choose another.
"""

from __future__ import annotations

import os
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import MissingExtraError, OptionError
from .robot import Robot

#: Relative accuracy demanded of the Gram-matrix eigenvalue λ_{r_g} before the
#: screen trusts it (σ then carries half of it: 5e-8, 20× inside the 1e-6 promise).
SCREEN_ACCURACY = 1e-7
#: Rounding of G and of the Jacobi rotations, in units of (n + k)·eps·trace(G).
#: Forming G rounds its entries by ≲ n/2·eps·|J_a||J_b| (‖ΔG‖_F ≤ n/2·eps·trace),
#: the rotations add a few eps·‖G‖.  Measured on 16k random UR5, Panda and
#: PUMA configurations: ≤ 5.3 eps·trace, i.e. ≤ 0.44 of this allowance.
GRAM_ERROR = 2.0
#: Backends known to :func:`set_backend`.
BACKENDS = ("auto", "numba", "numpy", "pinocchio")
#: Below this many configurations the numpy backend uses Pinocchio + SVD
#: (hundreds of small numpy calls cost more than a few Pinocchio calls).
NUMPY_MIN_BATCH = 96
#: Configurations per block inside the numpy kernel: large enough that numpy's
#: per-call overhead (~1 µs × ~4000 calls a block) is small, small enough that
#: the ~60 live ``(B,)`` arrays stay in cache (measured: 16384 beats 4096 and 32768).
NUMPY_BLOCK = 16384
#: Cyclic Jacobi sweeps of the numpy backend (quadratic convergence: 5 sweeps
#: bring a 6×6 Gram matrix to ‖offdiag‖ ~ 1e-17 λ_1 on the shipped robots;
#: a sample that is not there yet fails the screen and gets an SVD).
NUMPY_JACOBI_SWEEPS = 5

_EPS = float(np.finfo(float).eps)
_TINY = float(np.finfo(float).tiny)

Number = float | np.ndarray


@dataclass
class Batch:
    """Measures of ``N`` configurations (unit-free Jacobian).

    sigma_max: σ_1; sigma_min: σ_{r_g}; manipulability: Π_{i≤r_g} σ_i;
    rank: numerical rank (σ_i > tol·σ_1); rotation (N, 3, 3) and position
    (N, 3, metres) of the end-effector frame.
    """

    sigma_max: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    rank: np.ndarray
    rotation: np.ndarray
    position: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """σ_min / σ_max (0 where σ_max = 0): the unit-free distance to singularity."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.sigma_max > 0, self.sigma_min / self.sigma_max, 0.0)


# ---------------------------------------------------------------------------
# Backend selection
# ---------------------------------------------------------------------------
_backend_choice: str | None = None
_numba_module: Any = None
_numba_error: str | None = None


def set_backend(name: str | None) -> None:
    """Choose the backend of :func:`evaluate`: ``auto``, ``numba``, ``numpy``,
    ``pinocchio``; ``None`` goes back to ``$SINGSCAN_BACKEND`` (default auto)."""
    global _backend_choice
    if name is not None and name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r} (one of {', '.join(BACKENDS)})")
    _backend_choice = name


def numba_kernels() -> Any:
    """The compiled kernels module, or ``None`` when numba is not importable."""
    global _numba_module, _numba_error
    if _numba_module is None and _numba_error is None:
        try:
            from . import _numba_kernels

            _numba_module = _numba_kernels
        except Exception as exc:  # ImportError, or a broken numba/llvmlite install
            _numba_error = f"{type(exc).__name__}: {exc}"
    return _numba_module


def backend() -> str:
    """The backend :func:`evaluate` uses now (``auto`` resolved)."""
    name = _backend_choice or os.environ.get("SINGSCAN_BACKEND", "auto").strip().lower() or "auto"
    if name not in BACKENDS:
        raise OptionError(f"SINGSCAN_BACKEND={name!r}: use one of {', '.join(BACKENDS)}")
    if name == "auto":
        return "numba" if numba_kernels() is not None else "numpy"
    if name == "numba" and numba_kernels() is None:
        raise MissingExtraError(
            f"backend numba asked for but numba is not usable "
            f"({_numba_error}): pip install 'singscan[fast]'"
        )
    return name


# ---------------------------------------------------------------------------
# Reference: Pinocchio, one configuration at a time
# ---------------------------------------------------------------------------
def pinocchio_configurations(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration vectors ``(N, nq)`` for the rows of ``Q``
    (vectorised :meth:`Robot.to_pinocchio`: continuous joints become cos/sin)."""
    Q = np.asarray(Q, dtype=float)
    full = np.repeat(robot.q_ref[None, :], Q.shape[0], axis=0)
    for k in range(robot.n):
        i = int(robot.idx_q[k])
        if robot.continuous[k]:
            full[:, i] = np.cos(Q[:, k])
            full[:, i + 1] = np.sin(Q[:, k])
        else:
            full[:, i] = Q[:, k]
    return full


def jacobians_pinocchio(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference: one Pinocchio ``computeFrameJacobian`` per configuration.

    Returns the unit-free task Jacobians ``(N, m, n)``, rotations ``(N, 3, 3)``
    and positions ``(N, 3)``, metres.
    """
    Q = np.asarray(Q, dtype=float)
    N = Q.shape[0]
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id
    J6 = np.empty((N, 6, model.nv))
    R = np.empty((N, 3, 3))
    p = np.empty((N, 3))
    Qp = pinocchio_configurations(robot, Q)
    for k in range(N):
        J6[k] = pin.computeFrameJacobian(model, data, Qp[k], fid, pin.LOCAL_WORLD_ALIGNED)
        M = data.oMf[fid]
        R[k] = M.rotation
        p[k] = M.translation
    # Task rows and moving-joint columns, unit-free (selection vectorised, not per row).
    J = (
        J6[:, robot.rows][:, :, robot.idx_v]
        * robot.row_scale[:, None]
        * robot.joint_scale[None, None, :]
    )
    return J, R, p


def measures(J: np.ndarray, generic_rank: int, tol: float) -> tuple[np.ndarray, ...]:
    """Reference: σ_1, σ_{r_g}, manipulability and rank of a stack of
    Jacobians ``(N, m, n)`` from a full SVD."""
    N = J.shape[0]
    if N == 0:
        z = np.zeros(0)
        return z, z.copy(), z.copy(), np.zeros(0, dtype=int)
    s = np.linalg.svd(J, compute_uv=False)
    rg = generic_rank
    sigma_max = s[:, 0]
    sigma_min = s[:, rg - 1] if rg > 0 else np.zeros(N)
    manip = np.prod(s[:, :rg], axis=1)
    rank = np.sum(s > tol * s[:, :1], axis=1)
    return sigma_max, sigma_min, manip, rank


def evaluate_reference(robot: Robot, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
    """:func:`evaluate` the slow, obvious way (Pinocchio loop + full SVD)."""
    J, R, p = jacobians_pinocchio(robot, np.asarray(Q, dtype=float))
    smax, smin, manip, rank = measures(J, generic_rank, tol)
    return Batch(smax, smin, manip, rank, R, p)


# ---------------------------------------------------------------------------
# The chain kernel
# ---------------------------------------------------------------------------
def _axis_frame(a: np.ndarray) -> np.ndarray:
    """A rotation ``A`` with ``A e_z = a`` (``a`` a unit vector)."""
    a = a / np.linalg.norm(a)
    e = np.eye(3)[int(np.argmin(np.abs(a)))]  # the world axis least aligned with a
    u = e - np.dot(e, a) * a
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    A = np.column_stack([u, v, a])
    # Exact 0/±1 entries for axis-aligned joints keep the numpy program short.
    A[np.abs(A) < 1e-15] = 0.0
    return A


def _joint_axis(jmodel: Any) -> tuple[int, np.ndarray] | None:
    """``(kind, unit axis in the joint frame)`` of a 1-DOF joint whose motion is a
    rotation (kind 0) about or a translation (kind 1) along a constant axis, else None."""
    name = jmodel.shortname()
    if (
        jmodel.nv != 1
        or jmodel.nq not in (1, 2)
        or "Mimic" in name
        or "Helical" in name
        or name.startswith("JointModelH")
    ):
        return None
    jdata = jmodel.createData()
    q = np.array([0.0]) if jmodel.nq == 1 else np.array([1.0, 0.0])
    try:
        jmodel.calc(jdata, q)
        S = np.array(jdata.S, dtype=float).reshape(-1)
    except Exception:
        return None
    if S.shape != (6,):
        return None
    lin, ang = S[:3], S[3:]
    if np.linalg.norm(lin) < 1e-12 and abs(np.linalg.norm(ang) - 1.0) < 1e-12:
        return 0, ang / np.linalg.norm(ang)
    if np.linalg.norm(ang) < 1e-12 and abs(np.linalg.norm(lin) - 1.0) < 1e-12:
        return 1, lin / np.linalg.norm(lin)
    return None


# fdlibm's sin/cos (e_rem_pio2.c, k_sin.c, k_cos.c): vectorised, absolute error
# ~1e-16 for |x| ≤ _TRIG_MAX -- and 5-10× faster than numpy's float64 sin + cos,
# which are scalar libm calls (~40 ns each on these machines).
_INVPIO2 = 6.36619772367581382433e-01
_PIO2 = (1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21)
_SIN = (
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
)
_COS = (
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
)
_TRIG_MAX = 1e5


def sincos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin x, cos x)`` elementwise.

    ``x = kπ/2 + r`` with ``|r| ≤ π/4`` (Cody–Waite: π/2 split in three
    parts of 33 bits, exact for |k| < 2^20), then minimax polynomials in r and
    the quadrant ``k mod 4``.  Arguments beyond ±1e5 rad go to numpy.
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):  # ±inf, nan → nan, like np.sin
        return _sincos(x)


def _sincos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    k = np.rint(x * _INVPIO2)
    r = x - k * _PIO2[0]
    r -= k * _PIO2[1]
    r -= k * _PIO2[2]
    z = r * r
    ps = _SIN[5] * z
    for c in _SIN[4:0:-1]:
        ps += c
        ps *= z
    ps += _SIN[0]
    ps *= z
    ps *= r
    sn = ps
    sn += r  # r + r z (S1 + z (S2 + …))
    pc = _COS[5] * z
    for c in _COS[4:0:-1]:
        pc += c
        pc *= z
    pc += _COS[0]
    pc *= z
    pc *= z  # z² (C1 + z (C2 + …))
    hz = 0.5 * z
    w = 1.0 - hz
    cs = 1.0 - w
    cs -= hz
    cs += pc
    cs += w  # w + ((1 − w) − z/2 + pc): cos r to ~1 ulp
    # Quadrant n = k mod 4 by arithmetic, not np.where (10x slower here):
    # (sin, cos) x = (S, C), (C, −S), (−S, −C), (−C, S) for n = 0, 1, 2, 3.
    n = k.astype(np.int64)
    odd = (n & 1).astype(float)
    sign_s = 1.0 - (n & 2).astype(float)  # −1 for n = 2, 3
    sign_c = 1.0 - ((n + 1) & 2).astype(float)  # −1 for n = 1, 2
    diff = cs - sn
    diff *= odd
    s_out = sn + diff  # S, or C where n is odd
    c_out = cs - diff  # C, or S where n is odd
    s_out *= sign_s
    c_out *= sign_c
    big = np.abs(x) > _TRIG_MAX
    if big.any():
        s_out[big] = np.sin(x[big])
        c_out[big] = np.cos(x[big])
    return s_out, c_out


class UnsupportedChain(Exception):
    """The robot is not a chain the kernel rewrites (see :class:`ChainKernel`)."""


class ChainKernel:
    """Vectorised forward kinematics and task Jacobian of one robot.

    Built once per robot (:func:`chain_kernel` caches it).
    The chain from the world to the end-effector frame is
    ``C_1 Z_1(q_{c_1}) C_2 Z_2(q_{c_2}) ⋯ C_s Z_s(q_{c_s}) C_tip`` (see the
    module docstring); ``steps`` are the moving joints that support the frame,
    in chain order, ``cols[i]`` the column of ``J`` (index in ``q``) of step i.
    Moving joints that do not support the frame have a zero column, as in
    Pinocchio.  Translations are stored divided by ``length_scale`` (and
    prismatic values are divided by it too), so positions come out in units of
    the length scale and the linear Jacobian rows are unit-free directly.

    Raises :class:`UnsupportedChain` for anything else.
    """

    def __init__(self, robot: Robot, check: bool = True) -> None:
        model = robot.model
        self.n, self.m = robot.n, robot.m
        self.rows = np.asarray(robot.rows, dtype=np.int64)
        self.length_scale = float(robot.length_scale)
        L = self.length_scale
        moving = {int(j): k for k, j in enumerate(robot.joint_ids)}
        frame = model.frames[robot.frame_id]
        chain = [int(j) for j in model.supports[frame.parentJoint]][1:]
        data = model.createData()
        pin.forwardKinematics(model, data, robot.q_ref)  # liMi of the joints that do not move
        accR, accp = np.eye(3), np.zeros(3)  # constant part accumulated so far
        CR, Cp, kinds, cols = [], [], [], []
        for j in chain:
            if j in moving:
                ax = _joint_axis(model.joints[j])
                if ax is None:
                    raise UnsupportedChain(
                        f"joint {model.names[j]!r} ({model.joints[j].shortname()})"
                    )
                kind, a = ax
                A = _axis_frame(a)
                P = model.jointPlacements[j]
                CR.append(accR @ P.rotation @ A)
                Cp.append(accR @ P.translation + accp)
                kinds.append(kind)
                cols.append(moving[j])
                accR, accp = A.T.copy(), np.zeros(3)
            else:
                if "Mimic" in model.joints[j].shortname():  # moves with its primary
                    raise UnsupportedChain(f"mimic joint {model.names[j]!r}")
                M = data.liMi[j]
                accp = accR @ M.translation + accp
                accR = accR @ M.rotation
        tipR = accR @ frame.placement.rotation
        tipp = accR @ frame.placement.translation + accp
        s = len(kinds)
        self.steps = s
        self.CR = np.array(CR, dtype=float).reshape(s, 3, 3)
        self.Cp = np.array(Cp, dtype=float).reshape(s, 3) / L
        self.kinds = np.array(kinds, dtype=np.int64)
        self.cols = np.array(cols, dtype=np.int64)
        self.tipR = np.array(tipR, dtype=float)
        self.tipp = np.array(tipp, dtype=float) / L
        # rowpos[r]: the task row of frame-Jacobian row r (-1: not in the task).
        self.rowpos = np.full(6, -1, dtype=np.int64)
        self.rowpos[self.rows] = np.arange(self.m)
        self.k = min(self.m, self.n)
        if check:
            self._self_check(robot)

    # -- validation ------------------------------------------------------------
    def _self_check(self, robot: Robot) -> None:
        """Compare with Pinocchio at a few configurations; refuse the robot if they differ."""
        rng = np.random.default_rng(12345)
        lo, hi = robot.limits[:, 0], robot.limits[:, 1]
        Q = lo + (hi - lo) * rng.random((4, robot.n))
        J0, R0, p0 = jacobians_pinocchio(robot, Q)
        J1, R1, p1 = self.jacobians_numpy(Q)
        scale = 1.0 + np.abs(J0).max()
        if not (
            np.allclose(J1, J0, rtol=0, atol=1e-9 * scale)
            and np.allclose(R1, R0, rtol=0, atol=1e-9)
            and np.allclose(p1, p0, rtol=0, atol=1e-9 * (1.0 + np.abs(p0).max()))
        ):
            raise UnsupportedChain("kinematics differ from Pinocchio")

    # -- numpy kinematics --------------------------------------------------------
    def _entries(self, Qt: np.ndarray) -> tuple[list, list, list]:
        """Rotation, position (length-scale units) and the unit-free Jacobian of
        the configurations ``Qt`` (``(n, B)``: one row per joint), as nested
        lists of ``(B,)`` arrays or Python floats (entries constant over the batch).

        Entries are built functionally (no in-place updates of shared values),
        skipping the multiplications by exact 0 and ±1 that axis-aligned joints
        produce -- most of a UR5's placements.
        """
        R: list = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        p: list = [0.0, 0.0, 0.0]
        axes, origins = [], []
        rev = [i for i in range(self.steps) if self.kinds[i] == 0]
        if rev:  # all revolute joints at once: one call, (len(rev), B)
            sn_all, cs_all = sincos(Qt[self.cols[rev]])
            trig = {i: (sn_all[j], cs_all[j]) for j, i in enumerate(rev)}
        for i in range(self.steps):
            C, c = self.CR[i], self.Cp[i]
            p = [_lin([(1.0, p[r])] + [(c[x], R[r][x]) for x in range(3)]) for r in range(3)]
            R = [[_lin([(C[x, j], R[r][x]) for x in range(3)]) for j in range(3)] for r in range(3)]
            z = [R[0][2], R[1][2], R[2][2]]
            axes.append(z)
            origins.append(p)
            qi = Qt[self.cols[i]]
            if self.kinds[i] == 0:
                sq, cq = trig[i]
                R = [
                    [
                        _add(_mul(cq, R[r][0]), _mul(sq, R[r][1])),
                        _sub(_mul(cq, R[r][1]), _mul(sq, R[r][0])),
                        R[r][2],
                    ]
                    for r in range(3)
                ]
            else:
                d = qi * (1.0 / self.length_scale)
                p = [_add(p[r], _mul(d, z[r])) for r in range(3)]
        C, c = self.tipR, self.tipp
        pe = [_lin([(1.0, p[r])] + [(c[x], R[r][x]) for x in range(3)]) for r in range(3)]
        Re = [[_lin([(C[x, j], R[r][x]) for x in range(3)]) for j in range(3)] for r in range(3)]
        # Columns of the 6-row frame Jacobian (LOCAL_WORLD_ALIGNED, unit-free).
        zero = 0.0
        col6: list = [[zero] * 6 for _ in range(self.n)]
        for i in range(self.steps):
            z, o = axes[i], origins[i]
            if self.kinds[i] == 0:
                d = [_sub(pe[r], o[r]) for r in range(3)]
                v = [
                    _sub(_mul(z[1], d[2]), _mul(z[2], d[1])),
                    _sub(_mul(z[2], d[0]), _mul(z[0], d[2])),
                    _sub(_mul(z[0], d[1]), _mul(z[1], d[0])),
                ]
                col6[self.cols[i]] = v + list(z)
            else:
                # Unit-free joint coordinate q/L and unit-free rows x/L: the column is z.
                col6[self.cols[i]] = list(z) + [zero] * 3
        J = [[col6[c][r] for c in range(self.n)] for r in self.rows]
        return Re, pe, J

    def jacobians_numpy(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J (N, m, n), R (N, 3, 3), p (N, 3) metres)`` with numpy."""
        Q = np.asarray(Q, dtype=float)
        N = Q.shape[0]
        J = np.empty((N, self.m, self.n))
        R = np.empty((N, 3, 3))
        p = np.empty((N, 3))
        for a in range(0, N, NUMPY_BLOCK):
            b = min(N, a + NUMPY_BLOCK)
            Re, pe, Je = self._entries(np.ascontiguousarray(Q[a:b].T))
            for r in range(3):
                p[a:b, r] = pe[r]
                for c in range(3):
                    R[a:b, r, c] = Re[r][c]
            p[a:b] *= self.length_scale
            for r in range(self.m):
                for c in range(self.n):
                    J[a:b, r, c] = Je[r][c]
        return J, R, p

    def jacobians(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J, R, p)`` with the compiled kernel when available, else numpy."""
        nb = numba_kernels() if backend() == "numba" else None
        if nb is None:
            return self.jacobians_numpy(Q)
        Q = np.ascontiguousarray(Q, dtype=float)
        N = Q.shape[0]
        J = np.empty((N, self.m, self.n))
        R = np.empty((N, 3, 3))
        p = np.empty((N, 3))
        nb.chain_jacobians(Q, *self.numba_args(), J, R, p)
        return J, R, p

    def numba_args(self) -> tuple:
        """The constant arrays the compiled kernels take, in their order."""
        return (
            self.CR,
            self.Cp,
            self.kinds,
            self.cols,
            self.tipR,
            self.tipp,
            self.rowpos,
            self.length_scale,
        )

    # -- numpy measures ------------------------------------------------------------
    def evaluate_numpy(self, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
        """:func:`evaluate` with the numpy backend."""
        Q = np.asarray(Q, dtype=float)
        N = Q.shape[0]
        out = _empty_batch(N)
        for a in range(0, N, NUMPY_BLOCK):
            b = min(N, a + NUMPY_BLOCK)
            Re, pe, Je = self._entries(np.ascontiguousarray(Q[a:b].T))
            B = b - a
            for r in range(3):
                out.position[a:b, r] = pe[r]
                for c in range(3):
                    out.rotation[a:b, r, c] = Re[r][c]
            G = _gram(Je, B, self.m, self.n)
            lam, off = _jacobi_numpy(G, B, NUMPY_JACOBI_SWEEPS)
            ok = _screen(
                lam,
                off,
                generic_rank,
                tol,
                self.n,
                out.sigma_max[a:b],
                out.sigma_min[a:b],
                out.manipulability[a:b],
                out.rank[a:b],
            )
            bad = np.flatnonzero(~ok)
            if bad.size:
                Jb = np.empty((bad.size, self.m, self.n))
                for r in range(self.m):
                    for c in range(self.n):
                        e = Je[r][c]
                        Jb[:, r, c] = e[bad] if isinstance(e, np.ndarray) else e
                _svd_into(Jb, generic_rank, tol, a + bad, out)
        out.position *= self.length_scale
        return out

    def evaluate_numba(self, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
        """:func:`evaluate` with the compiled kernel."""
        nb = numba_kernels()
        Q = np.ascontiguousarray(Q, dtype=float)
        N = Q.shape[0]
        out = _empty_batch(N)
        ok = np.empty(N, dtype=np.bool_)
        nb.chain_evaluate(
            Q,
            *self.numba_args(),
            int(generic_rank),
            float(tol),
            out.sigma_max,
            out.sigma_min,
            out.manipulability,
            out.rank,
            out.rotation,
            out.position,
            ok,
        )
        bad = np.flatnonzero(~ok)
        if bad.size:
            Jb = np.empty((bad.size, self.m, self.n))
            nb.chain_jacobians(
                Q[bad], *self.numba_args(), Jb, np.empty((bad.size, 3, 3)), np.empty((bad.size, 3))
            )
            _svd_into(Jb, generic_rank, tol, bad, out)
        return out


def chain_kernel(robot: Robot) -> ChainKernel | None:
    """The robot's :class:`ChainKernel` (built once per robot), or
    ``None`` when its chain is not supported (Pinocchio is used then)."""
    # Robots are immutable and hash by identity: one kernel per robot object.
    if robot not in _KERNELS:
        try:
            _KERNELS[robot] = ChainKernel(robot)
        except UnsupportedChain as exc:
            _KERNELS[robot] = None
            _UNSUPPORTED[robot] = str(exc)
    return _KERNELS[robot]


_KERNELS: weakref.WeakKeyDictionary[Robot, ChainKernel | None] = weakref.WeakKeyDictionary()
_UNSUPPORTED: weakref.WeakKeyDictionary[Robot, str] = weakref.WeakKeyDictionary()


# ---------------------------------------------------------------------------
# Small helpers of the numpy kernel: values are Python floats (constant over
# the batch) or (B,) arrays; results never alias a mutable buffer.
# ---------------------------------------------------------------------------
def _mul(a: Number, b: Number) -> Number:
    if isinstance(a, float):
        a, b = b, a
    if isinstance(b, float):
        if isinstance(a, float):
            return a * b
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
        if b == -1.0:
            return -a
        return a * b
    return a * b


def _add(a: Number, b: Number) -> Number:
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return a + b


def _sub(a: Number, b: Number) -> Number:
    if isinstance(b, float) and b == 0.0:
        return a
    if isinstance(a, float) and a == 0.0:
        return -b
    return a - b


def _lin(terms: list) -> Number:
    """``Σ coef · value`` over ``(float coef, value)`` pairs, folding constants."""
    const = 0.0
    arr = None
    fresh = False  # arr is a temporary of ours (safe to update in place)
    for coef, v in terms:
        coef = float(coef)
        if coef == 0.0:
            continue
        if isinstance(v, float):
            const += coef * v
            continue
        if arr is None:
            if coef == 1.0:
                arr, fresh = v, False
            else:
                arr, fresh = v * coef, True
        else:
            if not fresh:
                arr, fresh = arr.copy(), True
            if coef == 1.0:
                arr += v
            elif coef == -1.0:
                arr -= v
            else:
                arr += v * coef
    if arr is None:
        return const
    if const != 0.0:
        arr = arr + const
    return arr


def _gram(J: list, B: int, m: int, n: int) -> list:
    """Upper triangle of ``J Jᵀ`` (m ≤ n) or ``Jᵀ J`` as fresh ``(B,)`` arrays."""
    if m <= n:
        vec = [[J[r][c] for c in range(n)] for r in range(m)]
    else:
        vec = [[J[r][c] for r in range(m)] for c in range(n)]
    k = len(vec)
    G: list = [[None] * k for _ in range(k)]
    for a in range(k):
        for b in range(a, k):
            acc: Number = 0.0
            for x, y in zip(vec[a], vec[b], strict=True):
                acc = _add(acc, _mul(x, y))
            # Always a fresh buffer: the Jacobi sweeps overwrite G in place and
            # a one-term sum may alias a Jacobian entry.
            G[a][b] = np.full(B, acc) if isinstance(acc, float) else np.array(acc, dtype=float)
    return G


def _jacobi_numpy(G: list, B: int, sweeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of the symmetric matrices whose upper triangle is ``G``
    (fresh ``(B,)`` arrays, overwritten) by ``sweeps`` cyclic Jacobi sweeps.

    Returns ``λ`` ``(k, B)`` (unsorted: the final diagonal) and the Frobenius
    norm of the remaining off-diagonal part, which bounds each λ's error (Weyl).
    Rotation (p, q) zeroes ``a_pq`` with ``t = tan θ = sgn(d)·2a_pq / (|d| + √(d² + 4a_pq²))``,
    ``d = a_qq − a_pp`` (the smaller root: |θ| ≤ π/4, which makes the sweep converge).
    """
    k = len(G)
    t1, t2, t, c, s = (np.empty(B) for _ in range(5))
    for _ in range(sweeps):
        for p in range(k - 1):
            for q in range(p + 1, k):
                apq, app, aqq = G[p][q], G[p][p], G[q][q]
                d = np.subtract(aqq, app, out=t2)
                np.multiply(apq, apq, out=t1)
                t1 *= 4.0
                np.multiply(d, d, out=c)
                t1 += c
                np.sqrt(t1, out=t1)
                np.abs(d, out=c)
                t1 += c
                t1 += _TINY  # a_pq = d = 0 gives t = 0, not 0/0
                np.copysign(2.0, d, out=t)  # sgn(d)·2 (sgn(+0) = +1: θ = π/4 when d = 0)
                t *= apq
                t /= t1
                np.multiply(t, t, out=c)
                c += 1.0
                np.sqrt(c, out=c)
                np.divide(1.0, c, out=c)
                np.multiply(t, c, out=s)
                np.multiply(t, apq, out=t1)
                app -= t1
                aqq += t1
                apq.fill(0.0)
                for r in range(k):
                    if r == p or r == q:
                        continue
                    ip, iq = (r, p) if r < p else (p, r), (r, q) if r < q else (q, r)
                    g, h = G[ip[0]][ip[1]], G[iq[0]][iq[1]]
                    np.multiply(c, g, out=t1)
                    np.multiply(s, h, out=t2)
                    t1 -= t2  # new a_rp = c g − s h
                    np.multiply(s, g, out=t2)
                    h *= c
                    h += t2  # new a_rq = s g + c h
                    G[ip[0]][ip[1]] = t1
                    t1 = g  # reuse the old buffer
    lam = np.empty((k, B))
    off2 = np.zeros(B)
    for p in range(k):
        lam[p] = G[p][p]
        for q in range(p + 1, k):
            np.multiply(G[p][q], G[p][q], out=t1)
            off2 += t1
    return lam, np.sqrt(2.0 * off2)


def _screen(
    lam: np.ndarray,
    off: np.ndarray,
    rg: int,
    tol: float,
    n: int,
    smax: np.ndarray,
    smin: np.ndarray,
    manip: np.ndarray,
    rank: np.ndarray,
) -> np.ndarray:
    """Measures from Gram eigenvalues, written where the screen accepts them.

    ``lam`` ``(k, B)``: eigenvalues of G in any order; ``off``: a bound of the
    eigen solver's error (Jacobi's remaining off-diagonal norm, 0 for LAPACK).
    Each λ is within ``δ = off + GRAM_ERROR·(n + k)·eps·trace G`` of the exact
    σ².  A sample is accepted when ``δ ≤ SCREEN_ACCURACY·λ_{r_g}`` (σ_{r_g},
    and a fortiori σ_1, then within SCREEN_ACCURACY/2 relative) and no λ_i is
    within ``2δ`` of the rank threshold ``tol²·λ_1`` (the count is then exact).
    Returns the accepted mask; the caller gives the others a full SVD.
    """
    k, B = lam.shape
    if rg == k:
        # The usual case needs no sort: λ_1 = max, λ_{r_g} = min, Π over all.
        lam1, lrg = lam.max(axis=0), lam.min(axis=0)
    else:
        srt = np.sort(lam, axis=0)[::-1]  # descending
        lam1 = srt[0]
        lrg = srt[rg - 1] if rg > 0 else np.zeros(B)
    delta = np.abs(lam).sum(axis=0)
    delta *= GRAM_ERROR * (n + k) * _EPS
    delta += off
    thr = (tol * tol) * lam1
    ok = lam1 > 0
    ok &= delta <= SCREEN_ACCURACY * lrg if rg > 0 else True
    two_delta = 2.0 * delta
    for i in range(k):
        ok &= np.abs(lam[i] - thr) > two_delta
    good = np.flatnonzero(ok)
    smax[good] = np.sqrt(lam1[good])
    smin[good] = np.sqrt(np.maximum(lrg[good], 0.0)) if rg > 0 else 0.0
    lg = np.maximum(lam[:, good], 0.0)
    if rg == k:
        manip[good] = np.sqrt(np.prod(lg, axis=0))
    else:
        manip[good] = np.prod(np.sqrt(srt[:rg, good].clip(0.0)), axis=0)
    rank[good] = np.sum(lg > thr[good], axis=0)
    return ok


def _svd_into(J: np.ndarray, rg: int, tol: float, where: np.ndarray, out: Batch) -> None:
    smax, smin, manip, rank = measures(J, rg, tol)
    out.sigma_max[where] = smax
    out.sigma_min[where] = smin
    out.manipulability[where] = manip
    out.rank[where] = rank


def _empty_batch(N: int) -> Batch:
    return Batch(
        np.empty(N),
        np.empty(N),
        np.empty(N),
        np.empty(N, dtype=np.int64),
        np.empty((N, 3, 3)),
        np.empty((N, 3)),
    )


def fast_measures(J: np.ndarray, generic_rank: int, tol: float) -> tuple[np.ndarray, ...]:
    """:func:`measures` through the Gram screen (same results within 1e-6
    relative, identical ranks), for Jacobians computed elsewhere."""
    J = np.asarray(J, dtype=float)
    N, m, n = J.shape
    out = _empty_batch(N)
    if N == 0:
        return out.sigma_max, out.sigma_min, out.manipulability, out.rank
    nb = numba_kernels() if backend() == "numba" else None
    if nb is not None:
        ok = np.empty(N, dtype=np.bool_)
        nb.gram_measures(
            np.ascontiguousarray(J),
            generic_rank,
            tol,
            out.sigma_max,
            out.sigma_min,
            out.manipulability,
            out.rank,
            ok,
        )
    else:
        G = J @ J.transpose(0, 2, 1) if m <= n else J.transpose(0, 2, 1) @ J
        lam = np.linalg.eigvalsh(G).T
        ok = _screen(
            lam,
            np.zeros(N),
            generic_rank,
            tol,
            n,
            out.sigma_max,
            out.sigma_min,
            out.manipulability,
            out.rank,
        )
    bad = np.flatnonzero(~ok)
    if bad.size:
        _svd_into(J[bad], generic_rank, tol, bad, out)
    return out.sigma_max, out.sigma_min, out.manipulability, out.rank


# ---------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------
def prepare(robot: Robot) -> str:
    """Build the robot's kernel and load the compiled code now (numba: ~1 s from
    the on-disk cache, ~10 s the very first time) rather than at the first
    :func:`evaluate`.  Call it before forking worker processes, which then
    inherit both.  Returns the backend in use."""
    name = backend()
    if name != "pinocchio" and chain_kernel(robot) is not None:
        Q = robot.sample(np.random.default_rng(0), 2)
        evaluate(robot, Q, min(robot.m, robot.n), 1e-6)
    return name


def jacobians(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-free task Jacobians ``(N, m, n)``, rotations and positions (m) of many
    configurations: the chain kernel when the robot allows, Pinocchio otherwise."""
    Q = np.asarray(Q, dtype=float)
    name = backend()
    kernel = chain_kernel(robot) if name != "pinocchio" else None
    if kernel is None or (name == "numpy" and Q.shape[0] < NUMPY_MIN_BATCH):
        return jacobians_pinocchio(robot, Q)
    return kernel.jacobians(Q)


def evaluate(robot: Robot, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
    """Measures of every row of ``Q`` (``(N, n)``, rad / m).

    σ_1, σ_{r_g}, Π_{i≤r_g} σ_i of the unit-free task Jacobian, its numerical
    rank (σ_i > tol·σ_1), and the frame's rotation and position (metres).
    Uses the chain kernel and the Gram screen when the robot allows (see the
    module docstring), Pinocchio and a full SVD otherwise.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.n:
        raise ValueError(f"Q must have shape (N, {robot.n}), got {Q.shape}")
    name = backend()
    kernel = chain_kernel(robot) if name != "pinocchio" else None
    if kernel is None or (name == "numpy" and Q.shape[0] < NUMPY_MIN_BATCH):
        return evaluate_reference(robot, Q, generic_rank, tol)
    if name == "numba":
        return kernel.evaluate_numba(Q, generic_rank, tol)
    return kernel.evaluate_numpy(Q, generic_rank, tol)
