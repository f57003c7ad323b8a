"""Compiled (numba) kernels of :mod:`singscan.kernels`: optional, installed with
``singscan[fast]``, imported lazily by :func:`singscan.kernels.backend.numba_module`.

Same mathematics as :class:`singscan.kernels.chain.ChainKernel` and the Gram
screen of :mod:`singscan.kernels.screen` (read their docstrings first), compiled:

* kinematics ``T ← T·C_i`` then ``T ← T·Rz(q)`` (revolute) or
  ``T ← T·Tz(q/L)`` (prismatic) along the chain, positions in units of the
  length scale ``L``; Jacobian columns ``[z_i × (p − o_i); z_i]`` or ``[z_i/L; 0]``;
* eigenvalues of the Gram matrix by cyclic Jacobi, the remaining
  off-diagonal Frobenius norm bounding their error; the caller redoes the
  samples the screen rejects with a full SVD (:func:`singular_values`, a
  one-sided Jacobi SVD of the same lane layout, ~2.3x LAPACK's on 6×7).

Why the code looks like this: one configuration at a time, a 6×6 Jacobi
solve is a chain of ~90 dependent square roots and divisions (~3 µs here).
So configurations are processed in blocks of :data:`LANES`, stored
"structure of arrays" (``A[entry, lane]``), and every innermost loop runs
over the lanes with no branches -- LLVM turns those into SIMD code and the
latency chains of different lanes overlap.  sin/cos are fdlibm's polynomials
inline (glibc's scalar calls cost ~40 ns each on these machines).

``cache=True`` keeps the machine code on disk next to this file, so worker
processes and later runs do not compile again (~10 s the first time).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from singscan.measures.metrics import RANK_FLOOR

EPS = float(np.finfo(np.float64).eps)
#: :data:`singscan.kernels.screen.SCREEN_ACCURACY` (a copy: see the trig constants
#: below; tests/kernels/test_kernels_constants.py ties them).
SCREEN_ACCURACY = 1e-7
#: :data:`singscan.kernels.screen.GRAM_ERROR` (a copy, tied by the same test).
GRAM_ERROR = 2.0
#: Configurations per block (the block's working set stays in L1/L2).
LANES = 64
#: A block's Jacobi sweeps stop once every lane has ‖offdiag‖_F ≤ this × trace.
CONVERGED = 1e-18
MAX_SWEEPS = 12
#: Sweeps of the one-sided Jacobi SVD at most (:func:`singular_values`; ~6 suffice).
JACOBI_SVD_SWEEPS = 40
#: A rotation is skipped when every lane has |A_pq| ≤ this × trace (15 such
#: entries leave ‖offdiag‖_F ≤ 5.5e-19 × trace: converged).
SKIP = 1e-19

# fdlibm (k_sin.c, k_cos.c, e_rem_pio2.c): |error| ≤ ~1 ulp on |r| ≤ π/4.  Copies
# of singscan.kernels.trig's (numba freezes globals into the machine code it caches,
# keyed on this file alone), tied to them by tests/kernels/test_kernels_constants.py.
INVPIO2 = 6.36619772367581382433e-01
PIO2_1 = 1.57079632673412561417e00
PIO2_2 = 6.07710050630396597660e-11
PIO2_3 = 2.02226624871116645580e-21
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
#: Beyond this |x| the 3-part Cody–Waite reduction is not exact: use libm.
TRIG_MAX = 1e5

# error_model="numpy": no ZeroDivisionError checks, whose branches would stop
# LLVM from vectorising the lane loops (measured: 4x slower without it).
_jit = njit(cache=True, error_model="numpy")


@njit(cache=True, error_model="numpy", inline="always")
def _sincos(x):
    """(sin x, cos x), absolute error ~1e-16 for |x| ≤ TRIG_MAX."""
    k = math.floor(x * INVPIO2 + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    sn = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    pc = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + pc)
    n = np.int64(k) & 3
    if n & 1:
        sn, cs = cs, -sn
    if n & 2:
        sn, cs = -sn, -cs
    return sn, cs


@_jit
def sincos(x, s, c):
    """Elementwise (tests): s = sin x, c = cos x."""
    for i in range(x.shape[0]):
        s[i], c[i] = _sincos(x[i])
    _libm_beyond(x, s, c)


@_jit
def _libm_beyond(x, s, c):
    """Redo with libm the (rare) arguments beyond TRIG_MAX.  A separate pass,
    so that the main loops stay branch-free and vectorise."""
    for i in range(x.shape[0]):
        if not abs(x[i]) <= TRIG_MAX:
            s[i] = math.sin(x[i])
            c[i] = math.cos(x[i])


@_jit
def _block_kinematics(
    Q, start, nb, CR, Cp, kinds, cols, tipR, tipp, rowpos, L, SN, CS, R, T, p, Z, Og, J
):
    """Kinematics of rows ``start … start+nb`` of ``Q`` into lane arrays:
    ``R[3r+c, ln]`` frame rotation, ``p[r, ln]`` position (units of L), and the
    unit-free task Jacobian ``J[row·n + col, ln]``."""
    s = kinds.shape[0]
    n = Q.shape[1]
    # Joint functions: (sin, cos) of revolute joints, q/L of prismatic ones.
    for i in range(s):
        c = cols[i]
        if kinds[i] == 0:
            big = False
            for ln in range(nb):
                x = Q[start + ln, c]
                SN[i, ln], CS[i, ln] = _sincos(x)
                big |= not abs(x) <= TRIG_MAX
            if big:
                for ln in range(nb):
                    x = Q[start + ln, c]
                    if not abs(x) <= TRIG_MAX:
                        SN[i, ln], CS[i, ln] = math.sin(x), math.cos(x)
        else:
            for ln in range(nb):
                SN[i, ln] = Q[start + ln, c] / L
    for e in range(9):
        v = 1.0 if e % 4 == 0 else 0.0
        for ln in range(nb):
            R[e, ln] = v
    for r in range(3):
        for ln in range(nb):
            p[r, ln] = 0.0
    for i in range(s + 1):
        if i < s:
            C = CR[i]
            cp = Cp[i]
        else:
            C = tipR
            cp = tipp
        # p ← p + R cp ; R ← R C
        for r in range(3):
            a0, a1, a2 = cp[0], cp[1], cp[2]
            for ln in range(nb):
                p[r, ln] += R[3 * r, ln] * a0 + R[3 * r + 1, ln] * a1 + R[3 * r + 2, ln] * a2
        for r in range(3):
            for c in range(3):
                b0, b1, b2 = C[0, c], C[1, c], C[2, c]
                for ln in range(nb):
                    T[3 * r + c, ln] = (
                        R[3 * r, ln] * b0 + R[3 * r + 1, ln] * b1 + R[3 * r + 2, ln] * b2
                    )
        for e in range(9):
            for ln in range(nb):
                R[e, ln] = T[e, ln]
        if i == s:
            break
        for r in range(3):
            for ln in range(nb):
                Z[i, r, ln] = R[3 * r + 2, ln]
                Og[i, r, ln] = p[r, ln]
        if kinds[i] == 0:
            for r in range(3):
                for ln in range(nb):
                    a = R[3 * r, ln]
                    b = R[3 * r + 1, ln]
                    R[3 * r, ln] = CS[i, ln] * a + SN[i, ln] * b
                    R[3 * r + 1, ln] = CS[i, ln] * b - SN[i, ln] * a
        else:
            for r in range(3):
                for ln in range(nb):
                    p[r, ln] += SN[i, ln] * R[3 * r + 2, ln]
    # Jacobian: zero (moving joints that do not support the frame), then columns.
    for e in range(J.shape[0]):
        for ln in range(nb):
            J[e, ln] = 0.0
    for i in range(s):
        c = cols[i]
        if kinds[i] == 0:
            for r in range(6):
                row = rowpos[r]
                if row < 0:
                    continue
                e = row * n + c
                if r >= 3:
                    for ln in range(nb):
                        J[e, ln] = Z[i, r - 3, ln]
                else:
                    u, w = (r + 1) % 3, (r + 2) % 3  # (z × d)_r = z_u d_w − z_w d_u
                    for ln in range(nb):
                        J[e, ln] = Z[i, u, ln] * (p[w, ln] - Og[i, w, ln]) - Z[i, w, ln] * (
                            p[u, ln] - Og[i, u, ln]
                        )
        else:
            for r in range(3):
                row = rowpos[r]
                if row >= 0:
                    e = row * n + c
                    for ln in range(nb):
                        J[e, ln] = Z[i, r, ln]  # unit-free q/L and x/L: the column is z


@_jit
def _store_pose(R, p, L, start, nb, Rout, pout):
    """Copy a block's lane arrays out: rotations and positions (back to metres)."""
    for ln in range(nb):
        k = start + ln
        for r in range(3):
            pout[k, r] = p[r, ln] * L
            for c in range(3):
                Rout[k, r, c] = R[3 * r + c, ln]


