"""The chain kernel: a serial chain rewritten once per robot for fast batched
forward kinematics and task Jacobians.

A serial chain of 1-DOF joints (revolute or prismatic about any fixed axis,
continuous joints included) is rewritten as

    ᵒT_frame(q) = C_1 · Z_1(q_1) · C_2 · Z_2(q_2) ⋯ C_s · Z_s(q_s) · C_tip,

where every ``C`` is a constant rigid transform (joint placements, the joints
that do not move at their ``q_ref`` value, a rotation taking the joint axis to
z, the frame placement) and ``Z`` is a rotation about z (revolute) or a
translation along z (prismatic).  Forward kinematics is then a few
multiply-adds per joint on ``(N,)`` arrays (numpy) or in a compiled loop
(numba), and the frame Jacobian in ``LOCAL_WORLD_ALIGNED`` follows from the
joint axes ``z_k`` and origins ``o_k`` in world axes: revolute
``[z_k × (p − o_k); z_k]``, prismatic ``[z_k; 0]``.  Chains the rewrite does
not cover (helical, mimic or multi-DOF joints that move, …) are refused with
:class:`UnsupportedChain`; the kernel also checks itself against Pinocchio
when it is built and refuses the robot if they differ.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from singscan.kernels.backend import require_numba
from singscan.kernels.folding import add, lin, mul, sub
from singscan.kernels.program import compile_entries
from singscan.kernels.reference import jacobians_pinocchio
from singscan.kernels.trig import sincos
from singscan.model.robot import Robot

#: Configurations per block inside the numpy kernel: large enough that numpy's
#: per-call overhead (~1 µs × ~4000 calls a block) is small, small enough that
#: the ~60 live ``(B,)`` arrays stay in cache (measured: 16384 beats 4096 and 32768).
NUMPY_BLOCK = 16384


def axis_frame(a: np.ndarray) -> np.ndarray:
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


def joint_axis(jmodel: Any) -> tuple[int, np.ndarray] | None:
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
                ax = joint_axis(model.joints[j])
                if ax is None:
                    raise UnsupportedChain(
                        f"joint {model.names[j]!r} ({model.joints[j].shortname()})"
                    )
                kind, a = ax
                A = axis_frame(a)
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
        self._program: Callable[[np.ndarray], tuple[list, list, list]] | None = None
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
    def entries(self, Qt: np.ndarray) -> tuple[list, list, list]:
        """Rotation, position (length-scale units) and the unit-free Jacobian of
        the configurations ``Qt`` (``(n, B)``: one row per joint), as nested
        lists of ``(B,)`` arrays or Python floats (entries constant over the batch).

        The arithmetic of :meth:`entries_reference`, compiled once per kernel into
        a straight-line program (:mod:`~singscan.kernels.program`): the same
        operations on the same operands, so the same numbers, bit for bit, for a
        fraction of the per-call cost.
        """
        if self._program is None:
            self._program = compile_entries(self.entries_reference, sincos)
        return self._program(Qt)

    def entries_reference(self, Qt: Any, trig: Any = sincos) -> tuple[list, list, list]:
        """:meth:`entries` computed directly (``trig``: the sin/cos function).

        Entries are built functionally (no in-place updates of shared values),
        skipping the multiplications by exact 0 and ±1 that axis-aligned joints
        produce -- most of a UR5's placements.
        """
        R: list = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        p: list = [0.0, 0.0, 0.0]
        axes, origins = [], []
        rev = [i for i in range(self.steps) if self.kinds[i] == 0]
        if rev:  # all revolute joints at once: one call, (len(rev), B)
            sn_all, cs_all = trig(Qt[self.cols[rev]])
            trig = {i: (sn_all[j], cs_all[j]) for j, i in enumerate(rev)}
        for i in range(self.steps):
            C, c = self.CR[i], self.Cp[i]
            p = [lin([(1.0, p[r])] + [(c[x], R[r][x]) for x in range(3)]) for r in range(3)]
            R = [[lin([(C[x, j], R[r][x]) for x in range(3)]) for j in range(3)] for r in range(3)]
            z = [R[0][2], R[1][2], R[2][2]]
            axes.append(z)
            origins.append(p)
            qi = Qt[self.cols[i]]
            if self.kinds[i] == 0:
                sq, cq = trig[i]
                R = [
                    [
                        add(mul(cq, R[r][0]), mul(sq, R[r][1])),
                        sub(mul(cq, R[r][1]), mul(sq, R[r][0])),
                        R[r][2],
                    ]
                    for r in range(3)
                ]
            else:
                d = qi * (1.0 / self.length_scale)
                p = [add(p[r], mul(d, z[r])) for r in range(3)]
        C, c = self.tipR, self.tipp
        pe = [lin([(1.0, p[r])] + [(c[x], R[r][x]) for x in range(3)]) for r in range(3)]
        Re = [[lin([(C[x, j], R[r][x]) for x in range(3)]) for j in range(3)] for r in range(3)]
        # Columns of the 6-row frame Jacobian (LOCAL_WORLD_ALIGNED, unit-free).
        zero = 0.0
        col6: list = [[zero] * 6 for _ in range(self.n)]
        for i in range(self.steps):
            z, o = axes[i], origins[i]
            if self.kinds[i] == 0:
                d = [sub(pe[r], o[r]) for r in range(3)]
                v = [
                    sub(mul(z[1], d[2]), mul(z[2], d[1])),
                    sub(mul(z[2], d[0]), mul(z[0], d[2])),
                    sub(mul(z[0], d[1]), mul(z[1], d[0])),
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
            Re, pe, Je = self.entries(np.ascontiguousarray(Q[a:b].T))
            for r in range(3):
                p[a:b, r] = pe[r]
                for c in range(3):
                    R[a:b, r, c] = Re[r][c]
            p[a:b] *= self.length_scale
            for r in range(self.m):
                for c in range(self.n):
                    J[a:b, r, c] = Je[r][c]
        return J, R, p

    def jacobians_numba(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J (N, m, n), R (N, 3, 3), p (N, 3) metres)`` with the compiled kernel.

        Raises:
            MissingExtraError: numba is not importable.
        """
        nb = require_numba()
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


# The kernel of each robot, by identity: a Robot is an immutable value (other held
# joints make another Robot), so its kernel never goes stale.
_KERNELS: weakref.WeakKeyDictionary[Robot, tuple[ChainKernel | None, str | None]] = (
    weakref.WeakKeyDictionary()
)


def _cached(robot: Robot) -> tuple[ChainKernel | None, str | None]:
    entry = _KERNELS.get(robot)
    if entry is None:
        try:
            entry = (ChainKernel(robot), None)
        except UnsupportedChain as exc:
            entry = (None, str(exc))
        _KERNELS[robot] = entry
    return entry


def chain_kernel(robot: Robot) -> ChainKernel | None:
    """The robot's :class:`ChainKernel`, built on first use and kept while the
    robot lives, or ``None`` when its chain is not supported (Pinocchio is used
    then; :func:`unsupported_reason` says why)."""
    return _cached(robot)[0]


def unsupported_reason(robot: Robot) -> str | None:
    """Why :func:`chain_kernel` refuses the robot (e.g. the first joint it
    cannot rewrite), or ``None`` when the robot has a kernel."""
    return _cached(robot)[1]
