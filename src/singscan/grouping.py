"""Grouping: refined points on the singular set → singular families.

At a refined point the normal of the singular set has components
``|∂s/∂q_j|``.  Joints with a normalised component above ``DEPENDS_TOL`` are the
ones the singular condition *depends on*.  When that is a single joint, the
set is ``q_j = c`` locally: a *fixed-joint* family, keyed by ``(j, c)`` with
revolute values wrapped to (-π, π] and ±π merged.  Otherwise the family is a
surface keyed by the set of joints it depends on — unless the set has
codimension ≥ 2 with a normal space spanned by joint axes
(:func:`singscan.singular_set.fixed_joints`); such a set is a *fixed-joints*
family keyed by all its fixed values, never merged with another because their
joint sets overlap.
"""

from __future__ import annotations

import math

import numpy as np

from .families import VALUE_TOL, Family, FamilyKey, FixedJoint, snap_pi, wrap
from .robot import Robot
from .singular_set import Refined, fixed_joints

#: Normalised normal components above this mark a joint the family depends on.
DEPENDS_TOL = 0.05
#: A set is ``q_j = c`` when every other normal component is below this (exact
#: zeros up to finite-difference noise).
FIXED_TOL = 1e-3


def family_key(
    robot: Robot, r: Refined, rg: int = 0, tol: float = 0.0, backend: str | None = None
) -> tuple[FamilyKey, tuple[FixedJoint, ...], list[str]]:
    """The key that groups a refined point, its fixed joints and dependencies.

    With ``rg`` given, a point whose normal is not a single joint axis is tested
    for a set of codimension ≥ 2 fixing several joints (:func:`singscan.singular_set.fixed_joints`).
    """
    dep = [j for j in range(robot.n) if r.normal[j] > DEPENDS_TOL]
    names = [robot.joints[j] for j in dep]

    def held(j: int) -> FixedJoint:
        periodic = not robot.prismatic[j]
        value = snap_pi(wrap(float(r.q[j])) if periodic else float(r.q[j]), periodic)
        return FixedJoint(j, robot.joints[j], value, periodic)

    # The second-largest normal component; a one-joint robot has none.
    runner_up = np.sort(r.normal)[-2] if robot.n > 1 else 0.0
    if len(dep) == 1 and runner_up < FIXED_TOL:
        x = held(dep[0])
        return FamilyKey("fixed", (x.index,), x.value), (x,), names
    several = fixed_joints(robot, r.q, rg, tol, backend) if rg else ()
    if several:
        xs = tuple(held(j) for j in several)
        key = FamilyKey("fixed", several, None, tuple(x.value for x in xs))
        return key, xs, [x.joint for x in xs]
    return FamilyKey("surface", tuple(dep)), (), names


def _same_fixed(robot: Robot, a: FamilyKey, b: FamilyKey) -> bool:
    """Two fixed keys on the same joints with every value within ``VALUE_TOL``."""
    if a.joints != b.joints or a.single != b.single:
        return False
    va = (a.fixed_value,) if a.single else a.values
    vb = (b.fixed_value,) if b.single else b.values
    for j, x, y in zip(a.joints, va, vb):
        d = abs(x - y) / robot.joint_scale[j]
        if not robot.prismatic[j]:
            d = min(d, 2 * math.pi - d)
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
    for r in refined:
        key, fixed, names = family_key(robot, r, rg, tol, backend)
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
            med = np.median(np.array([m.normal for m in f.members]), axis=0)
            dep = [j for j in f.key.joints if med[j] > DEPENDS_TOL] or list(f.key.joints)
            f.depends_on = [robot.joints[j] for j in dep]
    # Most populated first; ties by key so the order is deterministic.
    families.sort(key=lambda f: (-len(f.members), f.key.sort_text()))
    return families
