"""The long path's shortcuts change no result.

* ``det J``'s sign changes from the compiled LU (:mod:`singscan.kernels.determinant`):
  each certified sign is checked against the exact determinant of the float
  matrix, computed in rationals (:class:`fractions.Fraction`), and the sign
  changes against LAPACK's products, on paths that cross the UR5's wrist
  singularity, touch it exactly, and pass near it.
* The certified floor of ρ on an interval (the worst-point search left out
  above it): below every ρ of a dense sampling of the interval by plain
  Pinocchio and a numpy SVD.
* The worst-point searches waiting until the path's lowest ρ is known, and
  the clearance's exact radii only where one can lower the best: a path of
  several blocks gives the JSON of the per-point route (which searches every
  block's worst point at once and takes every radius from Pinocchio), also
  when no search may wait; its worst point is the lowest ρ of a dense plain
  Pinocchio sampling of the path.
"""

from __future__ import annotations

import io
import json
from fractions import Fraction

import numpy as np
import pinocchio as pin
import pytest

from singscan import Settings
from singscan.classify.analysis import generic_rank
from singscan.path import walk as walk_module
from singscan.path.check import check_path
from singscan.path.line import Line, checked_blocks
from singscan.path.measures import det_sign_changes, measure_checked
from singscan.path.search import certified_ratio_floor
from singscan.report import write_path_json


