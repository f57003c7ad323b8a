"""Batched measures with the chain kernel: kinematics, the Gram/Jacobi screen
and the SVD fallback put together, one function per fast backend."""

from __future__ import annotations

import numpy as np

from singscan.kernels.backend import require_numba
from singscan.kernels.batch import Batch, empty_batch
from singscan.kernels.chain import NUMPY_BLOCK, ChainKernel
from singscan.kernels.reference import svd_into
from singscan.kernels.screen import (
    NUMPY_JACOBI_SWEEPS,
    certified_measures,
    gram_upper,
    jacobi_eigenvalues,
)


def evaluate_numpy(kernel: ChainKernel, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
    """:func:`singscan.kernels.evaluate` with the numpy backend: blocks of
    :data:`~singscan.kernels.chain.NUMPY_BLOCK` rows, Jacobi on the Gram matrix,
    the screen, an SVD for the rejected rows."""
    Q = np.asarray(Q, dtype=float)
    N = Q.shape[0]
    out = empty_batch(N)
    for a in range(0, N, NUMPY_BLOCK):
        b = min(N, a + NUMPY_BLOCK)
        Re, pe, Je = kernel.entries(np.ascontiguousarray(Q[a:b].T))
        B = b - a
        for r in range(3):
            out.position[a:b, r] = pe[r]
            for c in range(3):
                out.rotation[a:b, r, c] = Re[r][c]
        G = gram_upper(Je, B, kernel.m, kernel.n)
        lam, off = jacobi_eigenvalues(G, B, NUMPY_JACOBI_SWEEPS)
        ok = certified_measures(
            lam,
            off,
            generic_rank,
            tol,
            kernel.n,
            out.sigma_max[a:b],
            out.sigma_min[a:b],
            out.manipulability[a:b],
            out.rank[a:b],
        )
        bad = np.flatnonzero(~ok)
        if bad.size:
            Jb = np.empty((bad.size, kernel.m, kernel.n))
            for r in range(kernel.m):
                for c in range(kernel.n):
                    e = Je[r][c]
                    Jb[:, r, c] = e[bad] if isinstance(e, np.ndarray) else e
            svd_into(Jb, generic_rank, tol, a + bad, out)
    out.position *= kernel.length_scale
    return out


def evaluate_numba(kernel: ChainKernel, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
    """:func:`singscan.kernels.evaluate` with the compiled kernel (kinematics,
    Gram, Jacobi and screen in one loop), an SVD for the rejected rows."""
    nb = require_numba()
    Q = np.ascontiguousarray(Q, dtype=float)
    N = Q.shape[0]
    out = empty_batch(N)
    ok = np.empty(N, dtype=np.bool_)
    nb.chain_evaluate(
        Q,
        *kernel.numba_args(),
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
        Jb = np.empty((bad.size, kernel.m, kernel.n))
        nb.chain_jacobians(
            Q[bad], *kernel.numba_args(), Jb, np.empty((bad.size, 3, 3)), np.empty((bad.size, 3))
        )
        svd_into(Jb, generic_rank, tol, bad, out, nb.singular_values)
    return out
