"""Singular families: refine near-singular samples onto the singular set and
group the refined points by what defines them.

Refinement.  ``s(q) = σ_{r_g}(q)`` (unit-free) vanishes exactly on the
singular set and grows linearly away from it (``|det J|``-like for a
codimension-1 set, cone-like for higher codimension), so the Newton
projection ``q ← q − s ∇s / ‖∇s‖²`` lands on the set in a few steps.  ``∇s``
is taken by forward differences.  A point counts as refined when
``σ_{r_g}/σ_1 < tol / 10``; samples whose σ ratio has a positive local
minimum (near-singular but no singular set nearby) are dropped.

Grouping.  At a refined point the normal of the singular set has components
``|∂s/∂q_j|``.  Joints with a normalised component above ``DEPENDS_TOL`` are the
ones the singular condition *depends on*.  When that is a single joint, the
set is ``q_j = c`` locally: a *fixed-joint* family, keyed by ``(j, c)`` with
revolute values wrapped to (-π, π] and ±π merged.  Otherwise the family is a
surface keyed by the set of joints it depends on — unless the set has
codimension ≥ 2 with a normal space spanned by joint axes (``q_i = c_i`` and
``q_j = c_j`` at once, the planar 3R's four collinear postures): ``σ`` grows
cone-like there, so ``∇s`` is no normal.  The codimension and normal space come
from the Hessian of ``s²``, smooth across the set (:func:`normal_space`); such a
set is a *fixed-joints* family keyed by all its fixed values, never merged with
another because their joint sets overlap.

Classification.  A family whose classified members disagree is ``mixed``, with
the count of each class, one example per class and the range of every other
joint over the members of each class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from .analysis import Settings
from .classify import classify_many
from .kernels import evaluate
from .metrics import floored_ratio, numerical_rank
from .robot import Robot

#: Normalised normal components above this mark a joint the family depends on.
DEPENDS_TOL = 0.05
#: A set is ``q_j = c`` when every other normal component is below this (exact
#: zeros up to finite-difference noise).
FIXED_TOL = 1e-3
#: Fixed-joint values closer than this (rad or m) belong to one family.
VALUE_TOL = 0.02
#: Eigenvalues of the Hessian of s² above this fraction of the largest are normal.
CODIM_TOL = 1e-3
#: A normal space is spanned by joint axes when its projector's diagonal is within
#: this of 0 or 1.
AXIS_TOL = 0.05
#: Finite-difference step of the Hessian of s² (unit-free joint units).
HESS_STEP = 1e-4
NEWTON_ITERATIONS = 30
FD_STEP = 1e-7


@dataclass
class Refined:
    """A point on the singular set, found from a sample."""

    q: np.ndarray
    normal: np.ndarray  # |∂s/∂q_j|, normalised to unit length
    sample: int  # index of the sample it came from
    singular_sample: bool  # the sample itself was singular (no refinement needed)
    # Singular samples of the chunk this point stands for (itself included):
    # their count always, their indices only when per-sample output is kept.
    weight: int = 1
    represents: np.ndarray | None = None


def _ratio_and_sigma(
    robot: Robot, Q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    b = evaluate(robot, Q, rg, tol, backend=backend)
    # Floored, so that a Jacobian with one singular value converges too.
    return floored_ratio(b.sigma_min, b.sigma_max), b.sigma_min


def normal_magnitudes(
    robot: Robot, q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> np.ndarray:
    """The normal of the singular set at a point, component magnitudes.

    Args:
        robot: the robot.
        q: a point on (or near) the singular set (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``(n,)`` values ``|∂s/∂q_j|`` in unit-free joint coordinates
        (one-sided differences), normalised to unit length (zeros if all vanish).
    """
    return normals(robot, np.asarray(q, dtype=float)[None, :], rg, tol, backend)[0]


def normals(
    robot: Robot, Q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> np.ndarray:
    """:func:`normal_magnitudes` of many points, in one batched evaluation.

    Args:
        robot: the robot.
        Q: ``(P, n)`` points on (or near) the singular set (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``(P, n)``: row i is the normal at ``Q[i]``, as in :func:`normal_magnitudes`.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.n)
    P, n = Q.shape
    if P == 0:
        return np.zeros((0, n))
    h = 1e-5
    # Steps and derivatives in unit-free joint coordinates (prismatic q / L).
    steps = h * np.diag(robot.joint_scale)
    stacked = np.concatenate([Q[:, None, :], Q[:, None, :] + steps[None]], axis=1)
    _, s = _ratio_and_sigma(robot, stacked.reshape(-1, n), rg, tol, backend)
    s = s.reshape(P, n + 1)
    g = np.abs(s[:, 1:] - s[:, :1]) / h
    norm = np.linalg.norm(g, axis=1)
    return np.divide(g, norm[:, None], out=g.copy(), where=norm[:, None] > 0)


def normal_space(
    robot: Robot, q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> np.ndarray:
    """Orthonormal basis ``(n, c)`` of the normal space of the singular set at ``q``.

    ``s² = σ_{r_g}²`` is smooth across the set and grows quadratically in its
    normal directions whatever the codimension c, so the eigenvectors of its
    Hessian (central differences, unit-free joint coordinates) with eigenvalues
    above ``CODIM_TOL`` times the largest span the normal space.

    Args:
        robot: the robot; q: a point on the singular set (rad / m).
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        The basis as columns, in unit-free joint coordinates.
    """
    n, h = robot.n, HESS_STEP
    E = h * np.diag(robot.joint_scale)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    pts = [q] + [q + sgn * E[i] for i in range(n) for sgn in (1, -1)]
    for i, j in pairs:
        pts += [q + E[i] + E[j], q + E[i] - E[j], q - E[i] + E[j], q - E[i] - E[j]]
    _, s = _ratio_and_sigma(robot, np.array(pts), rg, tol, backend)
    f = s**2
    H = np.zeros((n, n))
    for i in range(n):
        H[i, i] = (f[1 + 2 * i] + f[2 + 2 * i] - 2 * f[0]) / h**2
    base = 1 + 2 * n
    for k, (i, j) in enumerate(pairs):
        a, b, c, d = f[base + 4 * k : base + 4 * k + 4]
        H[i, j] = H[j, i] = (a - b - c + d) / (4 * h * h)
    lam, V = np.linalg.eigh(H)
    return V[:, lam > CODIM_TOL * max(float(lam[-1]), 1e-300)]


def fixed_joints(
    robot: Robot, q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> tuple[int, ...]:
    """The joints held fixed by a set of codimension ≥ 2 spanned by joint axes, or ()."""
    N = normal_space(robot, q, rg, tol, backend)
    if N.shape[1] < 2:
        return ()
    diag = np.einsum("jc,jc->j", N, N)  # diagonal of the projector N Nᵀ
    if np.all((diag < AXIS_TOL) | (diag > 1 - AXIS_TOL)):
        joints = tuple(int(j) for j in np.flatnonzero(diag > 0.5))
        return joints if len(joints) == N.shape[1] else ()
    return ()


def refine(
    robot: Robot,
    q0: np.ndarray,
    rg: int,
    tol: float,
    axes: tuple[int, ...] = (),
    backend: str | None = None,
) -> np.ndarray | None:
    """Newton projection of ``q0`` onto the singular set ``σ_{r_g} = 0``.

    Args:
        robot: the robot.
        q0: the starting sample (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance; refined means ``σ_{r_g}/σ_1 < tol / 10``.
        axes: the joints that may move (a sweep over a slice stays in it);
            empty for all.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        The refined point within the joint limits, or ``None`` when the
        projection does not get there (no singular set nearby).
    """
    return refine_many(robot, np.asarray(q0, dtype=float)[None, :], rg, tol, axes, backend)[0]


def refine_many(
    robot: Robot,
    Q0: np.ndarray,
    rg: int,
    tol: float,
    axes: tuple[int, ...] = (),
    backend: str | None = None,
) -> list[np.ndarray | None]:
    """:func:`refine` of many samples at once: every Newton iteration evaluates
    the points still moving and their difference steps in one batch.

    Each point follows exactly the iteration of :func:`refine` (the batch only
    shares the evaluation call), so its result does not depend on the others
    beyond the evaluation's documented accuracy.

    Args:
        robot: the robot.
        Q0: ``(P, n)`` starting samples (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance; refined means ``σ_{r_g}/σ_1 < tol / 10``.
        axes: the joints that may move; empty for all.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        One entry per sample: the refined point, or ``None`` (see :func:`refine`).
    """
    q = np.array(Q0, dtype=float).reshape(-1, robot.n)
    P, n = q.shape
    out: list[np.ndarray | None] = [None] * P
    # Rows: unit steps of the unit-free joint coordinates that may move.
    eye = np.diag(robot.joint_scale)
    eye = eye[list(axes)] if axes else eye
    k = eye.shape[0]
    scale = np.asarray(robot.joint_scale)
    active = np.arange(P)
    for _ in range(NEWTON_ITERATIONS):
        if active.size == 0:
            break
        qa = q[active]
        stacked = np.concatenate([qa[:, None, :], qa[:, None, :] + FD_STEP * eye[None]], axis=1)
        ratio, s = _ratio_and_sigma(robot, stacked.reshape(-1, n), rg, tol, backend)
        ratio, s = ratio.reshape(-1, k + 1), s.reshape(-1, k + 1)
        done = ratio[:, 0] < tol / 10
        for i in active[done]:
            out[i] = robot.clip(q[i]) if np.all(q[i] == robot.clip(q[i])) else None
        g = (s[:, 1:] - s[:, :1]) / FD_STEP  # gradients in unit-free coordinates
        gg = np.einsum("ij,ij->i", g, g)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = (s[:, 0] / gg)[:, None] * (g @ eye)  # back to q
            # A long step means the linear model is poor here: no singular set is close.
            short = np.linalg.norm(step / scale, axis=1) <= 0.5
        moving = ~done & (gg != 0.0) & short
        q[active[moving]] -= step[moving]
        active = active[moving]
    return out


@dataclass(frozen=True)
class FixedJoint:
    """The joint a fixed-joint family holds fixed, and at what value.

    ``value`` is in rad (revolute, wrapped to (-π, π], ±π stored as π) or the
    model's length unit (prismatic); ``periodic`` is True for revolute joints.
    Fields also read by name (``fixed["value"]``), as the mappings they replace.
    """

    index: int
    joint: str
    value: float
    periodic: bool

    def __getitem__(self, name: str) -> Any:
        return getattr(self, name)

    @property
    def text(self) -> str:
        """The value as the reports print it (``±π`` for ±π)."""
        return value_text(self.value, self.periodic)

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "joint": self.joint, "value": self.value, "text": self.text}


@dataclass(frozen=True)
class FamilyKey:
    """What groups refined points into one family.

    ``kind`` is ``"fixed"`` (the set ``q_j = value`` locally, ``joints = (j,)``;
    or ``q_j = values[k]`` for every ``joints[k]`` when it fixes several joints at
    once) or ``"surface"`` (``joints``: the joints its normal depends on, ``value``
    None).
    """

    kind: Literal["fixed", "surface"]
    joints: tuple[int, ...]
    value: float | None = None
    #: A fixed-joints key (codimension ≥ 2): one value per joint of ``joints``.
    values: tuple[float, ...] = ()

    @property
    def single(self) -> bool:
        """A key holding one joint fixed (``q_j = value``)."""
        return self.kind == "fixed" and not self.values

    @property
    def joint(self) -> int:
        """The fixed joint of a fixed-joint key."""
        return self.joints[0]

    @property
    def fixed_value(self) -> float:
        """The value of a fixed-joint key (rad or length unit)."""
        if self.value is None:
            raise ValueError(f"a {self.kind} family key holds no value")
        return self.value

    def sort_text(self) -> str:
        """Deterministic tie-break text for ordering families."""
        if self.kind == "fixed":
            return repr(("fixed", self.joints, self.value, self.values))
        return repr(("surface", self.joints))


@dataclass
class Family:
    """A connected piece of the singular set, as the sweep saw it."""

    key: FamilyKey
    fixed: tuple[FixedJoint, ...]
    depends_on: list[str]
    members: list[Refined] = field(default_factory=list)
    band_samples: int = 0
    kinds: dict[str, int] = field(default_factory=dict)  # classified: kind -> count
    classified: int = 0
    classes: list[str] = field(default_factory=list)  # per member
    examples: dict[str, list[float]] = field(default_factory=dict)  # kind -> one q
    #: kind -> {joint: [lo, hi]} over the classified members of that kind (mixed only)
    regions: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    uncertain: int = 0  # classified members whose verdict is not certain
    separation: str = ""  # mixed: a one-joint threshold that splits the classes, if any
    structure: dict[str, Any] | None = None  # structural / accidental (sweep --structure)

    @property
    def classification(self) -> str:
        """boundary | interior | mixed (classified members disagree) | unclassified."""
        if not self.kinds:
            return "unclassified"
        return "mixed" if self.mixed else next(iter(self.kinds))

    @property
    def majority(self) -> str:
        """The most frequent class among the classified members."""
        if not self.kinds:
            return "unclassified"
        return max(sorted(self.kinds), key=lambda k: self.kinds[k])

    @property
    def mixed(self) -> bool:
        return sum(1 for v in self.kinds.values() if v) > 1

    def label(self, robot: Robot) -> str:
        if self.fixed:
            return ", ".join(f"{f.joint} = {f.text}" for f in self.fixed)
        return "surface depending on " + ", ".join(self.depends_on)

    def to_json(self, robot: Robot, total: int) -> dict[str, Any]:
        """The family's entry in ``singscan.sweep/1`` (``total``: samples in the sweep)."""
        return {
            "label": self.label(robot),
            "classification": self.classification,
            "majority": self.majority,
            "mixed": self.mixed,
            "kinds": dict(self.kinds),
            "classified": self.classified,
            "fixed": [x.to_json() for x in self.fixed],
            "depends_on": list(self.depends_on),
            "count": len(self.members),
            "band_fraction": self.band_samples / total if total else 0.0,
            "example_q": self.members[0].q.tolist(),
            "examples": {k: list(v) for k, v in self.examples.items()},
            "regions": {k: dict(v) for k, v in self.regions.items()},
            "uncertain": self.uncertain,
            "separation": self.separation,
            **({"structure": self.structure} if self.structure is not None else {}),
        }


def value_text(value: float, periodic: bool) -> str:
    if periodic and abs(abs(value) - math.pi) < VALUE_TOL:
        return "±π"
    return f"{value + 0.0:.3f}" if abs(value) >= 5e-4 else "0.000"


def _wrap(value: float) -> float:
    w = math.atan2(math.sin(value), math.cos(value))
    return math.pi if abs(w - (-math.pi)) < 1e-12 else w


def _snap_pi(value: float, periodic: bool) -> float:
    """±π within ``VALUE_TOL`` is one value, π."""
    return math.pi if periodic and abs(abs(value) - math.pi) < VALUE_TOL else value


def _circular_mean(values: np.ndarray) -> float:
    return math.atan2(float(np.mean(np.sin(values))), float(np.mean(np.cos(values))))


def family_key(
    robot: Robot, r: Refined, rg: int = 0, tol: float = 0.0, backend: str | None = None
) -> tuple[FamilyKey, tuple[FixedJoint, ...], list[str]]:
    """The key that groups a refined point, its fixed joints and dependencies.

    With ``rg`` given, a point whose normal is not a single joint axis is tested
    for a set of codimension ≥ 2 fixing several joints (:func:`fixed_joints`).
    """
    dep = [j for j in range(robot.n) if r.normal[j] > DEPENDS_TOL]
    names = [robot.joints[j] for j in dep]

    def held(j: int) -> FixedJoint:
        periodic = not robot.prismatic[j]
        value = _snap_pi(_wrap(float(r.q[j])) if periodic else float(r.q[j]), periodic)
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
                d = abs(_wrap(float(a.members[0].q[j]) - b.key.fixed_value))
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


def spread(points: np.ndarray, count: int) -> list[int]:
    """Up to ``count`` points chosen to cover a set (farthest-point order).

    Args:
        points: ``(k, n)`` points.
        count: how many to choose (≥ 1).

    Returns:
        Indices into ``points``, the first point first.
    """
    if len(points) <= count:
        return list(range(len(points)))
    chosen = [0]
    d = np.linalg.norm(points - points[0], axis=1)
    while len(chosen) < count:
        nxt = int(np.argmax(d))
        chosen.append(nxt)
        d = np.minimum(d, np.linalg.norm(points - points[nxt], axis=1))
    return chosen


def classify_families(
    robot: Robot,
    families: list[Family],
    rg: int,
    settings: Settings,
    per_family: int,
    budget: int | None = None,
) -> int:
    """Classify members of each family exactly; the others inherit the nearest class.

    Up to ``per_family`` members, chosen by :func:`spread` to cover the family,
    are classified with :func:`singscan.classify.classify` (the test of
    ``check``).  When they disagree the family is mixed and up to ``per_family``
    more are classified (farthest-point order continued) so that the counts and
    each class's region (the range of every joint over its members) rest on more
    points.  Every member takes the class of the nearest classified one (Euclidean
    distance in q).  A fixed joint's value becomes the mean of its members' values
    (circular mean for revolute joints, in rad).

    Why ``per_family`` (default 6) is enough to see a mixed family: a class holding a
    fraction p of the family is missed by N independent draws with probability
    (1 - p)^N — below 5 % for p ≥ 0.4 at N = 6; the farthest-point picks are
    spread over the family, so a class holding a connected region wider than the
    spacing of the picks is not missed at all.  A class confined to a small corner
    of a family can still be missed; the per-sample classes then inherit the
    majority there.

    Args:
        robot: the robot swept.
        families: from :func:`group`; updated in place (kinds, classes, examples,
            regions, uncertain count, fixed values).
        rg: the generic rank.
        settings: rank tolerance and probe settings.
        per_family: members classified per family (≥ 1), twice that at most when
            the family is mixed.
        budget: points classified at most in all (``None``: no bound).  When it
            binds, the first picks of every family come first (the first member of
            each family, then the second, ...), then the extra picks of mixed
            families in family order; a family left with none is ``unclassified``.

    Returns:
        The number of points classified.
    """
    # Phase 1: the first per_family picks of every family; phase 2: the rest of
    # the picks of the families found mixed.  Each phase is one batched probe.
    orders = [
        spread(Q, 2 * per_family) for Q in (np.array([m.q for m in f.members]) for f in families)
    ]
    chosen: list[list[int]] = [o[:per_family] for o in orders]
    wanted = sum(map(len, chosen))
    left = 2 * per_family * len(families) if budget is None else max(0, budget)
    if left < wanted:  # round-robin: every family's first pick first
        rounds = [(j, fi) for j in range(per_family) for fi, c in enumerate(chosen) if j < len(c)]
        take = [0] * len(chosen)
        for _, fi in rounds[:left]:
            take[fi] += 1
        chosen = [c[:t] for c, t in zip(chosen, take)]
    left -= sum(map(len, chosen))
    found: list[list[str]] = [[] for _ in families]
    uncertain_of = [0] * len(families)
    for phase in (0, 1):
        todo: list[tuple[int, int]] = []
        for fi in range(len(families)):
            if phase == 0:
                todo += [(fi, i) for i in chosen[fi]]
            elif len(set(found[fi])) >= 2 and len(chosen[fi]) == per_family:
                extra = orders[fi][per_family : per_family + left]
                left -= len(extra)
                chosen[fi] = chosen[fi] + extra
                todo += [(fi, i) for i in extra]
        points, where = [], []
        for fi, i in todo:
            q = families[fi].members[i].q
            U, s, Vt = np.linalg.svd(robot.jacobian(q))
            points.append((q, U, Vt, int(numerical_rank(s, settings.tol))))
            where.append(fi)
        for fi, c in zip(where, classify_many(robot, points, rg, settings.probe)):
            found[fi].append(c.kind)
            uncertain_of[fi] += c.singular and not c.certain
    done = 0
    for f, picks, kinds, uncertain in zip(families, chosen, found, uncertain_of):
        Q = np.array([m.q for m in f.members])
        done += len(picks)
        f.classified = len(picks)
        f.uncertain = uncertain
        f.kinds = {k: kinds.count(k) for k in ("boundary", "interior") if kinds.count(k)}
        f.examples = {
            k: Q[picks[kinds.index(k)]].tolist() for k in ("boundary", "interior") if k in kinds
        }
        f.regions = {}
        if f.mixed:
            for k in f.kinds:
                P = Q[[p for p, kind in zip(picks, kinds) if kind == k]]
                f.regions[k] = {
                    robot.joints[j]: [float(P[:, j].min()), float(P[:, j].max())]
                    for j in range(robot.n)
                    if j not in f.key.joints or f.key.kind == "surface"
                }
            f.separation = _separation(robot, Q[picks], kinds)
        P = Q[picks]
        if not picks:  # the budget left none for this family
            f.classes = ["unclassified"] * len(Q)
        else:
            nearest = (
                np.argmin(((Q[:, None, :] - P[None, :, :]) ** 2).sum(-1), axis=1)
                if len(Q)
                else np.zeros(0, int)
            )
            f.classes = [kinds[k] for k in nearest]
        f.fixed = tuple(_averaged(x, Q[:, x.index]) for x in f.fixed)
    return done


def _separation(robot: Robot, P: np.ndarray, kinds: list[str]) -> str:
    """A threshold on one joint that splits the classified points by class, in words
    (``"boundary where wrist_1_joint < 0.412, interior above"``); '' if none does.

    The threshold is the midpoint of the widest gap between the two classes along
    the joint; only joints with every point of one class on one side count.
    """
    labels = np.array(kinds)
    classes = sorted(set(kinds) - {"regular"})
    if len(classes) != 2:
        return ""
    best: tuple[float, str] = (0.0, "")
    for j in range(robot.n):
        a, b = P[labels == classes[0], j], P[labels == classes[1], j]
        for lo, hi, below, above in (
            (a, b, classes[0], classes[1]),
            (b, a, classes[1], classes[0]),
        ):
            gap = float(hi.min() - lo.max())
            if gap > best[0]:
                t = float(lo.max() + gap / 2)
                best = (gap, f"{below} where {robot.joints[j]} < {t:.3f}, {above} above")
    return best[1]


def _averaged(x: FixedJoint, values: np.ndarray) -> FixedJoint:
    mean = _circular_mean(values) if x.periodic else float(np.mean(values))
    return replace(x, value=_snap_pi(mean, x.periodic))
