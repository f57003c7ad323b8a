"""Singular families: the value (what defines a family, its members, its class)
and its serialisation, and the classification of each family's members.

A family whose classified members disagree is ``mixed``, with the count of each
class, one example per class and the range of every other joint over the
members of each class.  Families are found by :mod:`singscan.singular_set.grouping` from the
points :mod:`singscan.singular_set.refinement` refines onto the singular set.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from singscan._util.angles import both_pi, in_range, wrap
from singscan._util.median import median
from singscan.classify.analysis import Settings
from singscan.classify.classification import Classification, classify_many
from singscan.measures.metrics import numerical_rank
from singscan.model.robot import Robot
from singscan.singular_set.normal_space import sigma_near_set
from singscan.singular_set.refinement import Refined, along_one_axis

#: Fixed-joint values closer than this (rad or m) belong to one family.
VALUE_TOL = 0.02
#: Classified members of a fixed-joint family have σ's slope across the set at
#: least this fraction of the family's median (see ``_apart``).
SLOPE_FRACTION = 0.1
#: Step (unit-free) at which that slope is measured.
SLOPE_PROBE = 1e-4
#: A family found from fewer distinct samples than this gets a ``coverage`` note.
FEW_HITS = 5


def coverage(hits: int) -> dict[str, Any]:
    """How firmly a sweep of this size finds a family, from its independent hits.

    The samples whose refinement lands on a set are, for uniform (random or
    scrambled Sobol') coverage, close to a Poisson count with the mean the sweep
    measured; another sweep of the same size (another seed) then finds none of
    them with probability about ``exp(-hits)``.  An estimate: Sobol' points
    spread more evenly than random ones (fewer misses), and the refinement
    budget (``refine_max``) can cap the hits of a wide band (more of them would
    have landed).

    Args:
        hits: distinct samples whose refinement landed on the family (≥ 0).

    Returns:
        ``{"hits", "miss_chance", "few", "words"}``: ``few`` when ``hits`` is
        below :data:`FEW_HITS`; ``words`` the note then, else ``""``.
    """
    miss = math.exp(-hits)
    words = (
        f"coverage: found from {hits} sample{'s' if hits != 1 else ''}; a sweep of this "
        f"size misses such a set about {miss:.0%} of the time (raise --samples to be sure "
        "it is the whole set, and to find sets as thin)"
        if hits < FEW_HITS
        else ""
    )
    return {"hits": hits, "miss_chance": miss, "few": hits < FEW_HITS, "words": words}


@dataclass(frozen=True)
class FixedJoint:
    """The joint a fixed-joint family holds fixed, and at what value.

    ``value`` is in rad (revolute: the representative in the joint's own range,
    :func:`singscan._util.angles.in_range`; ±π stored as π when both ends are in range)
    or the model's length unit (prismatic); ``periodic`` is True for revolute
    joints; ``pi_both`` False when only one of ±π is in the joint's range (the value
    is then printed as a number, never ``±π``).  Fields also read by name
    (``fixed["value"]``), as the mappings they replace.
    """

    index: int
    joint: str
    value: float
    periodic: bool
    pi_both: bool = True

    def __getitem__(self, name: str) -> Any:
        return getattr(self, name)

    @property
    def text(self) -> str:
        """The value as the reports print it (``±π`` for ±π)."""
        return value_text(self.value, self.periodic and self.pi_both)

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
    tilt: dict[str, Any] | None = None  # survives tilted joint axes? (sweep --tilt)
    #: What was checked (singscan.singular_set.certify.Certificate): fixed values on random draws,
    #: codimension, defining joints.  None when not certified.
    certificate: Any = None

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
            return " and ".join(f"{f.joint} = {f.text}" for f in self.fixed) + _surface_words(
                robot, self
            )
        codim = self.certificate.codimension if self.certificate is not None else 1
        what = "surface" if codim <= 1 else f"codimension-{codim} set"
        return f"{what} depending on " + ", ".join(self.depends_on)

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
            "coverage": coverage(len({m.sample for m in self.members})),
            "band_fraction": self.band_samples / total if total else 0.0,
            "example_q": self.members[0].q.tolist(),
            "examples": {k: list(v) for k, v in self.examples.items()},
            "regions": {k: dict(v) for k, v in self.regions.items()},
            "uncertain": self.uncertain,
            "separation": self.separation,
            **({"structure": self.structure} if self.structure is not None else {}),
            **({"tilt": self.tilt} if self.tilt is not None else {}),
            **(
                {
                    "certificate": self.certificate.to_json(),
                    "codimension": self.certificate.codimension,
                    "dimension": self.certificate.dimension,
                    "defining_joints": list(self.certificate.defining),
                }
                if self.certificate is not None
                else {}
            ),
        }


def _surface_words(robot: Robot, f: Family) -> str:
    """The part of a family's label its fixed values leave out: ``" and a surface in
    panda_joint3…panda_joint6"`` when its codimension exceeds them, else ``""``."""
    c = f.certificate
    if c is None or not f.fixed or c.codimension <= len(f.fixed):
        return ""
    fixed = {x.index for x in f.fixed}
    rest = sorted(j for j in (robot.joints.index(n) for n in c.defining) if j not in fixed)
    more = c.codimension - len(f.fixed)
    if not rest:
        return f" and {more} more condition{'s' if more > 1 else ''}"
    names = [robot.joints[j] for j in rest]
    contiguous = len(rest) > 2 and rest == list(range(rest[0], rest[-1] + 1))
    inner = f"{names[0]}…{names[-1]}" if contiguous else ", ".join(names)
    return f" and a {'surface' if more == 1 else f'codimension-{more} set'} in {inner}"


