"""Proven separators: the sign of det J and the joint hyperplanes on which det J vanishes.

For a square Jacobian ``det J̃`` is continuous, so two regular configurations
with opposite signs lie in different aspects.  Many arms' ``det J`` has factors
that depend on one joint only (``sin q5`` on a spherical wrist, ``sin q3`` on a
UR elbow, ``a3 s3 + d4 c3`` on a PUMA): ``det J = 0`` on the whole hyperplane
``q_k = c``.  Such a hyperplane cuts joint ``k``'s range: on an interval the
pieces between consecutive roots, on a circle the arcs between them (one root
on a circle cuts nothing), and any path from one piece to another crosses it,
so it is singular.  The label (sign of det J, piece of each cut joint) of a
regular configuration is then constant on its aspect, and the number of
distinct labels among the samples is a lower bound of the number of aspects.

A hyperplane is found by a sign change of ``det J`` along joint ``k`` from a
random point, refined by bisection, and accepted when ``|det J|`` is zero to
``VANISH`` relative (to ``max |det J|`` of the scan) at ``CHECKS`` random points
of the hyperplane: a nonzero trigonometric polynomial in the other joints vanishes only
on a set of measure zero, so this is the numerical form of an identity test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from singscan.aspects.domain import Domain
from singscan.model.robot import Robot

#: The name of the det-sign label column.
DET = "sign of det J"
#: Points per joint range in the scan for sign changes.
SCAN = 721
#: Random points of a hyperplane at which det J must vanish.
CHECKS = 48
#: Relative size of |det J| that counts as zero on a hyperplane.
VANISH = 1e-9


@dataclass(frozen=True)
class Cut:
    """A hyperplane ``x_k = c`` of the joint domain on which det J̃ vanishes.

    Attributes:
        joint: index ``k`` of the joint.
        roots: sorted unit-free values ``c`` within the joint's range.
    """

    joint: int
    roots: tuple[float, ...]

    def pieces(self, circle: bool) -> int:
        """How many pieces the roots cut the joint's range into."""
        r = len(self.roots)
        return max(r, 1) if circle else r + 1

    def piece(self, x: np.ndarray, circle: bool) -> np.ndarray:
        """``(N,)`` the piece index of each value ``x`` (unit-free)."""
        idx = np.searchsorted(np.asarray(self.roots), x)
        return np.mod(idx, len(self.roots)) if circle else idx


@dataclass(frozen=True)
class Separators:
    """What labels a regular configuration by a proven aspect invariant.

    Attributes:
        det_sign: whether the sign of det J̃ is used (square Jacobians).
        cuts: the joint hyperplanes on which det J̃ vanishes.
    """

    det_sign: bool
    cuts: tuple[Cut, ...]

    def names(self, robot: Robot, domain: Domain) -> list[str]:
        """One name per label column: ``det J`` and ``q3 = 0, 180°`` etc."""
        names = [DET] if self.det_sign else []
        for c in self.cuts:
            vals = ", ".join(
                _show(v * domain.scale[c.joint], robot.prismatic[c.joint]) for v in c.roots
            )
            names.append(f"{robot.joints[c.joint]} = {vals}")
        return names

    def labels(self, domain: Domain, X: np.ndarray, det: np.ndarray | None) -> np.ndarray:
        """``(N, k)`` integer labels; equal rows are necessary for one aspect."""
        cols = []
        if self.det_sign and det is not None:
            cols.append((det > 0).astype(np.int64))
        for c in self.cuts:
            cols.append(c.piece(X[:, c.joint], bool(domain.circle[c.joint])).astype(np.int64))
        if not cols:
            return np.zeros((X.shape[0], 0), dtype=np.int64)
        return np.stack(cols, axis=1)


def _show(v: float, prismatic: bool) -> str:
    return f"{v:.4g} m" if prismatic else f"{np.degrees(v):.4g}°"


def find_separators(robot: Robot, domain: Domain, det_of, rng: np.random.Generator) -> Separators:
    """The det-sign label (square Jacobians) and the joint hyperplanes where det J̃ ≡ 0.

    Args:
        robot: the robot.
        domain: its joint domain.
        det_of: ``X (N, n) -> (N,)`` det J̃ at unit-free points (``None`` if not square).
        rng: random generator for the scan and the checks.

    Returns:
        The :class:`Separators`.
    """
    if det_of is None:
        return Separators(False, ())
    cuts = []
    for k in range(domain.n):
        roots = _hyperplane_roots(domain, det_of, rng, k)
        if roots:
            cuts.append(Cut(k, tuple(roots)))
    return Separators(True, tuple(cuts))


def _hyperplane_roots(domain: Domain, det_of, rng: np.random.Generator, k: int) -> list[float]:
    lo, hi = float(domain.lower[k]), float(domain.upper[k])
    if domain.circle[k]:  # a random phase: a root at the ends of the range is not missed
        t = lo + rng.random() * (hi - lo) / SCAN + np.linspace(0.0, hi - lo, SCAN)
    else:
        t = np.linspace(lo, hi, SCAN)
    base = domain.sample(rng, 1)[0]
    X = np.repeat(base[None, :], SCAN, axis=0)
    X[:, k] = t
    d = det_of(X)
    scale = float(np.max(np.abs(d)))
    if not np.isfinite(scale) or scale == 0.0:
        return []
    roots = []
    for i in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]:
        a, b, fa = t[i], t[i + 1], d[i]
        for _ in range(60):  # bisection to the last bits
            m = 0.5 * (a + b)
            fm = det_of(_at(X[:1], k, m))[0]
            if np.sign(fm) == np.sign(fa):
                a, fa = m, fm
            else:
                b = m
        roots.append(0.5 * (a + b))
    roots += [float(v) for v in t[np.abs(d) == 0.0]]
    kept: list[float] = []
    for c in roots:
        Y = domain.sample(rng, CHECKS)
        Y[:, k] = c
        ref = np.abs(det_of(domain.sample(rng, CHECKS)))
        if np.max(np.abs(det_of(Y))) <= VANISH * max(float(np.max(ref)), scale):
            if not any(abs(c - v) < 1e-7 for v in kept):
                kept.append(float(c))
    if domain.circle[k]:
        per = hi - lo
        kept = sorted({round(float(lo + np.mod(c - lo, per)), 12) for c in kept})
    return sorted(kept)


def _at(X: np.ndarray, k: int, v: float) -> np.ndarray:
    Y = X.copy()
    Y[:, k] = v
    return Y
