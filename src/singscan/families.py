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
surface keyed by the set of joints it depends on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from .analysis import Settings
from .classify import classify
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
    h = 1e-5
    # Steps and derivatives in unit-free joint coordinates (prismatic q / L).
    Q = np.vstack([q, q + h * np.diag(robot.joint_scale)])
    _, s = _ratio_and_sigma(robot, Q, rg, tol, backend)
    g = np.abs(s[1:] - s[0]) / h
    norm = np.linalg.norm(g)
    return g / norm if norm > 0 else g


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

    Returns:
        The refined point within the joint limits, or ``None`` when the
        projection does not get there (no singular set nearby).
    """
    q = q0.copy()
    # Rows: unit steps of the unit-free joint coordinates that may move.
    eye = np.diag(robot.joint_scale)
    eye = eye[list(axes)] if axes else eye
    for _ in range(NEWTON_ITERATIONS):
        Q = np.vstack([q, q + FD_STEP * eye])
        ratio, s = _ratio_and_sigma(robot, Q, rg, tol, backend)
        if ratio[0] < tol / 10:
            return robot.clip(q) if np.all(q == robot.clip(q)) else None
        g = (s[1:] - s[0]) / FD_STEP  # gradient in unit-free coordinates
        gg = float(g @ g)
        if gg == 0.0:
            return None
        step = (s[0] / gg) * (g @ eye)  # back to q
        # A long step means the linear model is poor here: no singular set is close.
        if np.linalg.norm(step / robot.joint_scale) > 0.5:
            return None
        q = q - step
    return None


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

    ``kind`` is ``"fixed"`` (the set ``q_j = value`` locally, ``joints = (j,)``)
    or ``"surface"`` (``joints``: the joints its normal depends on, ``value`` None).
    """

    kind: Literal["fixed", "surface"]
    joints: tuple[int, ...]
    value: float | None = None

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
            return repr(("fixed", self.joint, self.value))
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

    @property
    def classification(self) -> str:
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
            "mixed": self.mixed,
            "kinds": dict(self.kinds),
            "classified": self.classified,
            "fixed": [x.to_json() for x in self.fixed],
            "depends_on": list(self.depends_on),
            "count": len(self.members),
            "band_fraction": self.band_samples / total if total else 0.0,
            "example_q": self.members[0].q.tolist(),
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


def family_key(robot: Robot, r: Refined) -> tuple[FamilyKey, tuple[FixedJoint, ...], list[str]]:
    """The key that groups a refined point, its fixed joints and dependencies."""
    dep = [j for j in range(robot.n) if r.normal[j] > DEPENDS_TOL]
    names = [robot.joints[j] for j in dep]
    # The second-largest normal component; a one-joint robot has none.
    runner_up = np.sort(r.normal)[-2] if robot.n > 1 else 0.0
    if len(dep) == 1 and runner_up < FIXED_TOL:
        j = dep[0]
        periodic = not robot.prismatic[j]
        value = _snap_pi(_wrap(float(r.q[j])) if periodic else float(r.q[j]), periodic)
        return (
            FamilyKey("fixed", (j,), value),
            (FixedJoint(j, robot.joints[j], value, periodic),),
            names,
        )
    return FamilyKey("surface", tuple(dep)), (), names


def group(robot: Robot, refined: list[Refined]) -> list[Family]:
    """Group refined points into families (fixed-joint values within ``VALUE_TOL``).

    Args:
        robot: the robot.
        refined: points on the singular set with their normals.

    Returns:
        The families, most populated first (ties in a deterministic order).
    """
    families: list[Family] = []
    for r in refined:
        key, fixed, names = family_key(robot, r)
        target = None
        for f in families:
            if key.kind == "fixed" and f.key.kind == "fixed" and f.key.joint == key.joint:
                d = abs(f.key.fixed_value - key.fixed_value) / robot.joint_scale[key.joint]
                if fixed[0].periodic:
                    d = min(d, 2 * math.pi - d)
                if d < VALUE_TOL:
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
            if b.key.kind == "fixed" and b.key.joint == j:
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
    robot: Robot, families: list[Family], rg: int, settings: Settings, per_family: int
) -> int:
    """Classify members of each family exactly; the others inherit the nearest class.

    Up to ``per_family`` members, chosen by :func:`spread` to cover the family,
    are classified with :func:`singscan.classify.classify` (the test of
    ``check``); every member takes the class of the nearest classified one
    (Euclidean distance in q).  A fixed joint's value becomes the mean of its
    members' values (circular mean for revolute joints, in rad).

    Args:
        robot: the robot swept.
        families: from :func:`group`; updated in place (kinds, classes, fixed values).
        rg: the generic rank.
        settings: rank tolerance and probe settings.
        per_family: members classified per family (≥ 1).

    Returns:
        The number of points classified.
    """
    done = 0
    for f in families:
        Q = np.array([m.q for m in f.members])
        picks = spread(Q, per_family)
        kinds = []
        for i in picks:
            q = Q[i]
            U, s, Vt = np.linalg.svd(robot.jacobian(q))
            rank = int(numerical_rank(s, settings.tol))
            kinds.append(
                classify(robot, q, U, Vt, rank, rg, settings.probe).kind if rank < rg else "regular"
            )
        done += len(picks)
        f.classified = len(picks)
        f.kinds = {k: kinds.count(k) for k in ("boundary", "interior") if kinds.count(k)}
        P = Q[picks]
        nearest = (
            np.argmin(((Q[:, None, :] - P[None, :, :]) ** 2).sum(-1), axis=1)
            if len(Q)
            else np.zeros(0, int)
        )
        f.classes = [kinds[k] for k in nearest]
        f.fixed = tuple(_averaged(x, Q[:, x.index]) for x in f.fixed)
    return done


def _averaged(x: FixedJoint, values: np.ndarray) -> FixedJoint:
    mean = _circular_mean(values) if x.periodic else float(np.mean(values))
    return replace(x, value=_snap_pi(mean, x.periodic))
