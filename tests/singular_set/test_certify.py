"""Every family is a claim with its certificate (singscan.singular_set.certify, issue 23 item 1).

Independent truth: plain Pinocchio Jacobians and numpy SVD (and scipy's
minimiser for the projection), nothing from singscan's analysis; the SRS arm's
sets derived by hand from its axes.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

from conftest import write_dh_spec
from singscan.engines.driver import run_sweep
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan

TOL = 1e-6


def _ratio(robot, q):
    data = robot.model.createData()
    J = pin.computeFrameJacobian(
        robot.model, data, robot.to_pinocchio(q), robot.frame_id, pin.LOCAL_WORLD_ALIGNED
    )[:, robot.idx_v]
    rows = [("x", "y", "z", "wx", "wy", "wz").index(t) for t in robot.task]
    J = J[rows] / np.where(np.array(rows) < 3, robot.length_scale, 1.0)[:, None]
    s = np.linalg.svd(J, compute_uv=False)
    return s[min(len(s), robot.n) - 1] / max(s[0], 1.0)


def _draws(robot, fixed, k, seed):
    rng = np.random.default_rng(seed)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    Q = lo + (hi - lo) * rng.random((k, robot.n))
    for j, v in fixed.items():
        Q[:, j] = v
    return Q


def _project(robot, q0, moving):
    """Minimise σ_min/σ_1 over the joints ``moving`` from q0 (scipy, bounded)."""
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]

    def f(x):
        q = q0.copy()
        q[moving] = x
        return _ratio(robot, q)

    bounds = [(max(lo[j], q0[j] - 0.6), min(hi[j], q0[j] + 0.6)) for j in moving]
    res = minimize(
        f,
        q0[moving],
        method="Powell",
        bounds=bounds,
        options={"xtol": 1e-10, "ftol": 1e-14, "maxfev": 4000},
    )
    q = q0.copy()
    q[moving] = res.x
    return q, float(res.fun)


def _check_published(robot, families, seed=7):
    """Every published fixed value holds on random draws of the other joints."""
    checked = 0
    for f in families:
        c = f.certificate
        fixed = {x.index: x.value for x in f.fixed}
        if not fixed:
            continue
        checked += 1
        Q = _draws(robot, fixed, 12, seed)
        if len(fixed) >= c.codimension:
            # A fixed-joints family: singular wherever its joints hold their values.
            assert all(_ratio(robot, q) < 10 * TOL for q in Q), f.label(robot)
            continue
        # Fewer fixed values than the codimension: a further condition on the
        # defining joints.  An independent projection moving the family's joints
        # (fixed ones too) must land singular with the fixed values unmoved.
        moving = sorted(set(fixed) | {robot.joints.index(n) for n in c.defining})
        landed = held = 0
        for q0 in Q:
            q, r = _project(robot, q0, moving)
            if r > 10 * TOL:
                continue
            landed += 1
            held += all(abs(math.remainder(q[j] - v, 2 * math.pi)) < 0.02 for j, v in fixed.items())
        assert landed >= 4, f.label(robot)
        assert held >= 0.75 * landed, (f.label(robot), landed, held)
    return checked


@pytest.fixture(scope="module")
def panda_sweep(panda):
    """The Panda's 4096-point Sobol sweep of a seed, run once in this module: the tests
    below read seeds 0 and 1 each (a sweep is a function of its plan, and read only)."""
    done: dict = {}

    def sweep(seed):
        if seed not in done:
            done[seed] = run_sweep(panda, make_plan(panda.limits, "sobol", 4096, None, seed))
        return done[seed]

    return sweep


@pytest.mark.parametrize("seed", [0, 1])
def test_panda_fixed_values_hold_and_count_is_stable(panda, panda_sweep, seed):
    res = panda_sweep(seed)
    fams = res.families
    assert _check_published(panda, fams) >= 2
    labels = [f.label(panda) for f in fams]
    # The shoulder alignment (axes 1 and 3 collinear at q2 = 0) reads as one family.
    q2 = [f for f in fams if [x.joint for x in f.fixed] == ["panda_joint2"]]
    assert len(q2) == 1 and "and a surface in" in labels[fams.index(q2[0])]
    assert q2[0].certificate.codimension == 2
    # No family claims two fixed values where only one holds (the old fragments).
    for f in fams:
        for claim in f.certificate.claims:
            assert claim.published == any(x.index == claim.index for x in f.fixed)
    # Every fixed value is in its joint's range.
    for f in fams:
        for x in f.fixed:
            lo, hi = panda.limits[x.index]
            assert lo - 1e-9 <= x.value <= hi + 1e-9
    test_panda_fixed_values_hold_and_count_is_stable.counts = getattr(
        test_panda_fixed_values_hold_and_count_is_stable, "counts", []
    ) + [len(fams)]


def test_panda_family_count_does_not_depend_on_the_seed(panda_sweep):
    counts = [len(panda_sweep(seed).families) for seed in (0, 1, 2)]
    assert max(counts) - min(counts) <= 2, counts


def _srs(spec_dir):
    """A 7-DOF SRS arm (iiwa-like DH, no offsets): a spherical shoulder (axes 1-3
    meeting at the shoulder), an elbow, a spherical wrist (axes 5-7)."""
    d1, d3, d5, d7 = 0.34, 0.4, 0.4, 0.126
    rows = [
        (0.0, -math.pi / 2, d1, 0.0),
        (0.0, math.pi / 2, 0.0, 0.0),
        (0.0, math.pi / 2, d3, 0.0),
        (0.0, -math.pi / 2, 0.0, 0.0),
        (0.0, -math.pi / 2, d5, 0.0),
        (0.0, math.pi / 2, 0.0, 0.0),
        (0.0, 0.0, d7, 0.0),
    ]
    lim = [
        (-2.9, 2.9),
        (-2.0, 2.0),
        (-2.9, 2.9),
        (-2.0, 2.0),
        (-2.9, 2.9),
        (-2.0, 2.0),
        (-3.0, 3.0),
    ]
    return load_robot(write_dh_spec(spec_dir, rows, name="srs", limits=lim))


def test_srs_arm_families(tmp_path):
    """q4 = 0: the elbow stretched, the shoulder-to-wrist distance (which depends on
    q4 alone) at its maximum: rank 5 on the whole hyperplane, codimension 1, a
    boundary.  q2 = 0 and q6 = 0: axes 1/3 and 5/7 collinear, five distinct axes:
    rank ≤ 5 for every other joint value, codimension 2.  q2 = 0 (or q6 = 0) alone
    leaves six distinct twists, singular only on a further condition, such as
    (derived here) q3 = ±π/2: with the upper arm along axis 1, axis 4 is then
    perpendicular to axis 2, the wrist centre W lies in the plane of axes 1 and 2
    (both through the shoulder S), and both give W the same velocity direction
    (normal to that plane): joints 1, 2, 4 move W in two directions only.  The
    same on the wrist side: q6 = 0 and q5 = ±π/2.  With these limits (|q2|, |q4|,
    |q6| ≤ 2) nothing else holds joints fixed: every fixed value claimed is one of
    these."""
    robot = _srs(tmp_path)
    # Independent checks of the hand derivation.
    for q in _draws(robot, {3: 0.0}, 5, 1):
        assert _ratio(robot, q) < TOL
    for fixed in ({1: 0.0, 5: 0.0}, {1: 0.0, 2: math.pi / 2}, {4: -math.pi / 2, 5: 0.0}):
        for q in _draws(robot, fixed, 5, 2):
            assert _ratio(robot, q) < TOL
    for q in _draws(robot, {1: 0.0}, 5, 3):  # q2 = 0 alone is not singular
        assert _ratio(robot, q) > 1e-4
    res = run_sweep(robot, make_plan(robot.limits, "sobol", 8192, None, 0))
    fams = res.families
    by = {tuple((x.index, round(x.value, 2)) for x in f.fixed): f for f in fams}
    elbow = by[((3, 0.0),)]
    assert elbow.certificate.codimension == 1 and elbow.classification == "boundary"
    both = by[((1, 0.0), (5, 0.0))]
    assert both.certificate.codimension == 2
    allowed = [
        {3: 0.0},
        {1: 0.0, 5: 0.0},
        {1: 0.0, 2: math.pi / 2},
        {1: 0.0, 2: -math.pi / 2},
        {4: math.pi / 2, 5: 0.0},
        {4: -math.pi / 2, 5: 0.0},
        {1: 0.0},  # with a further condition ("and a surface in ...")
        {5: 0.0},
    ]
    for f in fams:
        got = {x.index: x.value for x in f.fixed}
        if got:
            assert any(
                got.keys() == a.keys() and all(abs(got[j] - v) < 1e-2 for j, v in a.items())
                for a in allowed
            ), f.label(robot)
    # The q4 = 0 slice absorbs its intersections with other sets.
    assert not any(3 in {x.index for x in f.fixed} and len(f.fixed) > 1 for f in fams)
    _check_published(robot, fams)


def test_untested_fragments_merge_into_the_family_stating_their_equations(panda):
    """A fragment whose claims were dropped only for lack of landings (every draw that
    reached the set held them) joins the family publishing those equations, with the
    same codimension; a fragment with a claim some draw refuted does not join on it."""
    from singscan.singular_set.certify import Certificate, Claim, _merge
    from singscan.singular_set.families import Family, FamilyKey, held
    from singscan.singular_set.refinement import Refined

    def member(k):
        return Refined(np.zeros(panda.n), np.ones(panda.n) / math.sqrt(panda.n), k, False)

    def fam(fixed, claims, codim, defining, k):
        key = (
            FamilyKey("fixed", tuple(j for j, _ in fixed), fixed[0][1])
            if fixed
            else FamilyKey("surface", tuple(defining))
        )
        names = tuple(panda.joints[j] for j in defining)
        cert = Certificate(16, tuple(claims), codim, panda.n - codim, names)
        return Family(
            key, tuple(held(panda, j, v) for j, v in fixed), list(names), [member(k)],
            certificate=cert,
        )  # fmt: skip

    def claim(j, v, landed, h, published=False):
        return Claim(j, panda.joints[j], v, landed, h, published)

    host = fam([(1, 0.0)], [claim(1, 0.0, 13, 13, True), claim(2, -1.5, 13, 6)], 2, (1, 2), 0)
    untested = fam([], [claim(1, 0.001, 6, 6), claim(3, -0.4, 6, 1)], 2, (1, 3), 1)
    refuted = fam([], [claim(1, 0.0, 7, 6)], 2, (1, 3), 2)
    other_codim = fam([], [claim(1, 0.0, 3, 3)], 1, (1,), 3)
    out = _merge(panda, [untested, refuted, other_codim, host])
    assert len(out) == 3
    assert {m.sample for m in out[0].members} == {0, 1} and out[0].certificate.merged == 2
    assert [x.joint for x in out[0].fixed] == ["panda_joint2"]


def _landings(robot, starts, seed):
    """Independent points of the singular set: scipy's bounded minimisation of
    σ_min/σ_1 over every joint from random starts (kept where it reaches 1e-7)."""
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(starts):
        x0 = lo + (hi - lo) * rng.random(robot.n)
        res = minimize(lambda q: _ratio(robot, q), x0, method="L-BFGS-B", bounds=list(zip(lo, hi)))
        if res.fun < 1e-7:
            out.append(res.x)
    return out


def test_panda_families_are_the_sets_an_independent_search_finds(panda, panda_sweep):
    """The Panda's singular set, found independently (scipy from random starts,
    plain SVD): every point of it has q2 = 0 (axes 1 and 3 collinear), or
    q5 = ±π/2, or q5 = 0 with q4 at the one value where that slice is singular;
    each is codimension 2 (a 6×7 Jacobian).  The sweep reports those sets, one
    family each (four with the two signs of q5), and no "codimension-2 set
    depending on …" collecting points of several (the old catch-all family held
    83 q2 = 0 points and 18 q5 = ±π/2 ones); every member lies on its family's
    equations and is singular by plain SVD.  At q5 = π/2 the further condition
    moves q6 with q4 (derived here), so the label names both, not q6 alone."""
    points = _landings(panda, 16, 11)
    assert len(points) >= 10
    res = panda_sweep(0)
    fams = res.families
    slice_ = [f for f in fams if [x.joint for x in f.fixed] == ["panda_joint4", "panda_joint5"]]
    assert len(slice_) == 1
    c4 = slice_[0].fixed[0].value
    for q in points:
        assert (
            abs(q[1]) < 1e-3
            or abs(abs(q[4]) - math.pi / 2) < 1e-3
            or (abs(q[4]) < 1e-3 and abs(q[3] - c4) < 1e-3)
        ), q
    kinds = []
    for f in fams:
        assert f.fixed, f.label(panda)  # every family states an equation
        assert f.certificate.codimension == 2
        fixed = {x.index: x.value for x in f.fixed}
        for m in f.members:
            assert _ratio(panda, m.q) < 1e-6
            assert all(
                abs(math.remainder(m.q[j] - v, 2 * math.pi)) < 2e-3 for j, v in fixed.items()
            )
        kinds.append(tuple(sorted((j, round(v, 2)) for j, v in fixed.items())))
    assert sorted(kinds) == sorted(
        [((1, 0.0),), ((4, -1.57),), ((4, 1.57),), ((3, round(c4, 2)), (4, 0.0))]
    )
    # q5 = π/2: the q6 where the set is, at two values of q4 (the rest held).
    from scipy.optimize import minimize_scalar

    q = np.array([0.3, -0.5, 0.4, -2.0, math.pi / 2, 3.3, 0.2])
    where = []
    for q4 in (-2.0, -1.2):
        q[3] = q4
        lo, hi = panda.limits[5]
        r = minimize_scalar(
            lambda x: _ratio(panda, np.r_[q[:5], x, q[6:]]),
            bounds=(2.8, hi),
            method="bounded",
            options={"xatol": 1e-10},
        )
        assert r.fun < 1e-6
        where.append(r.x)
    assert abs(where[0] - where[1]) > 0.01  # q6 on the set moves with q4
    q5 = next(f for f in fams if [x.joint for x in f.fixed] == ["panda_joint5"])
    assert {"panda_joint4", "panda_joint6"} <= set(q5.certificate.defining)


def test_alex_arm_publishes_no_slice_that_is_not_singular():
    """Alex's arm (7 joints, offsets): the shoulder-roll set sits near 2.2 rad but
    moves with the other joints (2.18-2.28 over an independent scipy search), so
    'LeftShoulderRoll = 2.196 and LeftWristRoll = 0' (once published: the slice's
    median σ ratio is 5e-4 by plain SVD) is no set.  Every family with as many fixed
    values as its codimension is singular on the whole slice (plain SVD on random
    draws), and LeftElbowPitch = 0 with LeftWristRoll = 0 (the elbow stretched, wrist
    axes 5 and 7 aligned) is one of them."""
    arm = load_robot("alex_nub_hands", frame="LeftGripperYawLink")
    for q in _draws(arm, {1: 2.196, 5: 0.0}, 8, 4):
        assert _ratio(arm, q) > 1e-5  # the old claim, refuted independently
    res = run_sweep(arm, make_plan(arm.limits, "sobol", 2048, None, 0))
    slices = [f for f in res.families if f.fixed and len(f.fixed) >= f.certificate.codimension]
    assert any({x.joint for x in f.fixed} == {"LeftElbowPitch", "LeftWristRoll"} for f in slices)
    for f in slices:
        fixed = {x.index: x.value for x in f.fixed}
        assert all(_ratio(arm, q) < 1e-5 for q in _draws(arm, fixed, 8, 5)), f.label(arm)
    _check_published(arm, res.families)


def test_baxter_wrist_set_names_the_joints_its_condition_moves_with():
    """Baxter's wrist: at left_w1 = 0.027 (axes of w0 and w2 in line, the offset
    between them making it 0.027, not 0) the slice is not singular (plain SVD); the
    further condition is dominated by w0 (w0 near ±π/2 on an independent scipy search)
    but w0 alone cannot meet it on most draws of the other joints (derived here:
    scipy along w0 only), so the family reads 'left_w1 = 0.027 and a surface in'
    joints beyond w0, not 'in left_w0' (a condition on w0 alone would be a fixed
    value, and the certificate refuted that)."""
    from scipy.optimize import minimize_scalar

    arm = load_robot("baxter", frame="left_gripper_base_link")
    w0, w1 = arm.joints.index("left_w0"), arm.joints.index("left_w1")
    res = run_sweep(arm, make_plan(arm.limits, "sobol", 2048, None, 0))
    fam = [f for f in res.families if [x.joint for x in f.fixed] == ["left_w1"]]
    assert len(fam) == 1
    c = fam[0].fixed[0].value
    assert abs(c - 0.027) < 2e-3
    ratios = [_ratio(arm, q) for q in _draws(arm, {w1: c}, 8, 6)]
    assert np.median(ratios) > 1e-4  # not a whole slice
    where = []
    for q in _draws(arm, {w1: c}, 12, 8):
        best = min(
            (
                minimize_scalar(
                    lambda x: _ratio(arm, np.r_[q[:w0], x, q[w0 + 1 :]]),
                    bounds=(a, a + 0.5),
                    method="bounded",
                    options={"xatol": 1e-10},
                )
                for a in np.arange(arm.limits[w0, 0], arm.limits[w0, 1] - 0.5, 0.5)
            ),
            key=lambda r: r.fun,
        )
        if best.fun < 1e-6:
            where.append(best.x)
    # Moving w0 alone reaches the set on few draws: the condition needs other joints.
    assert len(where) <= 6, where
    assert len(set(fam[0].certificate.defining) - {"left_w0", "left_w1"}) >= 1
    _check_published(arm, [fam[0]])


def test_tiago_arm_slice_read_a_little_off_its_set_is_published_at_the_set():
    """TIAGo's arm (torso held): with the elbow q4 = 0 and the wrist q6 = 0 (axes 5
    and 7 in line) the arm is singular whatever the other joints do (plain SVD on
    random draws, below).  Its members' median reads q4 ≈ 1.4e-5, where the slice's
    draws are regular at the rank tolerance: the family was published as "q6 = 0 and
    a surface in q3…q5".  The certificate projects those draws moving q4, q6 only;
    they land on q4 = q6 = 0, so the family is the fixed-joints slice, and the values
    it publishes are singular on independent draws."""
    arm = load_robot("tiago_dual", frame="arm_left_tool_link")
    q4, q6 = arm.joints.index("arm_left_4_joint"), arm.joints.index("arm_left_6_joint")
    assert all(_ratio(arm, q) < 1e-9 for q in _draws(arm, {q4: 0.0, q6: 0.0}, 8, 3))
    assert np.median([_ratio(arm, q) for q in _draws(arm, {q6: 0.0}, 8, 3)]) > 1e-4
    res = run_sweep(arm, make_plan(arm.limits, "sobol", 2048, None, 0))
    both = [f for f in res.families if {x.index for x in f.fixed} == {q4, q6}]
    assert len(both) == 1
    fixed = {x.index: x.value for x in both[0].fixed}
    assert max(abs(v) for v in fixed.values()) < 1e-4
    assert all(_ratio(arm, q) < 10 * TOL for q in _draws(arm, fixed, 12, 9))


def test_refinement_lands_on_a_codimension_two_set_instead_of_zigzagging(tmp_path):
    """The SRS arm's shoulder set q2 = 0 and q3 = ±π/2 (derived in
    test_srs_arm_families: codimension 2, away from the elbow q4 = 0 and the wrist
    q6 = 0).  There σ_6 grows cone-like and Newton's step on σ alone zigzags across
    the set (4-6 of 60 starts 0.01-0.05 rad off it never landed in 34 iterations);
    the second-order step on σ² lands every start, each on that set (to 1e-3) and
    singular by a plain Pinocchio + numpy SVD."""
    from singscan.singular_set.refinement import refine_many

    robot = _srs(tmp_path)
    rng = np.random.default_rng(3)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    P = 60
    Q = lo + (hi - lo) * rng.random((P, 7))

    def off(a, b):
        return rng.choice([-1.0, 1.0], P) * rng.uniform(a, b, P)

    Q[:, 1] = off(0.01, 0.05)
    Q[:, 2] = math.pi / 2 + off(0.01, 0.05)
    Q[:, 3], Q[:, 5] = off(0.6, 1.8), off(0.6, 1.8)
    Q[:, 4] = rng.uniform(-1.0, 1.0, P)
    landed = [q for q in refine_many(robot, Q, 6, TOL) if q is not None]
    assert len(landed) >= P - 1
    for q in landed:
        assert abs(q[1]) < 1e-3 and abs(abs(q[2]) - math.pi / 2) < 1e-3, q
        assert _ratio(robot, q) < TOL
