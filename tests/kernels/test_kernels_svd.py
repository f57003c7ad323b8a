"""The compiled one-sided Jacobi SVD (:func:`singscan.kernels.compiled.singular_values`)
against prescribed singular values and LAPACK's (``numpy.linalg.svd``).

Truth: Jacobians built as ``U diag(s) Vᵀ`` from random orthogonal ``U``, ``V``
and chosen ``s`` (so the exact singular values are known), and exactly
rank-deficient ones (a repeated column, a zero matrix).  A backward-stable SVD
gets each σ_i within ``c·n·eps·σ_1`` of the exact one; that is what is asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

from kernels_support import HAVE_NUMBA, SVD_NOISE
from singscan.kernels.backend import numba_module

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")

EPS = np.finfo(float).eps


def prescribed(rng, m, n, s):
    """``U diag(s) Vᵀ`` (``m × n``) with random orthogonal ``U``, ``V``."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = np.zeros((m, n))
    k = min(m, n)
    S[:k, :k] = np.diag(s)
    return U @ S @ V.T


@pytest.mark.parametrize("shape", [(6, 6), (6, 7), (7, 6), (3, 5), (2, 2), (1, 4), (6, 1)])
def test_prescribed_singular_values(shape):
    m, n = shape
    k = min(m, n)
    rng = np.random.default_rng(10 * m + n)
    # 131 matrices (not a multiple of the 64 lanes): σ from 1 down to 1e-15·σ_1,
    # a cluster of equal ones, and permuted orders.
    want, J = [], []
    for i in range(131):
        top = rng.uniform(0.2, 3.0)
        s = top * np.geomspace(1.0, 10.0 ** -(i % 16), k)
        if i % 5 == 0 and k > 2:
            s[1:3] = s[1]  # two equal singular values
        want.append(np.sort(s)[::-1])
        J.append(prescribed(rng, m, n, rng.permutation(s)))
    got = numba_module().singular_values(np.array(J))
    want = np.array(want)
    assert got.shape == (131, k)
    assert np.all(np.diff(got, axis=1) <= 0), "descending"
    # |Δσ_i| ≤ c·n·eps·σ_1 for the exact σ (the matrices themselves carry
    # rounding of that size from their construction).
    err = np.abs(got - want) / want[:, :1]
    assert err.max() < 50 * max(m, n) * EPS
    lapack = np.linalg.svd(np.array(J), compute_uv=False)
    assert np.all(np.abs(got - lapack) <= SVD_NOISE * lapack[:, :1])


def test_rank_deficient_and_zero():
    rng = np.random.default_rng(3)
    J = rng.standard_normal((70, 6, 7))
    J[:, :, 6] = J[:, :, 5]  # rank 6 of 6 rows, still full row rank
    J[:, 5, :] = 2.0 * J[:, 4, :]  # now rank 5: σ_6 = 0 exactly
    J[7] = 0.0
    got = numba_module().singular_values(J)
    scale = np.linalg.svd(J, compute_uv=False)[:, :1]
    assert np.all(got[:, 5] <= 50 * 7 * EPS * np.maximum(scale[:, 0], 1e-300))
    assert np.all(got[7] == 0.0)
    assert np.all(got[np.arange(70) != 7, 4] > 1e-3)


def test_empty_stack():
    got = numba_module().singular_values(np.zeros((0, 6, 6)))
    assert got.shape == (0, 6)


@pytest.mark.parametrize("scale", [1e-300, 1e-160, 1e80, 1e300])
def test_any_finite_scale(scale):
    """Squared norms of 1e160 would overflow and of 1e-160 underflow: each matrix
    is scaled by a power of two first, so σ scales exactly with it."""
    rng = np.random.default_rng(4)
    J = rng.standard_normal((70, 6, 7))
    want = np.linalg.svd(J, compute_uv=False)
    got = numba_module().singular_values(J * scale) / scale
    assert np.all(np.abs(got - want) <= SVD_NOISE * want[:, :1])
