"""Grouping: refined points on the singular set → singular families.

At a refined point the normal of the singular set has components
``|∂s/∂q_j|``.  Joints with a normalised component above ``DEPENDS_TOL`` are the
ones the singular condition *depends on*.  When that is a single joint, the
set is ``q_j = c`` locally: a *fixed-joint* family, keyed by ``(j, c)`` with
revolute values wrapped to (-π, π] and ±π merged.  Otherwise the family is a
surface keyed by the set of joints it depends on — unless the set has
codimension ≥ 2 with a normal space spanned by joint axes
(:func:`singscan.singular_set.normal_space.fixed_joints`); such a set is a *fixed-joints*
family keyed by all its fixed values, never merged with another because their
joint sets overlap.

A normal measured next to the set rather than on it is blurred: by finite-difference
noise, and near the meeting of two fixed-joint sets ``q_i = c_i`` and
``q_j = c_j`` (the UR5's elbow and wrist) by the other set, since ``s`` behaves
like ``K |q_i − c_i| |q_j − c_j|`` there (the rank drops by one only, so ``σ``
is the product's smallest factor).  Before such a point is called a surface, each
joint that dominates its normal is tested directly (:func:`fixed_value`): project
onto the set moving that joint alone, from the point and from steps of every other
joint; on ``q_j = c`` every projection lands on the same value.
"""

from __future__ import annotations

import math
from types import EllipsisType

import numpy as np

from singscan._util.angles import wrap
from singscan._util.median import median
from singscan.model.robot import Robot
from singscan.singular_set.certify import certify
from singscan.singular_set.families import VALUE_TOL, Family, FamilyKey, FixedJoint, held, snap_pi
from singscan.singular_set.normal_space import fixed_joints, fixed_joints_many
from singscan.singular_set.refinement import FIXED_TOL, Refined, project_along

#: Normalised normal components above this mark a joint the family depends on.
DEPENDS_TOL = 0.05
#: A joint whose normal component reaches this (it outweighs all others together)
#: is tested for a set ``q_j = c``.
CANDIDATE_TOL = 0.7
#: Step of that test (unit-free joint units: rad, or length / length scale).
SLOPE_STEP = 0.05


def fixed_value(
    robot: Robot, q: np.ndarray, j: int, rg: int, tol: float, backend: str | None = None
) -> float | None:
    """The value c when the singular set through (or next to) ``q`` is ``q_j = c``.

    ``q`` is projected onto the set moving ``q_j`` alone
    (:func:`singscan.singular_set.refinement.project_along`), giving ``c``; so is
    ``q ± δ e_k`` for every other joint k (δ = ``SLOPE_STEP``, unit-free), giving
    ``c_k±``.  The set is ``q_j = c`` when its slope ``|c_k± − c| / δ`` is below
    ``FIXED_TOL`` (:mod:`singscan.singular_set.refinement`) along every other joint.  Measured
    on the set itself, the test holds where ``s`` is the product of two factors
    (two sets meeting), whose gradient is no normal.

    Args:
        robot: the robot; q: a point on or next to the singular set (rad / m).
        j: the joint tested.
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``c`` (rad or length unit) when the set is ``q_j = c`` there, else ``None``
        (a surface, a set of higher codimension, or no set along ``q_j``).
    """
    q = np.asarray(q, dtype=float)
    return fixed_values(robot, q[None, :], [j], rg, tol, backend)[0]