@_jit
def chain_jacobians(Q, CR, Cp, kinds, cols, tipR, tipp, rowpos, L, Jout, Rout, pout):
    """Jacobians ``(N, m, n)``, rotations and positions (metres) of the rows of ``Q``."""
    N, n = Q.shape
    m = Jout.shape[1]
    s = kinds.shape[0]
    B = LANES
    SN = np.empty((max(s, 1), B))
    CS = np.empty((max(s, 1), B))
    R = np.empty((9, B))
    T = np.empty((9, B))
    p = np.empty((3, B))
    Z = np.empty((max(s, 1), 3, B))
    Og = np.empty((max(s, 1), 3, B))
    J = np.empty((m * n, B))
    for start in range(0, N, B):
        nb = min(B, N - start)
        _block_kinematics(
            Q, start, nb, CR, Cp, kinds, cols, tipR, tipp, rowpos, L, SN, CS, R, T, p, Z, Og, J
        )
        _store_pose(R, p, L, start, nb, Rout, pout)
        for ln in range(nb):
            k = start + ln
            for r in range(m):
                for c in range(n):
                    Jout[k, r, c] = J[r * n + c, ln]


@_jit
def _block_measures(J, m, n, nb, rg, tol, A, tri, X, D, lam, smax, smin, manip, rank, ok, start):
    """Screened measures of the lane Jacobians ``J[row·n + col, ln]`` (see
    :func:`singscan.kernels.screen.certified_measures`), written at ``start + ln``."""
    k = min(m, n)
    # Gram matrix, upper triangle: A[tri[a, b], ln].
    for a in range(k):
        for b in range(a, k):
            e = tri[a, b]
            for ln in range(nb):
                A[e, ln] = 0.0
            if m <= n:
                for c in range(n):
                    ea, eb = a * n + c, b * n + c
                    for ln in range(nb):
                        A[e, ln] += J[ea, ln] * J[eb, ln]
            else:
                for r in range(m):
                    ea, eb = r * n + a, r * n + b
                    for ln in range(nb):
                        A[e, ln] += J[ea, ln] * J[eb, ln]
    # trace (D[0]) and the error term of Gram rounding.
    for ln in range(nb):
        D[0, ln] = 0.0
    for a in range(k):
        e = tri[a, a]
        for ln in range(nb):
            D[0, ln] += abs(A[e, ln])
    # Cyclic Jacobi, rotation (p, q) zeroes A_pq:
    # t = tan θ = sgn(d)·2A_pq / (|d| + √(d² + 4A_pq²)), d = A_qq − A_pp (|θ| ≤ π/4).
    done = False
    for sweep in range(MAX_SWEEPS):
        for pp in range(k - 1):
            for qq in range(pp + 1, k):
                epq, epp, eqq = tri[pp, qq], tri[pp, pp], tri[qq, qq]
                # Late sweeps: skip a rotation that no lane needs (saves ~1 sweep).
                need = 0
                for ln in range(nb):  # integer OR: vectorises, a float max would not
                    need |= abs(A[epq, ln]) > SKIP * D[0, ln]
                if need == 0:
                    continue
                for ln in range(nb):
                    apq = A[epq, ln]
                    d = A[eqq, ln] - A[epp, ln]
                    t = 2.0 * apq / (abs(d) + math.sqrt(d * d + 4.0 * apq * apq) + 1e-300)
                    t = -t if d < 0.0 else t
                    # A lane that has converged here is left exactly as it is
                    # (t = 0: the identity, A_pq kept and counted in the error
                    # bound), so the block's other lanes never drive its entries
                    # towards denormals, which cost ~100 cycles each.
                    small = abs(apq) <= SKIP * D[0, ln]
                    t = 0.0 if small else t
                    # c is an int loop index above; numba types each assignment apart, mypy not.
                    c = 1.0 / math.sqrt(1.0 + t * t)  # type: ignore[assignment]
                    X[0, ln] = c
                    X[1, ln] = t * c
                    A[epp, ln] -= t * apq
                    A[eqq, ln] += t * apq
                    A[epq, ln] = apq if small else 0.0
                for r in range(k):
                    if r == pp or r == qq:
                        continue
                    erp = tri[min(r, pp), max(r, pp)]
                    erq = tri[min(r, qq), max(r, qq)]
                    for ln in range(nb):
                        g = A[erp, ln]
                        h = A[erq, ln]
                        A[erp, ln] = X[0, ln] * g - X[1, ln] * h
                        A[erq, ln] = X[1, ln] * g + X[0, ln] * h
        if sweep >= 3:
            worst = 0.0
            for ln in range(nb):
                o2 = 0.0
                for a in range(k - 1):
                    for b in range(a + 1, k):
                        v = A[tri[a, b], ln]
                        o2 += v * v
                D[1, ln] = math.sqrt(2.0 * o2)
                worst = max(worst, D[1, ln] - CONVERGED * D[0, ln])
            if worst <= 0.0:
                done = True
                break
    if not done:
        for ln in range(nb):
            o2 = 0.0
            for a in range(k - 1):
                for b in range(a + 1, k):
                    v = A[tri[a, b], ln]
                    o2 += v * v
            D[1, ln] = math.sqrt(2.0 * o2)
    # Screen, lane by lane (scalar code: sorting k ≤ 6 values).
    for ln in range(nb):
        for a in range(k):
            v = A[tri[a, a], ln]
            b = a
            while b > 0 and lam[b - 1] < v:
                lam[b] = lam[b - 1]
                b -= 1
            lam[b] = v
        lam1 = lam[0]
        trace = 0.0
        for a in range(k):
            trace += abs(lam[a])
        delta = D[1, ln] + GRAM_ERROR * (n + k) * EPS * trace
        thr = tol * tol * max(lam1, RANK_FLOOR * RANK_FLOOR)
        good = lam1 > 0.0
        rk = 0
        for a in range(k):
            if abs(lam[a] - thr) <= 2.0 * delta:
                good = False
            if lam[a] > thr:
                rk += 1
        if rg > 0 and not (delta <= SCREEN_ACCURACY * lam[rg - 1]):
            good = False
        j = start + ln
        ok[j] = good
        smax[j] = math.sqrt(max(lam1, 0.0))
        smin[j] = math.sqrt(max(lam[rg - 1], 0.0)) if rg > 0 else 0.0
        w = 1.0
        for a in range(rg):
            w *= math.sqrt(max(lam[a], 0.0))
        manip[j] = w
        rank[j] = rk


