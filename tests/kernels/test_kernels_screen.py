"""The Gram/Jacobi screen of :mod:`singscan.kernels.screen` against a full SVD.

σ_min, σ_max (and the manipulability) within 1e-6 relative of
``numpy.linalg.svd`` and identical ranks, on synthetic Jacobians with
prescribed singular values around the screen's and the rank tolerance's
thresholds; and the SVD fallback stays the exception on a real arm.
"""

from __future__ import annotations

import numpy as np
import pytest

from kernels_support import (
    BACKENDS,
    HAVE_NUMBA,
    TOL,
    assert_measures_equal,
    shipped_robots,
    synthetic,
)
from singscan.kernels import chain_kernel
from singscan.kernels.backend import numba_module
from singscan.kernels.batch import empty_batch
from singscan.kernels.screen import (
    GRAM_ERROR,
    NUMPY_JACOBI_SWEEPS,
    SCREEN_ACCURACY,
    certified_measures,
    fast_measures,
    gram_upper,
    jacobi_eigenvalues,
)


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


def test_screen_accepts_almost_everything(backend):
    """The SVD fallback is the exception (the speed depends on it)."""
    robot = shipped_robots()["ur5"]
    Q = robot.sample(np.random.default_rng(3), 20000)
    kernel = chain_kernel(robot)
    N = len(Q)
    out = empty_batch(N)
    if backend == "numba":
        ok = np.empty(N, dtype=bool)
        numba_module().chain_evaluate(
            Q,
            *kernel.numba_args(),
            6,
            TOL,
            out.sigma_max,
            out.sigma_min,
            out.manipulability,
            out.rank,
            out.rotation,
            out.position,
            ok,
        )
    else:
        _, _, Je = kernel.entries(np.ascontiguousarray(Q.T))
        lam, off = jacobi_eigenvalues(gram_upper(Je, N, 6, 6), N, NUMPY_JACOBI_SWEEPS)
        ok = certified_measures(
            lam, off, 6, TOL, 6, out.sigma_max, out.sigma_min, out.manipulability, out.rank
        )
    assert np.mean(~ok) < 0.03


def test_jacobi_eigenvalues_are_the_squared_singular_values():
    rng = np.random.default_rng(4)
    J = synthetic(rng, 50, 6, 6, [1.0, 1e-2])
    B = len(J)
    entries = [[J[:, r, c] for c in range(6)] for r in range(6)]
    lam, off = jacobi_eigenvalues(gram_upper(entries, B, 6, 6), B, NUMPY_JACOBI_SWEEPS)
    s = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(np.sort(lam, axis=0)[::-1].T, s**2, rtol=1e-9, atol=1e-14)
    assert np.all(off >= 0)


@pytest.mark.parametrize("shape", [(6, 6), (6, 7), (6, 4), (3, 5), (2, 2)])
def test_fast_measures_on_prescribed_singular_values(shape, backend):
    m, n = shape
    rng = np.random.default_rng(m * 10 + n)
    ratios = np.concatenate(
        [
            np.geomspace(1.0, 1e-9, 28),
            [3e-3, 2e-3, 1.5e-3, 1e-3, 7e-4, 5e-4, 3e-4, 2e-4, 1e-4],
            TOL * np.array([0.5, 0.9, 0.99, 1.01, 1.1, 2.0]),
        ]
    )
    J = synthetic(rng, 12, m, n, ratios)
    k = min(m, n)
    assert_measures_equal(
        fast_measures(J, k, TOL, backend=backend), J, k, where=str(shape), backend=backend
    )
    # other tolerances: the threshold moves, ranks stay exact
    for tol in (1e-3, 1e-9):
        assert_measures_equal(
            fast_measures(J, k, tol, backend=backend), J, k, tol=tol, backend=backend
        )


def test_generic_rank_below_min_m_n(backend):
    """r_g < k: σ_{r_g} is not the smallest singular value; the zero ones must not count."""
    rng = np.random.default_rng(2)
    J = synthetic(rng, 40, 6, 6, [1e-1, 1e-2])
    J[:, :, 5] = J[:, :, 4]  # rank 5 exactly
    assert_measures_equal(fast_measures(J, 5, TOL, backend=backend), J, 5, backend=backend)
    assert_measures_equal(
        fast_measures(J, 5, 0.0, backend=backend), J, 5, tol=0.0, backend=backend
    )  # all to SVD
    empty = fast_measures(np.zeros((0, 6, 6)), 6, TOL, backend=backend)
    assert all(len(a) == 0 for a in empty)


def test_zero_generic_rank_and_zero_jacobian(backend):
    J = np.zeros((5, 3, 3))
    J[2] = np.eye(3)
    assert_measures_equal(fast_measures(J, 3, TOL, backend=backend), J, 3, backend=backend)
    got = fast_measures(J, 0, TOL, backend=backend)
    assert np.all(got[1] == 0.0) and np.all(got[2] == 1.0)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_backends_share_the_screen_constants():
    nb = numba_module()
    assert nb.SCREEN_ACCURACY == SCREEN_ACCURACY
    assert nb.GRAM_ERROR == GRAM_ERROR