def fixed_values(
    robot: Robot,
    Q: np.ndarray,
    joints: list[int],
    rg: int,
    tol: float,
    backend: str | None = None,
    normals: np.ndarray | None = None,
) -> list[float | None]:
    """:func:`fixed_value` of many points at once (point i tested for ``joints[i]``).

    With ``normals`` given, each point is first tested along the joint of its
    next-largest normal component alone, which shows a surface's slope first: a
    surface is rejected after three projections instead of ``2n − 1``.

    Args:
        robot: the robot; Q: ``(P, n)`` points (rad / m); joints: ``P`` joints.
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).
        normals: ``(P, n)`` normal magnitudes at the points, if known.

    Returns:
        One entry per point, as :func:`fixed_value`.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.n)
    out: list[float | None] = [None] * len(Q)
    alive = list(range(len(Q)))
    if normals is not None and robot.n > 1:
        nrm = np.array(normals, dtype=float).reshape(-1, robot.n)
        nrm[np.arange(len(nrm)), joints] = -1.0
        firsts = [[int(k)] for k in np.argmax(nrm, axis=1)]
        _, slope = _slopes(robot, Q[alive], [joints[i] for i in alive], firsts, rg, tol, backend)
        alive = [i for i, m in zip(alive, slope) if m < FIXED_TOL]
    if alive:
        others = [[k for k in range(robot.n) if k != joints[i]] for i in alive]
        c, slope = _slopes(robot, Q[alive], [joints[i] for i in alive], others, rg, tol, backend)
        for i, ci, m in zip(alive, c, slope):
            out[i] = float(ci) if m < FIXED_TOL else None
    return out


def _slopes(
    robot: Robot,
    Q: np.ndarray,
    joints: list[int],
    others: list[list[int]],
    rg: int,
    tol: float,
    backend: str | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per point i: ``c`` (its projection along ``joints[i]``) and the set's largest
    slope ``|c_k± − c| / δ`` over the joints ``others[i]`` (``inf`` when a
    projection finds no set), in one batched projection.  Every point steps the
    same number of joints (``others`` is ``P × m``)."""
    P, n = len(Q), robot.n
    if P == 0:
        return np.zeros(0), np.zeros(0)
    J0 = np.asarray(joints, dtype=int)
    steps = (SLOPE_STEP * np.diag(robot.joint_scale))[np.asarray(others, dtype=int).reshape(P, -1)]
    # Point i's rows: q, then q + E_k for its joints k, then q − E_k.
    rows = np.concatenate([Q[:, None, :], Q[:, None, :] + steps, Q[:, None, :] - steps], axis=1)
    J = np.repeat(J0, rows.shape[1])
    proj = project_along(robot, rows.reshape(-1, n), J, rg, tol, backend)
    mine = proj[np.arange(len(proj)), J].reshape(P, -1)  # each row's value of its joint
    d = np.abs(mine[:, 1:] - mine[:, :1]) / (SLOPE_STEP * robot.joint_scale[J0])[:, None]
    turn = np.abs(wrap(mine[:, 1:] - mine[:, :1])) / SLOPE_STEP
    d = np.where(robot.prismatic[J0][:, None], d, turn)
    slope = d.max(axis=1) if d.shape[1] else np.zeros(P)
    # A point counts only when every one of its projections found the set.
    found = np.isfinite(mine).all(axis=1)
    return np.where(found, mine[:, 0], math.nan), np.where(found, slope, math.inf)


def dominant(robot: Robot, r: Refined) -> int | None:
    """The joint whose normal component outweighs all others together, when the
    normal does not already say the set is ``q_j = c``: the joint to test with
    :func:`fixed_value`, or ``None``."""
    runner_up = np.sort(r.normal)[-2] if robot.n > 1 else 0.0
    j = int(np.argmax(r.normal))
    if r.normal[j] >= CANDIDATE_TOL and not runner_up < FIXED_TOL:
        return j
    return None


def _held(robot: Robot, r: Refined, j: int, at: float | None = None) -> FixedJoint:
    """Joint ``j`` held at ``at`` (default: its value at ``r``), as reported
    (:func:`singscan.singular_set.families.held`)."""
    return held(robot, j, float(r.q[j]) if at is None else at)


def _key_value(robot: Robot, j: int, v: float) -> float:
    """A fixed value as keys compare it: revolute wrapped to (-π, π], ±π as π."""
    periodic = not robot.prismatic[j]
    return snap_pi(wrap(v) if periodic else v, periodic)


#: A family key, its fixed joints and the names of the joints it depends on.
_Keyed = tuple[FamilyKey, tuple[FixedJoint, ...], list[str]]


def _direct_key(
    robot: Robot,
    r: Refined,
    rg: int,
    tol: float,
    backend: str | None,
    tested: float | None | EllipsisType,
) -> _Keyed | None:
    """:func:`family_key` where the normal or the ``q_j = c`` test decides it;
    ``None`` when it takes the normal space (:func:`_axes_key`)."""
    dep = [j for j in range(robot.n) if r.normal[j] > DEPENDS_TOL]
    # The second-largest normal component; a one-joint robot has none.
    runner_up = np.sort(r.normal)[-2] if robot.n > 1 else 0.0
    if len(dep) == 1 and runner_up < FIXED_TOL:
        x = _held(robot, r, dep[0])
        return FamilyKey("fixed", (x.index,), _key_value(robot, x.index, x.value)), (x,), [x.joint]
    j = dominant(robot, r) if rg else None
    if j is not None:
        c = fixed_value(robot, r.q, j, rg, tol, backend) if tested is ... else tested
        if c is not None:
            x = _held(robot, r, j, c)
            return FamilyKey("fixed", (j,), _key_value(robot, j, c)), (x,), [x.joint]
    return None


def _axes_key(robot: Robot, r: Refined, several: tuple[int, ...]) -> _Keyed:
    """:func:`family_key` past :func:`_direct_key`: a fixed-joints key when the
    normal space fixes the joints ``several``, else a surface."""
    if several:
        xs = tuple(_held(robot, r, j) for j in several)
        values = tuple(_key_value(robot, x.index, x.value) for x in xs)
        key = FamilyKey("fixed", several, None, values)
        return key, xs, [x.joint for x in xs]
    dep = [j for j in range(robot.n) if r.normal[j] > DEPENDS_TOL]
    return FamilyKey("surface", tuple(dep)), (), [robot.joints[j] for j in dep]


