"""Which singular family separates two neighbouring aspects, named as ``sweep`` names it.

Across a nearest-neighbour pair of samples in different aspects the proven
labels (:mod:`.factors`) say what was crossed.  A joint hyperplane cut
``q_k = c`` is named by the root on the shorter way between the two values of
``q_k``, printed as the sweep prints a fixed joint
(:func:`singscan.singular_set.families.held`: ``elbow_joint = ±π``, ``wrist_2_joint = 0.000``).
A pair whose labels differ only in the sign of det J crosses the rest of the
singular set: the crossing is located by bisection of det J̃ along the segment,
and the surface is named by the joints its normal depends on, from the same
normals and threshold the sweep's grouping uses
(:func:`singscan.singular_set.refinement.normals`,
:data:`singscan.singular_set.grouping.DEPENDS_TOL`):
``surface depending on shoulder_lift_joint, elbow_joint, wrist_1_joint``.
"""

from __future__ import annotations

import numpy as np

from singscan._util.median import median
from singscan.aspects.domain import Domain
from singscan.aspects.factors import DET, Separators
from singscan.aspects.graph import query, tree
from singscan.model.robot import Robot
from singscan.singular_set.families import held
from singscan.singular_set.grouping import DEPENDS_TOL
from singscan.singular_set.refinement import normals

#: Bisection steps locating a det J sign change on a segment.
CROSSING_STEPS = 40
#: Sample pairs per pair of aspects whose crossings name a det-only separator.
CROSSINGS = 5


def bounds(
    robot: Robot,
    domain: Domain,
    X: np.ndarray,
    labels: np.ndarray,
    comp: np.ndarray,
    names: list[str],
    seps: Separators,
    det_of,
    rg: int,
    tol: float,
    backend: str | None,
    k: int,
) -> dict[int, dict[tuple[int, str], int]]:
    """Per aspect: the neighbouring aspects across nearest-neighbour pairs, and the
    family separating them (``not proven (same label)`` when the labels agree).

    Args:
        robot, domain: the robot and its joint domain.
        X: ``(N, n)`` unit-free samples; labels: their proven labels; comp: their aspect.
        names: the label columns' names; seps: the separators behind them.
        det_of: ``X -> det J̃`` (``None`` when J is not square).
        rg, tol, backend: the generic rank, rank tolerance and kernels backend.
        k: neighbours per sample.

    Returns:
        ``{aspect: {(other aspect, separator): neighbour pairs}}``.
    """
    out: dict[int, dict[tuple[int, str], int]] = {}
    sel = np.nonzero(comp >= 0)[0]
    if sel.shape[0] < 2:
        return out
    _, nn = query(domain, tree(domain, X[sel]), X[sel], k + 1)
    cut_of = {1 + c: cut for c, cut in enumerate(seps.cuts)} if seps.det_sign else {}
    det_only: dict[tuple[int, int], list[tuple[int, int]]] = {}
    found: list[tuple[int, int, int, int, list[str] | None]] = []
    for row, i in enumerate(sel):
        for j in sel[nn[row]]:
            a, b = int(comp[i]), int(comp[j])
            if a == b:
                continue
            diff = [c for c in range(labels.shape[1]) if labels[i, c] != labels[j, c]]
            cuts = [c for c in diff if names[c] != DET]
            if cuts:  # crossing a cut flips det J's sign too: name the cut
                found.append(
                    (
                        a,
                        b,
                        int(i),
                        int(j),
                        [
                            _cut_name(robot, domain, cut_of.get(c), names[c], X[i], X[j])
                            for c in cuts
                        ],
                    )
                )
            elif diff:
                det_only.setdefault((min(a, b), max(a, b)), []).append((int(i), int(j)))
                found.append((a, b, int(i), int(j), None))
            else:
                found.append((a, b, int(i), int(j), ["not proven (same label)"]))
    surface = {
        key: _surface_name(robot, domain, X, pairs[:CROSSINGS], det_of, rg, tol, backend)
        for key, pairs in det_only.items()
    }
    for a, b, _i, _j, parts in found:
        sep = " and ".join(parts) if parts is not None else surface[(min(a, b), max(a, b))]
        key = (b, sep)
        out.setdefault(a, {})[key] = out.setdefault(a, {}).get(key, 0) + 1
    return out


def _cut_name(
    robot: Robot, domain: Domain, cut, fallback: str, xi: np.ndarray, xj: np.ndarray
) -> str:
    """The hyperplane ``q_k = c`` crossed between ``xi`` and ``xj``, as a sweep family."""
    if cut is None:
        return fallback
    k = cut.joint
    a = float(xi[k])
    d = float(domain.delta(xi, xj)[k])
    per = float(domain.upper[k] - domain.lower[k])
    for c in cut.roots:
        # The root's offset from a along the way to b (the shorter way on a circle).
        off = float(np.mod(c - a, per)) if domain.circle[k] else c - a
        if domain.circle[k] and d < 0:
            off -= per
        if 0.0 <= off <= d or d <= off <= 0.0:
            f = held(robot, k, c * float(domain.scale[k]))
            return f"{f.joint} = {f.text}"
    return fallback


def _surface_name(
    robot: Robot,
    domain: Domain,
    X: np.ndarray,
    pairs: list[tuple[int, int]],
    det_of,
    rg: int,
    tol: float,
    backend: str | None,
) -> str:
    """``surface depending on ...``: the joints of the normal at the det J sign changes
    on the segments ``pairs`` (the median normal, as the sweep's grouping takes it)."""
    if det_of is None or not pairs:
        return "det J = 0"
    A = X[[p[0] for p in pairs]]
    D = domain.delta(A, X[[p[1] for p in pairs]])
    lo, hi = np.zeros(len(pairs)), np.ones(len(pairs))
    s0 = np.sign(det_of(A))
    for _ in range(CROSSING_STEPS):
        mid = 0.5 * (lo + hi)
        same = np.sign(det_of(A + mid[:, None] * D)) == s0
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    Q = domain.to_q(A + (0.5 * (lo + hi))[:, None] * D)
    med = median(normals(robot, Q, rg, tol, backend))
    dep = [robot.joints[j] for j in range(robot.n) if med[j] > DEPENDS_TOL]
    return "surface depending on " + ", ".join(dep) if dep else "det J = 0"