def plain_jacobians(robot, Q):
    """Unit-free task Jacobians by plain Pinocchio (rows selected and scaled by hand)."""
    model, data = robot.model, robot.model.createData()
    out = []
    for q in np.atleast_2d(Q):
        J6 = pin.computeFrameJacobian(
            model, data, robot.to_pinocchio(q), robot.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        J = np.asarray(J6)[robot.rows][:, robot.idx_v] * robot.row_scale[:, None]
        out.append(J * robot.joint_scale[None, :])
    return np.array(out)


def plain_ratio(robot, Q):
    sv = np.linalg.svd(plain_jacobians(robot, Q), compute_uv=False)
    return sv[:, -1] / sv[:, 0]


def exact_det(A) -> Fraction:
    """The determinant of the float matrix ``A``, exactly (Gaussian elimination in rationals)."""
    M = [[Fraction(float(x)) for x in row] for row in A]
    n, det = len(M), Fraction(1)
    for c in range(n):
        p = next((r for r in range(c, n) if M[r][c] != 0), None)
        if p is None:
            return Fraction(0)
        if p != c:
            M[c], M[p] = M[p], M[c]
            det = -det
        det *= M[c][c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            M[r] = [a - f * b for a, b in zip(M[r], M[c])]
    return det


def sign(x) -> int:
    return int(x > 0) - int(x < 0)


def wrist_configurations(rng, count, wrist):
    """UR5 configurations with wrist_2 (joint 4) set to ``wrist``."""
    Q = rng.uniform(-2.5, 2.5, size=(count, 6))
    Q[:, 4] = wrist
    return Q


def test_compiled_determinants_certify_the_exact_sign(ur5):
    pytest.importorskip("numba")
    from singscan.kernels.determinant import determinants

    rng = np.random.default_rng(3)
    Q = np.concatenate(
        [
            rng.uniform(-3.0, 3.0, size=(40, 6)),
            wrist_configurations(rng, 10, 0.0),  # singular: det J = 0 up to rounding
            wrist_configurations(rng, 10, 1e-13),
            wrist_configurations(rng, 10, -1e-9),
            wrist_configurations(rng, 10, 1e-4),
        ]
    )
    J = plain_jacobians(ur5, Q)
    J[-1] = J[-2]  # the same matrix twice, and one with two equal rows (det exactly 0)
    J[-2, 3] = J[-2, 0]
    det, certain = determinants(J)
    for k in range(len(J)):
        truth = exact_det(J[k])
        size = float(np.sqrt(np.sum(J[k] ** 2))) ** 6
        # The error bound of the module docstring holds for every matrix.
        assert abs(Fraction(float(det[k])) - truth) <= Fraction(3e-12) * Fraction(size)
        if certain[k]:
            assert sign(det[k]) == sign(truth) != 0
        if abs(truth) > Fraction(1e-8) * Fraction(size):
            assert certain[k]  # the certificate is not vacuous
    assert not certain[-2]
    assert certain[:40].all() and not certain[40:60].any()


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_sign_changes_are_lapacks_and_the_exact_ones(ur5, backend):
    if backend == "numba":
        pytest.importorskip("numba")
    rng = np.random.default_rng(5)
    base = rng.uniform(-2.0, 2.0, size=6)
    # wrist_2 from 0.3 down through 0 (crossed between points, and touched exactly), back up
    wrist = np.concatenate(
        [np.linspace(0.3, -0.2, 41), [-0.2, 0.0, 0.0, 1e-15, -1e-15], np.linspace(-0.1, 0.4, 31)]
    )
    Q = np.tile(base, (wrist.size, 1))
    Q[:, 4] = wrist
    Q[:, 0] += np.linspace(0.0, 0.5, wrist.size)
    J = plain_jacobians(ur5, Q)
    got = det_sign_changes(J, backend)
    lapack = np.linalg.det(J)
    assert np.array_equal(got, lapack[:-1] * lapack[1:] < 0)
    exact = [sign(exact_det(A)) for A in J]
    for k in range(len(J) - 1):
        if exact[k] and exact[k + 1] and abs(wrist[k]) > 1e-6 and abs(wrist[k + 1]) > 1e-6:
            assert got[k] == (exact[k] * exact[k + 1] < 0)
    assert got.sum() >= 2  # down through 0 and back up


@pytest.mark.parametrize("step", [0.01, 0.2])
def test_certified_floor_is_below_rho_on_the_whole_interval(ur5, step):
    rng = np.random.default_rng(11)
    settings = Settings()
    rg = generic_rank(ur5, settings.tol)
    for trial in range(12):
        a = rng.uniform(-2.5, 2.5, size=6)
        if trial % 3 == 0:
            a[4] = rng.uniform(-0.05, 0.05)  # near the wrist singularity
        b = a + rng.uniform(-step, step, size=6)
        line = Line(np.array([a, b]), ur5.joint_scale)
        S = np.array([0.0, 1.0])
        smp = measure_checked(ur5, line, S, rg, settings)
        floor = certified_ratio_floor(ur5, line, smp, 0)
        t = np.linspace(0.0, 1.0, 401)[:, None]
        rho = plain_ratio(ur5, a + t * (b - a))
        assert floor <= rho.min()
        assert floor <= min(smp.ratio)


def path_json(robot, P, per_point, settings=None, step=0.01):
    res = check_path(
        robot, P, settings, step, clearance=True, clearance_margin=0.02, per_point=per_point
    )
    buf = io.StringIO()
    write_path_json(res, buf, False)
    return buf.getvalue()


#: A straight UR5 line, clear of singularities, on which ρ is lowest inside
#: (at about 40 % of the way from A to B, ρ ≈ 0.105 against ≈ 0.11 at both ends).
LINE_A = np.array([-0.29, -1.22, 1.82, -0.18, 0.8, 0.87])
LINE_B = np.array([-0.99, -0.87, 1.9, -1.73, 1.34, 0.63])


@pytest.mark.parametrize("deferred_max", [walk_module.DEFERRED_MAX, 0])
def test_waiting_worst_point_searches_give_the_reference_result(ur5, monkeypatch, deferred_max):
    monkeypatch.setattr(walk_module, "DEFERRED_MAX", deferred_max)
    # 200 waypoints on the line from A to B, checked every 5e-5 rad:
    # several blocks, ρ's minimum inside a checked interval of a middle one.
    t = np.linspace(0.0, 1.0, 200)[:, None]
    P = LINE_A + t * (LINE_B - LINE_A)
    step = 5e-5
    assert sum(1 for _ in checked_blocks(Line(P, ur5.joint_scale), step)) >= 4
    settings = Settings(backend="numba" if _has_numba() else None)
    waited = []
    search = walk_module.search_ratio

    def counted(*args, deferred=None, **kwargs):
        found = search(*args, deferred=deferred, **kwargs)
        waited.extend(deferred or [])
        return found

    monkeypatch.setattr(walk_module, "search_ratio", counted)
    fast = path_json(ur5, P, False, settings, step)
    assert len(waited) >= 4  # worst-point searches did wait (and most were dropped)
    assert fast == path_json(ur5, P, True, settings, step)
    worst = json.loads(fast)["worst"]
    # Independent truth: ρ along the line by plain Pinocchio, finely around its
    # lowest waypoint; the worst point is no higher, and no lower than rounding.
    rho = plain_ratio(ur5, P)
    i = int(np.argmin(rho))
    assert 0 < i < len(P) - 1
    u = np.linspace(0.0, 1.0, 2001)[:, None]
    fine = min(plain_ratio(ur5, P[j] + u * (P[j + 1] - P[j])).min() for j in (i - 1, i))
    assert fine * (1 - 1e-12) <= worst["ratio"] <= fine * (1 + 1e-12)
    assert i - 1 < worst["s"] < i + 1 and not float(worst["s"]).is_integer()


def _has_numba() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def stretch_targets_by_definition(values, threshold, settled):
    """The intervals next to each stretch's lowest point and to every strict local
    minimum below the threshold, point by point (the definition, written out)."""
    M, out, k = len(values), set(), 0
    while k < M:
        if not values[k] < threshold:
            k += 1
            continue
        stop = k
        while stop < M and values[stop] < threshold:
            stop += 1
        low = min(range(k, stop), key=lambda i: (values[i], i))
        out |= {low - 1, low}
        for i in range(k, stop):
            others = [values[j] for j in (i - 1, i + 1) if 0 <= j < M]
            if values[i] >= settled and others and values[i] < (1 - 1e-6) * min(others):
                out |= {i - 1, i}
        k = stop
    return {j for j in out if 0 <= j < M - 1}


def dips_by_definition(S, values, threshold, refined):
    """Lowest candidate of each run not separated by a checked point at or above it."""
    cands = sorted(
        [(float(s), float(v)) for s, v in zip(S, values) if v < threshold]
        + [c for c in refined if c[1] < threshold]
    )
    out = []
    for i, (s, v) in enumerate(cands):
        if i and not any(
            not values[j] < threshold for j in range(len(S)) if cands[i - 1][0] < S[j] < s
        ):
            if v < out[-1][1]:
                out[-1] = (s, v)
            continue
        out.append((s, v))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_stretch_targets_and_dips_are_their_definitions(seed):
    from singscan.path.search import _run_targets, dips

    rng = np.random.default_rng(seed)
    M = int(rng.integers(1, 60))
    values = np.round(rng.uniform(0.0, 0.03, M), 3)  # ties and flat stretches
    if seed % 2:
        values[rng.integers(0, M)] = np.nan
    S = np.sort(rng.uniform(0, 10, M))
    assert _run_targets(values, 0.01, 1e-3) == stretch_targets_by_definition(values, 0.01, 1e-3)
    refined = [(float(s), float(v)) for s, v in zip(rng.uniform(0, 10, 5), rng.uniform(0, 0.02, 5))]
    assert dips(S, values, 0.01, refined) == dips_by_definition(S, values, 0.01, refined)
