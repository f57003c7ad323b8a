"""The Gram/Jacobi screen: singular-value measures of many small Jacobians
without an SVD each, exact where it accepts, an SVD where it does not.

With ``k = min(m, n)`` the Gram matrix ``G = J Jᵀ`` (``m ≤ n``) or ``Jᵀ J`` has
eigenvalues ``λ_i = σ_i²``.  They are found by cyclic Jacobi rotations,
vectorised over the batch (LAPACK costs ~2.5 µs per 6×6 ``eigvalsh`` and
~4.6 µs per ``svd`` here, mostly per-matrix overhead).  Forming ``G`` and
rotating it move each λ by at most
``δ = ‖offdiag‖_F + GRAM_ERROR·(n + k)·eps·trace G`` (Weyl; the last term
bounds the rounding), so σ_i is known to relative ``δ / (2 λ_i)``: excellent
where ``σ_{r_g}/σ_1`` is not tiny, useless near a singularity.  A sample is
therefore *accepted* only if ``δ ≤ SCREEN_ACCURACY·λ_{r_g}`` (σ_min, σ_max,
manipulability then within 5e-8 relative) and every ``λ_i`` is farther than
``2δ`` from the rank threshold ``tol²·λ_1`` (so the rank is the exact count).
The others -- near-singular samples, ``σ_{r_g}/σ_1`` below ~4e-4 for a 6×6
arm, about 1–2 % of a uniform UR5 sweep -- get a full SVD of their Jacobian:
``numpy.linalg.svd`` exactly like the reference, or with numba the compiled
one-sided Jacobi SVD (:func:`singscan.kernels.compiled.singular_values`), as
accurate (``|Δσ_i| ≲ n·eps·σ_1``) but not bit for bit LAPACK's.
"""

from __future__ import annotations

import numpy as np

from singscan.kernels.backend import backend_for, numba_module
from singscan.kernels.batch import empty_batch
from singscan.kernels.folding import Number, add, mul
from singscan.kernels.reference import svd_into
from singscan.measures.metrics import RANK_FLOOR

#: Relative accuracy demanded of the Gram-matrix eigenvalue λ_{r_g} before the
#: screen trusts it (σ then carries half of it: 5e-8, 20× inside the 1e-6 promise).
SCREEN_ACCURACY = 1e-7
#: Rounding of G and of the Jacobi rotations, in units of (n + k)·eps·trace(G).
#: Forming G rounds its entries by ≲ n/2·eps·|J_a||J_b| (‖ΔG‖_F ≤ n/2·eps·trace),
#: the rotations add a few eps·‖G‖.  Measured on 16k random UR5, Panda and
#: PUMA configurations: ≤ 5.3 eps·trace, i.e. ≤ 0.44 of this allowance.
GRAM_ERROR = 2.0
#: Cyclic Jacobi sweeps of the numpy backend (quadratic convergence: 5 sweeps
#: bring a 6×6 Gram matrix to ‖offdiag‖ ~ 1e-17 λ_1 on the shipped robots;
#: a sample that is not there yet fails the screen and gets an SVD).
NUMPY_JACOBI_SWEEPS = 5

_EPS = float(np.finfo(float).eps)
_TINY = float(np.finfo(float).tiny)


def gram_upper(J: list, B: int, m: int, n: int) -> list:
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
                acc = add(acc, mul(x, y))
            # Always a fresh buffer: the Jacobi sweeps overwrite G in place and
            # a one-term sum may alias a Jacobian entry.
            G[a][b] = np.full(B, acc) if isinstance(acc, float) else np.array(acc, dtype=float)
    return G


def jacobi_eigenvalues(G: list, B: int, sweeps: int) -> tuple[np.ndarray, np.ndarray]:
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


def certified_measures(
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
    thr = (tol * tol) * np.maximum(lam1, RANK_FLOOR * RANK_FLOOR)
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


def fast_measures(
    J: np.ndarray, generic_rank: int, tol: float, backend: str | None = None
) -> tuple[np.ndarray, ...]:
    """The reference :func:`~singscan.kernels.reference.measures` through the
    Gram screen, for Jacobians computed elsewhere: the same values within 1e-6
    relative (or ~1e-14·σ_1 where σ is that small: the rejected samples' SVD is the
    compiled one with numba) and the same ranks, an SVD only for the samples the
    screen rejects.

    Args:
        J: ``(N, m, n)`` unit-free Jacobians.
        generic_rank: r_g, the index of σ_min (0 ≤ r_g ≤ min(m, n)).
        tol: relative rank tolerance (σ_i > tol·max(σ_1, 1) counts).
        backend: see :func:`~singscan.kernels.backend.backend_for` (by ``N``); the
            Gram eigenvalues come from the compiled Jacobi (numba) or from
            LAPACK ``eigvalsh`` (numpy, pinocchio).

    Returns:
        ``(σ_1, σ_{r_g}, Π_{i≤r_g} σ_i, rank)``, each ``(N,)``.
    """
    J = np.asarray(J, dtype=float)
    N, m, n = J.shape
    out = empty_batch(N)
    if N == 0:
        return out.sigma_max, out.sigma_min, out.manipulability, out.rank
    nb = numba_module() if backend_for(backend, N, reuse_loaded=True) == "numba" else None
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
        ok = certified_measures(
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
        svd_into(J[bad], generic_rank, tol, bad, out, nb.singular_values if nb else None)
    return out.sigma_max, out.sigma_min, out.manipulability, out.rank