def value_text(value: float, periodic: bool) -> str:
    """A fixed value as the reports print it: ``±π`` near ±π (revolute), else 3 decimals."""
    if periodic and abs(abs(value) - math.pi) < VALUE_TOL:
        return "±π"
    return f"{value + 0.0:.3f}" if abs(value) >= 5e-4 else "0.000"


def held(robot: Robot, j: int, value: float) -> FixedJoint:
    """Joint ``j`` held at ``value``, as the reports give it: a revolute value in the
    joint's own range (:func:`singscan._util.angles.in_range`), π when it is ±π and both
    ends are in range (printed ``±π``).

    Args:
        robot: the robot; j: the joint (index among the moving joints).
        value: the value (rad or length unit), any representative.

    Returns:
        The :class:`FixedJoint`.
    """
    if robot.prismatic[j]:
        return FixedJoint(j, robot.joints[j], float(value), False)
    lo, hi = (float(x) for x in robot.limits[j])
    pi_both = both_pi(lo, hi, VALUE_TOL)
    v = snap_pi(wrap(float(value)), True) if pi_both else float(value)
    if not (pi_both and v == math.pi):
        v = in_range(v, lo, hi)
    return FixedJoint(j, robot.joints[j], v, True, pi_both)


def snap_pi(value: float, periodic: bool) -> float:
    """±π within ``VALUE_TOL`` is one value, π."""
    return math.pi if periodic and abs(abs(value) - math.pi) < VALUE_TOL else value


