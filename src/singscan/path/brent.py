"""Brent's two scalar searches on an interval, in plain Python floats: the bounded
minimiser (golden section with parabolic steps) and the root finder (inverse
quadratic interpolation with bisection).

Each takes the same operations, in the same order, as scipy's
(``scipy.optimize.minimize_scalar(method="bounded")`` and
``scipy.optimize.brentq``), so it finds the same ``x`` bit for bit, without
importing ``scipy.optimize`` (0.35–0.65 s, longer than the CLI takes to start)
for a path that crosses one singularity.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["find_root", "minimize_bounded"]

#: The bounded minimiser's constants, as scipy's ``_minimize_scalar_bounded``.
_SQRT_EPS = math.sqrt(2.2e-16)
_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0 if x == 0 else x


def minimize_bounded(
    f: Callable[[float], float], x1: float, x2: float, xatol: float, maxiter: int = 500
) -> float:
    """The minimiser ``x`` of ``f`` on ``[x1, x2]`` by Brent's bounded method: that of
    ``scipy.optimize.minimize_scalar(f, bounds=(x1, x2), method="bounded",
    options={"xatol": xatol})`` (scipy's ``_minimize_scalar_bounded``), bit for bit,
    without numpy's per-scalar overhead on a search that runs once per block.

    Args:
        f: the function; x1, x2: the interval; xatol: absolute tolerance on ``x``.
        maxiter: evaluations at most.

    Returns:
        The minimiser ``x``.
    """
    a, b = x1, x2
    fulc = a + _GOLDEN * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = f(x)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:  # a parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if (abs(p) < abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):
                rat = (p + 0.0) / q
                x = xf + rat
                if ((x - a) < tol2) or ((b - x) < tol2):
                    rat = tol1 * (_sign(xm - xf) + ((xm - xf) == 0))
            else:
                golden = True
        if golden:
            e = a - xf if xf >= xm else b - xf
            rat = _GOLDEN * e
        step = abs(rat)
        x = xf + (_sign(rat) + (rat == 0)) * (step if step >= tol1 or step != step else tol1)
        fu = f(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            break
    return xf


#: brentq's default relative tolerance (4 eps) and iteration limit.
_ROOT_RTOL = 4 * 2.220446049250313e-16
_ROOT_ITERATIONS = 100


def _value(f: Callable[[float], float], x: float) -> float:
    fx = float(f(x))
    if math.isnan(fx):
        raise ValueError(f"the function value at x={x} is NaN")
    return fx


def find_root(
    f: Callable[[float], float],
    xa: float,
    xb: float,
    xtol: float,
    rtol: float = _ROOT_RTOL,
    maxiter: int = _ROOT_ITERATIONS,
) -> float:
    """A root of ``f`` in ``[xa, xb]`` by Brent's method, to ``xtol + rtol·|x|``.

    Args:
        f: the function (its values change sign on the interval).
        xa, xb: the interval's ends.
        xtol, rtol: absolute and relative tolerances on ``x`` (> 0).
        maxiter: iterations at most.

    Returns:
        The root ``x``.

    Raises:
        ValueError: ``f`` has the same sign at both ends or a NaN value, or a
            tolerance or ``maxiter`` is out of range (as scipy's ``brentq``).
        RuntimeError: no convergence in ``maxiter`` iterations.
    """
    if not xtol > 0:
        raise ValueError(f"xtol too small ({xtol} <= 0)")
    if not rtol >= _ROOT_RTOL:
        raise ValueError(f"rtol too small ({rtol} < {_ROOT_RTOL})")
    if maxiter < 0:
        raise ValueError("maxiter must be >= 0")
    xpre, xcur = xa, xb
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = _value(f, xpre), _value(f, xcur)
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            try:
                if xpre == xblk:  # interpolate
                    stry = -fcur * (xcur - xpre) / (fcur - fpre)
                else:  # extrapolate
                    dpre = (fpre - fcur) / (xpre - xcur)
                    dblk = (fblk - fcur) / (xblk - xcur)
                    stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            except ZeroDivisionError:
                # C's division gives ±inf or NaN there, which fails the test below.
                stry = math.nan
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # a good short step
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = _value(f, xcur)
    raise RuntimeError(f"no convergence after {maxiter} iterations, value is {xcur}")