def family_key(
    robot: Robot,
    r: Refined,
    rg: int = 0,
    tol: float = 0.0,
    backend: str | None = None,
    tested: float | None | EllipsisType = ...,
) -> tuple[FamilyKey, tuple[FixedJoint, ...], list[str]]:
    """The key that groups a refined point, its fixed joints and dependencies.

    With ``rg`` given, a point whose normal is dominated by one joint j but not
    only along it is tested for a set ``q_j = c`` (:func:`fixed_value`; ``tested``
    is its result when already known), and a point whose normal is not a single
    joint axis for a set of codimension ≥ 2 fixing several joints
    (:func:`singscan.singular_set.normal_space.fixed_joints`).
    """
    keyed = _direct_key(robot, r, rg, tol, backend, tested)
    if keyed is not None:
        return keyed
    return _axes_key(robot, r, fixed_joints(robot, r.q, rg, tol, backend) if rg else ())


def _same_fixed(robot: Robot, a: FamilyKey, b: FamilyKey) -> bool:
    """Two fixed keys on the same joints with every value within ``VALUE_TOL``."""
    if a.joints != b.joints or a.single != b.single:
        return False
    va = (a.fixed_value,) if a.single else a.values
    vb = (b.fixed_value,) if b.single else b.values
    for j, x, y in zip(a.joints, va, vb):
        d = abs(x - y) / robot.joint_scale[j] if robot.prismatic[j] else abs(wrap(x - y))
        if d >= VALUE_TOL:
            return False
    return True


def group(
    robot: Robot,
    refined: list[Refined],
    rg: int = 0,
    tol: float = 0.0,
    backend: str | None = None,
) -> list[Family]:
    """Group refined points into families (fixed-joint values within ``VALUE_TOL``).

    Args:
        robot: the robot.
        refined: points on the singular set with their normals.
        rg, tol: generic rank and rank tolerance; with ``rg`` given, sets that fix
            several joints at once are found (see :func:`family_key`).
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        The families, most populated first (ties in a deterministic order).
    """
    families: list[Family] = []
    # The q_j = c tests of every point that needs one, in one batched projection.
    tests: list[float | None | EllipsisType] = [...] * len(refined)
    todo = [(i, j) for i, r in enumerate(refined) if (j := dominant(robot, r)) is not None]
    if rg and todo:
        values = fixed_values(
            robot,
            np.array([refined[i].q for i, _ in todo]),
            [j for _, j in todo],
            rg,
            tol,
            backend,
            np.array([refined[i].normal for i, _ in todo]),
        )
        for (i, _), v in zip(todo, values):
            tests[i] = v
    keyed = [_direct_key(robot, r, rg, tol, backend, t) for r, t in zip(refined, tests)]
    # The points the direct tests leave undecided: their normal spaces in one batch.
    rest = [i for i, k in enumerate(keyed) if k is None]
    Q = np.array([refined[i].q for i in rest]).reshape(-1, robot.n)
    several = fixed_joints_many(robot, Q, rg, tol, backend) if rg else [()] * len(rest)
    axes_of = dict(zip(rest, several))
    for i, (r, k) in enumerate(zip(refined, keyed)):
        key, fixed, names = k if k is not None else _axes_key(robot, r, axes_of[i])
        target = None
        for f in families:
            if key.kind == "fixed" and f.key.kind == "fixed":
                if _same_fixed(robot, key, f.key):
                    target = f
                    break
            elif key == f.key:
                target = f
                break
        if target is None:
            target = Family(key, fixed, names)
            families.append(target)
        target.members.append(r)
    # One surface seen from different points can show a smaller dependency set
    # where a component of its normal happens to be small: merge nested sets.
    merged = True
    while merged:
        merged = False
        surfaces = [f for f in families if f.key.kind == "surface"]
        for a in surfaces:
            for b in surfaces:
                if a is not b and set(a.key.joints) <= set(b.key.joints):
                    b.members.extend(a.members)
                    families.remove(a)
                    merged = True
                    break
            if merged:
                break
    # A surface point whose normal is dominated by one joint, next to that
    # joint's fixed family, is that family seen from an imperfect refinement.
    for a in [f for f in families if f.key.kind == "surface" and len(f.key.joints) == 1]:
        j = a.key.joint
        for b in families:
            if b.key.single and b.key.joint == j:
                d = abs(wrap(float(a.members[0].q[j]) - b.key.fixed_value))
                if d < 10 * VALUE_TOL:
                    b.members.extend(a.members)
                    families.remove(a)
                    break
    # A surface's dependencies: joints whose normal component is large at most of
    # its points (points near another singular set have noisy normals).
    for f in families:
        if f.key.kind == "surface":
            med = median(np.array([m.normal for m in f.members]))
            dep = [j for j in f.key.joints if med[j] > DEPENDS_TOL] or list(f.key.joints)
            f.depends_on = [robot.joints[j] for j in dep]
    # Most populated first; ties by key so the order is deterministic.
    families.sort(key=lambda f: (-len(f.members), f.key.sort_text()))
    # Every claim checked on random draws, fragments of one set merged.
    return certify(robot, families, rg, tol, backend) if rg else families