def _circular_mean(values: np.ndarray) -> float:
    return math.atan2(float(np.mean(np.sin(values))), float(np.mean(np.cos(values))))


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
    classify: Callable[..., list[Classification]] | None = None,
) -> int:
    """Classify members of each family exactly; the others inherit the nearest class.

    Up to ``per_family`` members, chosen by :func:`spread` to cover the family,
    are classified with :func:`singscan.classify.classification.classify` (the test of
    ``check``); in a fixed-joint family with enough of them, only members away
    from every other singular set are picked (their normal is along the joint's
    axis and σ's slope across the set is not small: where another set crosses, the
    class found within the probe's ε is that compound set's).  When they
    disagree the family is mixed and up to ``per_family`` more are classified
    (farthest-point order continued) so that the counts and each class's region
    (the range of every joint over its members) rest on more points.  Every
    member takes the class of the nearest classified one (Euclidean distance in
    q).  A fixed joint's value becomes the mean of its members' values (circular
    mean for revolute joints, in rad).

    Why ``per_family`` (default 6) is enough to see a mixed family: a class holding a
    fraction p of the family is missed by N independent draws with probability
    (1 - p)^N — below 5 % for p ≥ 0.4 at N = 6; the farthest-point picks are
    spread over the family, so a class holding a connected region wider than the
    spacing of the picks is not missed at all.  A class confined to a small corner
    of a family can still be missed; the per-sample classes then inherit the
    majority there.

    Args:
        robot: the robot swept.
        families: from :func:`singscan.singular_set.grouping.group`; updated in place (kinds,
            classes, examples, regions, uncertain count, fixed values).
        rg: the generic rank.
        settings: rank tolerance and probe settings.
        per_family: members classified per family (≥ 1), twice that at most when
            the family is mixed.
        budget: points classified at most in all (``None``: no bound).  When it
            binds, the first picks of every family come first (the first member of
            each family, then the second, ...), then the extra picks of mixed
            families in family order; a family left with none is ``unclassified``.
        classify: a function that gives the results of
            :func:`singscan.classify.classification.classify_many` (the default), such as the
            sweep's, which shares the points out among processes.

    Returns:
        The number of points classified.
    """
    # Phase 1: the first per_family picks of every family; phase 2: the rest of
    # the picks of the families found mixed.  Each phase is one batched probe.
    # A budget of 0 (an interrupted sweep's) probes nothing: no order to compute.
    orders = [_order(robot, f, rg, settings, per_family) if budget != 0 else [] for f in families]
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
        if not todo:
            continue
        points, where = [], []
        for fi, i in todo:
            q = families[fi].members[i].q
            U, s, Vt = np.linalg.svd(robot.jacobian(q))
            points.append((q, U, Vt, int(numerical_rank(s, settings.tol)), s))
            where.append(fi)
        run = classify_many if classify is None else classify
        for fi, c in zip(where, run(robot, points, rg, settings.probe)):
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
        f.separation = ""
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
        f.fixed = tuple(_averaged(robot, x, Q[:, x.index]) for x in f.fixed)
    return done


def _order(robot: Robot, f: Family, rg: int, settings: Settings, per_family: int) -> list[int]:
    """The members of ``f`` to classify, in order: :func:`spread` over the members
    apart from other singular sets (:func:`_apart`) when there are enough of them."""
    Q = np.array([m.q for m in f.members])
    pool = np.arange(len(Q))
    if f.key.single:
        clean = np.flatnonzero(_apart(robot, f, Q, rg, settings))
        if len(clean) >= per_family:
            pool = clean
    return [int(pool[i]) for i in spread(Q[pool], 2 * per_family)]


def _apart(robot: Robot, f: Family, Q: np.ndarray, rg: int, settings: Settings) -> np.ndarray:
    """Members of a fixed-joint family ``q_j = c`` away from every other singular set.

    Where another set crosses, ``σ ∝ |q_j − c| |f₂|``: the normal is blurred by
    ``f₂`` and the slope ``a = ∂σ/∂|q_j − c|`` falls towards 0 (the rank need not
    drop further, so the other singular values do not show it).  A probe there
    sees the other set within its ε, and the class found is the compound set's.
    A member is apart when its normal is ``e_j`` and ``a`` is at least
    ``SLOPE_FRACTION`` of the family's median.
    """
    j, P = f.key.joint, len(Q)
    step = np.zeros(robot.n)
    step[j] = SLOPE_PROBE * robot.joint_scale[j]
    Qs = np.concatenate([Q + step, Q - step])
    s = sigma_near_set(robot, Qs, rg, settings.backend)  # 1e-4 from the set: a full SVD
    a = (s[:P] + s[P:]) / (2 * SLOPE_PROBE)
    clean = np.array([along_one_axis(m.normal) for m in f.members], dtype=bool)
    return clean & (a >= SLOPE_FRACTION * float(median(a)))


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


def _averaged(robot: Robot, x: FixedJoint, values: np.ndarray) -> FixedJoint:
    mean = _circular_mean(values) if x.periodic else float(np.mean(values))
    return held(robot, x.index, mean)
