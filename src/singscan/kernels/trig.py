"""sin and cos of many angles at once: fdlibm's polynomials, vectorised.

numpy's float64 ``sin`` and ``cos`` are scalar libm calls (~40 ns each on
these machines); the same minimax polynomials as fdlibm (e_rem_pio2.c,
k_sin.c, k_cos.c) on whole arrays are 5-10x faster, with absolute error
~1e-16 for |x| <= 1e5 rad.  The compiled kernels inline the same polynomials.
"""

from __future__ import annotations

import numpy as np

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

    Args:
        x: angles, rad, any shape.

    Returns:
        ``(sin x, cos x)``, each of the shape of ``x``; absolute error ≤ 4e-16
        (±inf and nan give nan, as numpy does).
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