def _tri(k):
    tri = np.zeros((max(k, 1), max(k, 1)), dtype=np.int64)
    e = 0
    for a in range(k):
        for b in range(a, k):
            tri[a, b] = tri[b, a] = e
            e += 1
    return tri


TRI = [_tri(k) for k in range(7)]


@_jit
def _chain_evaluate(
    Q,
    CR,
    Cp,
    kinds,
    cols,
    tipR,
    tipp,
    rowpos,
    L,
    m,
    rg,
    tol,
    tri,
    smax,
    smin,
    manip,
    rank,
    Rout,
    pout,
    ok,
):
    N, n = Q.shape
    s = kinds.shape[0]
    k = min(m, n)
    B = LANES
    SN = np.empty((max(s, 1), B))
    CS = np.empty((max(s, 1), B))
    R = np.empty((9, B))
    T = np.empty((9, B))
    p = np.empty((3, B))
    Z = np.empty((max(s, 1), 3, B))
    Og = np.empty((max(s, 1), 3, B))
    J = np.empty((m * n, B))
    A = np.empty((max(k * (k + 1) // 2, 1), B))
    X = np.empty((2, B))
    D = np.empty((2, B))
    lam = np.empty(max(k, 1))
    for start in range(0, N, B):
        nb = min(B, N - start)
        _block_kinematics(
            Q, start, nb, CR, Cp, kinds, cols, tipR, tipp, rowpos, L, SN, CS, R, T, p, Z, Og, J
        )
        _store_pose(R, p, L, start, nb, Rout, pout)
        _block_measures(J, m, n, nb, rg, tol, A, tri, X, D, lam, smax, smin, manip, rank, ok, start)


def chain_evaluate(
    Q, CR, Cp, kinds, cols, tipR, tipp, rowpos, L, rg, tol, smax, smin, manip, rank, Rout, pout, ok
):
    """Kinematics and screened measures of the rows of ``Q``; ``ok[k]`` is False
    where the caller must redo sample k with a full SVD."""
    m = int(np.sum(rowpos >= 0))
    _chain_evaluate(
        Q,
        CR,
        Cp,
        kinds,
        cols,
        tipR,
        tipp,
        rowpos,
        L,
        m,
        int(rg),
        float(tol),
        TRI[min(m, Q.shape[1])],
        smax,
        smin,
        manip,
        rank,
        Rout,
        pout,
        ok,
    )


@_jit
def _gram_measures(J3, rg, tol, tri, smax, smin, manip, rank, ok):
    N, m, n = J3.shape
    k = min(m, n)
    B = LANES
    J = np.empty((m * n, B))
    A = np.empty((max(k * (k + 1) // 2, 1), B))
    X = np.empty((2, B))
    D = np.empty((2, B))
    lam = np.empty(max(k, 1))
    for start in range(0, N, B):
        nb = min(B, N - start)
        for r in range(m):
            for c in range(n):
                for ln in range(nb):
                    J[r * n + c, ln] = J3[start + ln, r, c]
        _block_measures(J, m, n, nb, rg, tol, A, tri, X, D, lam, smax, smin, manip, rank, ok, start)


def gram_measures(J, rg, tol, smax, smin, manip, rank, ok):
    """The screen on a stack of Jacobians ``(N, m, n)`` computed elsewhere."""
    _gram_measures(
        J, int(rg), float(tol), TRI[min(J.shape[1], J.shape[2])], smax, smin, manip, rank, ok
    )


@_jit
def _singular_values(J3, out):
    # One-sided (Hestenes) Jacobi on the k = min(m, n) rows of J (columns when
    # J is tall), LANES matrices at a time: each pair of vectors is rotated
    # until orthogonal to working precision; their norms are then the
    # singular values.  Accuracy as LAPACK's (|Δσ| ≲ n·eps·σ_1), so near a
    # singular set σ_min keeps its digits, which the Gram screen cannot.
    N, m, n = J3.shape
    tall = m > n
    k = n if tall else m
    p = m if tall else n
    B = LANES
    W = np.empty((k, p, B))
    a = np.empty(B)
    b = np.empty(B)
    g = np.empty(B)
    c = np.empty(B)
    s = np.empty(B)
    scale = np.empty(B)
    for start in range(0, N, B):
        nb = min(B, N - start)
        # Each matrix divided by its largest |entry| (a power of two: exact), so
        # that the squared norms neither overflow nor underflow at any scale.
        for ln in range(nb):
            big = 0.0
            for r in range(m):
                for q in range(n):
                    big = max(big, abs(J3[start + ln, r, q]))
            scale[ln] = 2.0 ** math.ceil(math.log2(big)) if 0.0 < big < math.inf else 1.0
        for i in range(k):
            for r in range(p):
                for ln in range(nb):
                    x = J3[start + ln, r, i] if tall else J3[start + ln, i, r]
                    W[i, r, ln] = x / scale[ln]
                for ln in range(nb, B):
                    W[i, r, ln] = 0.0
        for _sweep in range(JACOBI_SVD_SWEEPS):
            rotated = False
            for i in range(k - 1):
                for j in range(i + 1, k):
                    a.fill(0.0)
                    b.fill(0.0)
                    g.fill(0.0)
                    for r in range(p):
                        for ln in range(B):
                            x = W[i, r, ln]
                            y = W[j, r, ln]
                            a[ln] += x * x
                            b[ln] += y * y
                            g[ln] += x * y
                    need = False
                    for ln in range(B):
                        gg = g[ln]
                        if gg != 0.0 and abs(gg) > EPS * math.sqrt(a[ln] * b[ln]):
                            z = (b[ln] - a[ln]) / (2.0 * gg)
                            t = (1.0 if z >= 0.0 else -1.0) / (abs(z) + math.sqrt(1.0 + z * z))
                            cc = 1.0 / math.sqrt(1.0 + t * t)
                            c[ln] = cc
                            s[ln] = cc * t
                            need = True
                        else:
                            c[ln] = 1.0
                            s[ln] = 0.0
                    if need:
                        rotated = True
                        for r in range(p):
                            for ln in range(B):
                                x = W[i, r, ln]
                                y = W[j, r, ln]
                                W[i, r, ln] = c[ln] * x - s[ln] * y
                                W[j, r, ln] = s[ln] * x + c[ln] * y
            if not rotated:
                break
        for ln in range(nb):
            row = start + ln
            for i in range(k):
                acc = 0.0
                for r in range(p):
                    acc += W[i, r, ln] * W[i, r, ln]
                out[row, i] = math.sqrt(acc) * scale[ln]
            for i in range(1, k):  # descending, as LAPACK returns them
                v = out[row, i]
                j = i - 1
                while j >= 0 and out[row, j] < v:
                    out[row, j + 1] = out[row, j]
                    j -= 1
                out[row, j + 1] = v


def singular_values(J):
    """The singular values of a stack of matrices, by one-sided Jacobi.

    Args:
        J: ``(N, m, n)`` matrices (any finite scale: each is scaled by a power of
            two first).

    Returns:
        ``(N, min(m, n))`` singular values, descending: what
        ``numpy.linalg.svd(J, compute_uv=False)`` returns, to ``~n·eps·σ_1``.  A
        matrix with a NaN gets NaNs (LAPACK raises); a sweep count of
        :data:`JACOBI_SVD_SWEEPS` is never reached on finite input (~6 suffice).
    """
    J = np.ascontiguousarray(J, dtype=np.float64)
    out = np.empty((J.shape[0], min(J.shape[1], J.shape[2])))
    if out.size:
        _singular_values(J, out)
    return out
