"""Compiled (numba) determinants of small square Jacobians, with a certificate of their sign.

Used by :func:`singscan.path.measures.measure_checked` (only when numba is
loaded: the module imports it) to find the intervals of a path where ``det J``
changes sign, the places a Brent root search brackets a crossing.  The path
check compares signs only, and must take the sign LAPACK's
``numpy.linalg.det`` gives, so each determinant here comes with a flag saying
whether its sign is certain to be LAPACK's; the caller asks LAPACK for the
others.

Why the sign is certain.  Gaussian elimination with partial pivoting, in any
order of operations (this loop, or LAPACK's blocked/recursive ``getrf``),
gives ``L̂Û = PA + ΔA`` with ``|ΔA| ≤ γ_n |L̂||Û|`` (Higham, *Accuracy and
Stability of Numerical Algorithms*, Thm 9.3), ``|L̂_ij| ≤ 1`` and
``|Û_ij| ≤ 2^(n-1) max|a_ij|``.  For ``n ≤ 6``: ``‖ΔA‖₂ ≤ γ_6 · ‖L̂‖_F ‖Û‖_F
≤ 6.7e-16 · 4.6 · 147 ‖A‖₂ < 4.6e-13 ‖A‖₂``, and ``|det(A + ΔA) - det A| ≤
(‖A‖₂ + ‖ΔA‖₂)^n - ‖A‖₂^n < 2.8e-12 ‖A‖₂^n`` (Ipsen and Rehman, 2008); the
product of the pivots adds ``γ_n |det|``.  So both determinants are within
``B = 3e-12 ‖A‖_F^n`` of the true one.  A determinant with ``|d| >``
:data:`DET_TRUST` ``· ‖A‖_F^n`` (``≥ 300 B``, room for a larger constant in
LAPACK's variant) has the true sign, and LAPACK's too; and with ``|d| >``
:data:`DET_FLOOR` the product of two such determinants cannot underflow, so
``d_a · d_b < 0`` is decided as with LAPACK's values.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: A determinant's sign is certain when ``|det| > DET_TRUST · ‖J‖_F^n`` (see above).
DET_TRUST = 1e-9
#: ... and ``|det| > DET_FLOOR`` (products of two stay far from underflow).
DET_FLOOR = 1e-100
#: The bound above is derived for matrices up to this size (task Jacobians: ≤ 6 rows).
DET_MAX_N = 6


@njit(cache=True, error_model="numpy")
def _determinants(J, trust, floor, det, certain):  # pragma: no cover - compiled
    """``det[k]`` of each ``J[k]`` (n × n, n ≤ 6) by LU with partial pivoting,
    and whether its sign is certain (``certain[k]``)."""
    N, n = J.shape[0], J.shape[1]
    A = np.empty((n, n))
    half = 0.5 * n
    for k in range(N):
        fro2 = 0.0
        for i in range(n):
            for j in range(n):
                a = J[k, i, j]
                A[i, j] = a
                fro2 += a * a
        d = 1.0
        for c in range(n):
            p = c
            big = abs(A[c, c])
            for r in range(c + 1, n):
                v = abs(A[r, c])
                if v > big:
                    big = v
                    p = r
            if big == 0.0:
                d = 0.0
                break
            if p != c:
                for j in range(c, n):
                    t = A[c, j]
                    A[c, j] = A[p, j]
                    A[p, j] = t
                d = -d
            piv = A[c, c]
            d *= piv
            for r in range(c + 1, n):
                f = A[r, c] / piv
                for j in range(c + 1, n):
                    A[r, j] -= f * A[c, j]
        det[k] = d
        size = abs(d)
        # NaN anywhere makes every comparison false: not certain, LAPACK decides.
        certain[k] = size > trust * fro2**half and size > floor


def determinants(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Determinants of ``J`` ``(N, n, n)`` and whether each one's sign is certain.

    Args:
        J: square matrices, ``n ≤`` :data:`DET_MAX_N`.

    Returns:
        ``(det, certain)``: ``det`` ``(N,)`` within ``3e-12 ‖J‖_F^n`` of the
        true determinants; where ``certain``, its sign is the true one and
        ``numpy.linalg.det``'s (module docstring).

    Raises:
        ValueError: ``J`` not ``(N, n, n)`` with ``n ≤`` :data:`DET_MAX_N`.
    """
    J = np.ascontiguousarray(J, dtype=float)
    if J.ndim != 3 or J.shape[1] != J.shape[2] or J.shape[1] > DET_MAX_N:
        raise ValueError(f"J must be (N, n, n) with n ≤ {DET_MAX_N}, got {list(J.shape)}")
    det = np.empty(J.shape[0])
    certain = np.empty(J.shape[0], dtype=np.bool_)
    _determinants(J, DET_TRUST, DET_FLOOR, det, certain)
    return det, certain
