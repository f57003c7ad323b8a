"""A family is a claim, and every claim carries its certificate.

Grouping (:mod:`singscan.singular_set.grouping`) names a family by the joints its points
*seem* to fix.  On a redundant arm that is often false: where the set has
codimension 2 (the Panda's ``q2 = 0``, where axes 1 and 3 line up, *and* one
condition on ``q3 … q6``), the second condition's locally dominant joint reads
like a second fixed value.  This module checks each claim before it is published.

Fixed values.  For a family holding the joints ``F`` at values ``c_F``, first
the slice: ``DRAWS`` configurations with ``q_F = c_F`` and every other joint
uniform in its range.  When every one is singular (``σ_{r_g}/σ_1`` below the rank
tolerance), the family is that whole slice and its claims hold.  When some are
not, those draws are projected moving the joints F only: all landing within
``MEMBER_TOL`` of ``c_F``, and all singular held at the landings' median, they make
the family the slice at that median (values read a little off the set).  Otherwise the
set needs a further condition; ``DRAWS`` configurations are drawn with ``q_F`` a
random ``OFFSET`` away from ``c_F`` (so that landing on ``c_F`` says something:
a joint the projection need not move would stay where it started) and every other
joint uniform; each is projected onto the singular set moving the joints of the
family only (:func:`singscan.singular_set.refinement.refine_many`, ``axes``: F and the
defining joints below).  The
claim ``q_j = c_j`` (j ∈ F) *holds on a draw* when the projection lands with
``σ_{r_g}/σ_1 < tol/10`` (the rank tolerance of ``refine``) and ``q_j`` within
``MEMBER_TOL`` (10⁻³) of ``c_j``; the share is taken over the draws whose projection
reached the set at all (at least ``MIN_LANDED`` of them must).  A true set
``q_j = c_j`` (of any codimension) holds on every draw that lands: the draws are
singular already, or become so moving the family's other joints.  A joint fixed
only locally (the second condition's dominant joint) lands elsewhere on most
draws.  A claim is published when it holds on at least ``HOLD_SHARE`` of the
draws; the others are dropped from the family's fixed values (and kept in its
certificate).

Dimension.  The codimension of the set is the rank of its normal space at the
family's members (:func:`singscan.singular_set.normal_space.normal_spaces`: eigenvectors of
the Hessian of σ²), the most frequent over up to ``CODIM_POINTS`` spread
members; its *defining joints* are those whose axis has a component in the
normal space (projector diagonal above ``AXIS_TOL``).  A family with fewer
published fixed values than its codimension reads "q_j = c and a surface in …".

Merging.  Families whose published claims are the same equations (same fixed
joints and values within ``VALUE_TOL``, same codimension; or surfaces with the
same defining joints) are one set seen in fragments, and are merged; so is a
family inside a whole slice published as another (``q4 = 0 and q2 = 0`` inside
``q4 = 0``); and so is a fragment whose claims were all dropped for lack of
landings (every draw that reached the set held them: never refuted; claims a
draw refuted are left out) into the family of the same codimension publishing
those equations, or into another such fragment with the same claims.  Last, a
member of a family publishing no fixed value (codimension ≥ 2) that satisfies the
published equations of a family of the same codimension joins it: grouping read
both sets' normal-space joints alike (the Panda's ``q2 = 0`` and ``q5 = ±π/2``
points in one "codimension-2 set depending on q2, q4, q6").

A further condition left on as many joints as it has equations would be fixed
values; when a claim on one of them was refuted, the joints weakly involved
(projector diagonal above ``WEAK_AXIS_TOL`` at a measured member) are named too:
the Panda's ``q5 = ±π/2 and a surface in q4, q6``, not "in q6".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from singscan._util.angles import wrap
from singscan._util.median import median
from singscan.model.robot import Robot
from singscan.singular_set.families import VALUE_TOL, Family, FamilyKey, FixedJoint, held, spread
from singscan.singular_set.normal_space import AXIS_TOL, normal_spaces
from singscan.singular_set.refinement import ratio_and_sigma, refine_many

#: Draws of the other joints per family (the issue asks for at least 16).
DRAWS = 16
#: A fixed value is published when it holds on at least this share of the draws.
HOLD_SHARE = 0.9
#: A claim needs at least this share of the draws to reach the singular set (a
#: projection that finds no set says nothing about the claim).
MIN_LANDED = 0.5
#: The claimed joints start this far (unit-free, either side) from their values.
OFFSET = (0.03, 0.15)
#: Members at which the normal space is measured, per family.
CODIM_POINTS = 3
#: A joint weakly involved in a family's further condition (see ``_widened``).
WEAK_AXIS_TOL = AXIS_TOL / 100
#: A refined member satisfies a published fixed value within this (unit-free): members
#: land on their equations to ~1e-5; chance points of another set within it are rare.
MEMBER_TOL = VALUE_TOL / 20


@dataclass(frozen=True)
class Claim:
    """One fixed value a family was grouped by, and how it held on the draws.

    Attributes:
        index: the joint (among the moving joints); joint: its name.
        value: the claimed value (rad or length unit, in the joint's range).
        landed: draws whose projection reached the singular set (of ``DRAWS``).
        held: of those, the draws that landed on ``q_j = c``.
        published: at least ``MIN_LANDED`` of the draws landed and the claim held
            on at least ``HOLD_SHARE`` of them.
    """

    index: int
    joint: str
    value: float
    landed: int
    held: int
    published: bool

    @property
    def share(self) -> float:
        """Of the draws that landed on the singular set, the share on ``q_j = c``."""
        return self.held / self.landed if self.landed else 0.0

    def to_json(self) -> dict[str, object]:
        return {
            "index": self.index,
            "joint": self.joint,
            "value": self.value,
            "landed": self.landed,
            "held": self.held,
            "share": self.share,
            "published": self.published,
        }


@dataclass(frozen=True)
class Certificate:
    """What was checked about a family, and how it came out.

    Attributes:
        draws: configurations drawn (0 when the family claims no fixed value).
        claims: the fixed values it was grouped by, each with its share.
        codimension: of the singular set in joint space (rank of its normal space).
        dimension: ``n − codimension``.
        defining: names of the joints its equations involve.
        merged: families merged into this one (1 when none).
    """

    draws: int
    claims: tuple[Claim, ...]
    codimension: int
    dimension: int
    defining: tuple[str, ...]
    merged: int = 1

    def to_json(self) -> dict[str, object]:
        return {
            "draws": self.draws,
            "hold_share": HOLD_SHARE,
            "claims": [c.to_json() for c in self.claims],
            "codimension": self.codimension,
            "dimension": self.dimension,
            "defining_joints": list(self.defining),
            "merged": self.merged,
        }


def _shares(
    robot: Robot,
    families: list[Family],
    moving: list[tuple[int, ...]],
    rg: int,
    tol: float,
    backend: str | None,
    rng: np.random.Generator,
) -> tuple[list[np.ndarray], list[bool]]:
    """Per family: how many draws landed on the singular set, then per fixed value
    how many of those landed on it (one refine per set of moving joints); and whether
    the family's slice ``q_F = c_F`` was singular on every draw."""
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    out = [np.zeros(1 + len(f.fixed)) for f in families]
    whole = [False] * len(families)
    # First the slice itself: with q_F = c_F and the others drawn, singular on every
    # draw means the family is the whole slice (q_j = c, or several such at once).
    claiming = [fi for fi, f in enumerate(families) if f.fixed]
    if not claiming:
        return out, whole
    on = lo + (hi - lo) * rng.random((len(claiming), DRAWS, robot.n))
    for k, fi in enumerate(claiming):
        for x in families[fi].fixed:
            on[k, :, x.index] = x.value
    ratio, _ = ratio_and_sigma(robot, on.reshape(-1, robot.n), rg, tol, backend)
    singular = (ratio < tol).reshape(len(claiming), DRAWS)
    onto = _slice_landings(
        robot,
        families,
        [(k, fi) for k, fi in enumerate(claiming) if not singular[k].all()],
        on,
        rg,
        tol,
        backend,
    )
    starts, owner = [], []
    for k, fi in enumerate(claiming):
        f = families[fi]
        if singular[k].all() or fi in onto:
            out[fi] = np.full(1 + len(f.fixed), float(DRAWS))
            whole[fi] = True
            if fi in onto:
                f.fixed = onto[fi]
                f.key = _key(robot, f.fixed, (), f.key)
            continue
        Q = lo + (hi - lo) * rng.random((DRAWS, robot.n))
        for x in f.fixed:
            off = rng.uniform(*OFFSET, DRAWS) * rng.choice([-1.0, 1.0], DRAWS)
            Q[:, x.index] = np.clip(
                x.value + off * robot.joint_scale[x.index], lo[x.index], hi[x.index]
            )
        starts.append(Q)
        owner.append(fi)
    # One refine per family's axes: batch the families with the same fixed joints.
    by_axes: dict[tuple[int, ...], list[int]] = {}
    for k, fi in enumerate(owner):
        by_axes.setdefault(moving[fi], []).append(k)
    retry: list[int] = []
    for axes, ks in list(by_axes.items()) + [((), retry)]:
        if not ks:
            continue
        Q = np.concatenate([starts[k] for k in ks])
        landed = refine_many(robot, Q, rg, tol, axes=axes, backend=backend)
        for b, k in enumerate(ks):
            f = families[owner[k]]
            if axes and sum(q is not None for q in landed[b * DRAWS : (b + 1) * DRAWS]) < (
                MIN_LANDED * DRAWS
            ):
                retry.append(k)  # too few reached the set: once more, every joint moving
                continue
            hits = np.zeros(len(f.fixed))
            found = 0
            for q in landed[b * DRAWS : (b + 1) * DRAWS]:
                if q is None:
                    continue
                found += 1
                for i, x in enumerate(f.fixed):
                    hits[i] += _distance(robot, x.index, q[x.index], x.value) < MEMBER_TOL
            out[owner[k]] = np.concatenate([[found], hits])
    return out, whole


def _distance(robot: Robot, j: int, q: np.ndarray | float, c: float) -> np.ndarray:
    """Unit-free distance of joint ``j``'s value(s) ``q`` from ``c`` (revolute: wrapped;
    prismatic: over the joint's length scale): the one measure every comparison of a
    fixed value here uses."""
    d = np.asarray(q, dtype=float) - c
    return np.abs(d) / robot.joint_scale[j] if robot.prismatic[j] else np.abs(wrap(d))


def _slice_landings(
    robot: Robot,
    families: list[Family],
    failed: list[tuple[int, int]],
    on: np.ndarray,
    rg: int,
    tol: float,
    backend: str | None,
) -> dict[int, tuple[FixedJoint, ...]]:
    """The families whose slice is singular once its values are found to precision.

    A value read off a few refined members can sit a little off its set (TIAGo's
    ``arm_left_4_joint = 1.4e-5`` on ``q4 = 0``: the slice's draws are then
    regular at the rank tolerance).  Each slice draw ``q_F = c_F`` that failed
    (``failed``: (row of ``on``, family)) is projected moving the fixed joints
    ``F`` only.  When every draw lands within ``MEMBER_TOL`` of ``c_F``, the set
    is the slice at the landings' values — a fixed value the other joints move
    (Alex's shoulder roll, 2.16–2.26 rad over the draws) lands away from it —
    provided the same draws held at those values are all singular.

    Returns:
        Family index → its fixed values at the landings' median (in range).
    """
    by_fixed: dict[tuple[int, ...], list[tuple[int, int]]] = {}
    for k, fi in failed:
        by_fixed.setdefault(tuple(x.index for x in families[fi].fixed), []).append((k, fi))
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    found: dict[int, tuple[FixedJoint, ...]] = {}
    slices: dict[int, int] = {}
    for axes, rows in by_fixed.items():
        landed = refine_many(
            robot,
            np.concatenate([on[k] for k, _ in rows]),
            rg,
            tol,
            axes=tuple(sorted(axes)),
            backend=backend,
        )
        for b, (k, fi) in enumerate(rows):
            qs = landed[b * DRAWS : (b + 1) * DRAWS]
            if any(q is None for q in qs):
                continue
            L = np.array(qs)
            fixed = families[fi].fixed
            if any(
                _distance(robot, x.index, L[:, x.index], x.value).max() >= MEMBER_TOL for x in fixed
            ):
                continue
            values = []
            for x in fixed:
                d = L[:, x.index] - x.value
                step = float(np.median(d if robot.prismatic[x.index] else wrap(d)))
                values.append(float(np.clip(x.value + step, lo[x.index], hi[x.index])))
            found[fi] = tuple(held(robot, x.index, v) for x, v in zip(fixed, values))
            slices[fi] = k
    # The landings' values are a claim too: the same draws, held at them, must all
    # be singular (σ ratio below the rank tolerance), or the family stays as it was.
    if not found:
        return found
    keys = list(found)
    Q = np.concatenate([on[slices[fi]] for fi in keys])
    for b, fi in enumerate(keys):
        for x in found[fi]:
            Q[b * DRAWS : (b + 1) * DRAWS, x.index] = x.value
    ratio, _ = ratio_and_sigma(robot, Q, rg, tol, backend)
    singular = np.all((ratio < tol).reshape(len(keys), DRAWS), axis=1).tolist()
    return {fi: found[fi] for b, fi in enumerate(keys) if singular[b]}


def _codimensions(
    robot: Robot, families: list[Family], rg: int, tol: float, backend: str | None
) -> list[tuple[int, tuple[int, ...], np.ndarray]]:
    """Per family: the codimension (most frequent over its spread members), the
    defining joints (median projector diagonal above ``AXIS_TOL``) and the largest
    projector diagonal per joint over those members."""
    picks = []
    for f in families:
        Q = np.array([m.q for m in f.members])
        picks.append(Q[spread(Q, CODIM_POINTS)])
    if not picks:
        return []
    bases = normal_spaces(robot, np.concatenate(picks), rg, tol, backend)
    out, a = [], 0
    for P in picks:
        Ns = bases[a : a + len(P)]
        a += len(P)
        dims = [N.shape[1] for N in Ns]
        codim = max(set(dims), key=lambda c: (dims.count(c), -c))
        diags = np.array([np.einsum("jc,jc->j", N, N) for N in Ns])
        diag = median(diags)
        out.append(
            (int(codim), tuple(int(j) for j in np.flatnonzero(diag > AXIS_TOL)), diags.max(axis=0))
        )
    return out


def _widened(
    defining: tuple[int, ...], kept: tuple, codim: int, refuted: set[int], weakest: np.ndarray
) -> tuple[int, ...]:
    """The defining joints, with the weakly involved ones added when the further
    condition would otherwise read as one on too few joints.

    A family publishing ``k`` fixed values with codimension ``c > k`` has ``c − k``
    further conditions; on ``c − k`` joints only they would be fixed values, and a
    claim on such a joint the draws refuted says they are not (the Panda's
    ``q5 = ±π/2`` set: ``q6``'s value there moves with ``q4``, whose projector
    diagonal is 0.002–0.03, below ``AXIS_TOL``).  Then every joint whose diagonal
    reaches ``WEAK_AXIS_TOL`` at one of the measured members is named too.
    """
    fixed = {x.index for x in kept}
    rest = [j for j in defining if j not in fixed]
    if codim <= len(kept) or len(rest) > codim - len(kept) or not (set(rest) & refuted):
        return defining
    weak = {int(j) for j in np.flatnonzero(weakest > WEAK_AXIS_TOL)} - fixed
    return tuple(sorted(set(defining) | weak))


def certify(
    robot: Robot,
    families: list[Family],
    rg: int,
    tol: float,
    backend: str | None = None,
    seed: int = 0,
) -> list[Family]:
    """Check every family's fixed values on random draws, give its dimension, merge
    fragments of one set; the families as published.

    Args:
        robot: the robot; families: from grouping (members refined onto the set).
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).
        seed: seed of the draws (the verdicts do not depend on it but for claims
            near ``HOLD_SHARE``).

    Returns:
        The families, each with its :class:`Certificate` (``family.certificate``),
        fixed values only where they hold, fragments merged; most populated first.
    """
    if not families or rg == 0:
        return families
    rng = np.random.default_rng(seed)
    dims = _codimensions(robot, families, rg, tol, backend)
    # The family's own joints: its fixed ones and those its equations involve.
    moving = [
        tuple(sorted({x.index for x in f.fixed} | set(defining)))
        for f, (_, defining, _) in zip(families, dims)
    ]
    shares, whole = _shares(robot, families, moving, rg, tol, backend, rng)
    for f, counts, slice_, (codim, defining, weakest) in zip(families, shares, whole, dims):
        landed = int(counts[0])
        claims = tuple(
            Claim(
                x.index,
                x.joint,
                x.value,
                landed,
                int(h),
                bool(landed >= MIN_LANDED * DRAWS and h >= HOLD_SHARE * landed),
            )
            for x, h in zip(f.fixed, counts[1:])
        )
        if not slice_ and codim >= 2 and sum(c.published for c in claims) >= codim:
            claims = _not_the_slice(robot, f, claims, codim)
        kept = tuple(x for x, c in zip(f.fixed, claims) if c.published)
        # Claims the draws refuted, or dropped for the slice: no equation on that joint.
        refuted = {c.index for c in claims if c.landed and not c.published}
        defining = _widened(defining, kept, codim, refuted, weakest)
        names = tuple(robot.joints[j] for j in sorted(set(defining) | {x.index for x in kept}))
        f.certificate = Certificate(DRAWS if f.fixed else 0, claims, codim, robot.n - codim, names)
        if len(kept) != len(f.fixed) or (not kept and codim >= 2 and defining):
            # A set of codimension ≥ 2 depends on the joints of its normal space
            # (the gradient of σ, which grouping read, is no normal there).
            f.fixed = kept
            f.key = _key(robot, kept, defining, f.key)
            f.depends_on = list(names)
    merged = _merge(robot, families)
    return _claimed_members(robot, merged, rg, tol, backend)


def _not_the_slice(
    robot: Robot, f: Family, claims: tuple[Claim, ...], codim: int
) -> tuple[Claim, ...]:
    """The claims of a family whose slice is not singular, as many published as can be.

    As many fixed values as the codimension say the set *is* the slice
    ``q_F = c_F``; when the slice test found a draw of it regular, one of them is
    no equation, though the projections (moving the family's joints only, so few
    ways to land) came back to it: Alex's arm's ``LeftShoulderRoll = 2.196 and
    LeftWristRoll = 0`` (the slice's median σ ratio is 5e-4; the shoulder value
    moves with the other joints, 2.16-2.26 over the fragments).  The published
    claims whose members' values spread widest are dropped until ``codim − 1``
    remain: a true fixed value holds on every member to refinement precision.
    """

    def spread_of(c: Claim) -> float:
        Q = np.array([m.q[c.index] for m in f.members])
        return float(np.max(_distance(robot, c.index, Q, c.value)))

    published = sorted((c for c in claims if c.published), key=spread_of)
    drop = {c.index for c in published[codim - 1 :]}
    return tuple(
        Claim(c.index, c.joint, c.value, c.landed, c.held, False) if c.index in drop else c
        for c in claims
    )


def _on_equations(robot: Robot, g: Family, q: np.ndarray) -> bool:
    """Whether ``q`` satisfies every fixed value ``g`` publishes (within ``MEMBER_TOL``)."""
    return all(_distance(robot, x.index, q[x.index], x.value) < MEMBER_TOL for x in g.fixed)


def _claimed_members(
    robot: Robot, families: list[Family], rg: int, tol: float, backend: str | None
) -> list[Family]:
    """Members of a family publishing no fixed value (codimension ≥ 2) that satisfy the
    published equations of a family of the same codimension join that family.

    Grouping names a point of a codimension-2 set by the joints of its normal space;
    points of different sets (the Panda's ``q2 = 0`` and ``q5 = ±π/2`` sets) can share
    those joints and end in one "codimension-2 set depending on …" that is no set.  A
    member singular (it was refined onto Σ) with ``q_F = c_F`` lies in
    ``{q_F = c_F} ∩ Σ``, which is the family whose certified equations those are.  A
    family left with members keeps them, its dimension measured again on them; one
    left with none is gone.
    """
    hosts = [g for g in families if g.fixed and g.certificate is not None]
    changed = []
    for f in families:
        c = f.certificate
        if f.fixed or c is None or c.codimension < 2 or f in hosts:
            continue
        keep = []
        for m in f.members:
            g = next(
                (
                    g
                    for g in hosts
                    if g.certificate.codimension == c.codimension and _on_equations(robot, g, m.q)
                ),
                None,
            )
            if g is None:
                keep.append(m)
            else:
                g.members.append(m)
        if len(keep) < len(f.members):
            f.members = keep
            if keep:
                changed.append(f)
    out = [f for f in families if f.members]
    for f, (codim, defining, _) in zip(changed, _codimensions(robot, changed, rg, tol, backend)):
        c = f.certificate
        names = tuple(robot.joints[j] for j in defining) or c.defining
        f.certificate = Certificate(c.draws, c.claims, codim, robot.n - codim, names, c.merged)
        f.key = _key(robot, (), defining, f.key)
        f.depends_on = list(names)
    # Measured again on fewer members, a family's joints can now nest in another's.
    out = _nested(robot, out) if changed else out
    out.sort(key=lambda f: (-len(f.members), f.key.sort_text()))
    return out


def _key(robot: Robot, kept: tuple, defining: tuple[int, ...], old: FamilyKey) -> FamilyKey:
    """The key of a family left with the fixed values ``kept``."""
    if not kept:
        joints = defining or old.joints
        return FamilyKey("surface", tuple(sorted(joints)))
    if len(kept) == 1:
        x = kept[0]
        return FamilyKey("fixed", (x.index,), _key_value(robot, x.index, x.value))
    return FamilyKey(
        "fixed",
        tuple(x.index for x in kept),
        None,
        tuple(_key_value(robot, x.index, x.value) for x in kept),
    )


def _key_value(robot: Robot, j: int, v: float) -> float:
    if robot.prismatic[j]:
        return float(v)
    w = wrap(float(v))
    return float(np.pi) if abs(abs(w) - np.pi) < VALUE_TOL else w


def _same(robot: Robot, a: Family, b: Family) -> bool:
    ca, cb = a.certificate, b.certificate
    if ca is None or cb is None or ca.codimension != cb.codimension:
        return False
    if a.key.kind != b.key.kind or a.key.joints != b.key.joints:
        return False
    if a.key.kind == "surface":
        return ca.defining == cb.defining
    return all(
        _distance(robot, x.index, x.value, y.value) < VALUE_TOL for x, y in zip(a.fixed, b.fixed)
    )


def _inside(robot: Robot, a: Family, b: Family) -> bool:
    """Whether family ``a`` lies in family ``b`` that is a whole slice: b's fixed values
    (as many as its codimension) are among a's (``q4 = 0 and q2 = 0`` lies in ``q4 = 0``:
    q2 = 0 held there only because all of q4 = 0 is singular)."""
    cb = b.certificate
    if cb is None or not b.fixed or len(b.fixed) != cb.codimension:
        return False
    if len(a.fixed) <= len(b.fixed):
        return False
    mine = {x.index: x.value for x in a.fixed}
    for y in b.fixed:
        if y.index not in mine:
            return False
        if _distance(robot, y.index, mine[y.index], y.value) >= VALUE_TOL:
            return False
    return True


def _untested(f: Family) -> dict[int, float] | None:
    """The claims of a family that published none, that were dropped for lack of
    landings only (fewer than ``MIN_LANDED`` of the draws reached the set, and every
    one that did held the value): never refuted, ``{joint: value}``; None when
    there is none.  Claims some landing refuted are left out (dropped for good)."""
    c = f.certificate
    if c is None or not c.claims or f.fixed:
        return None
    out = {
        k.index: k.value
        for k in c.claims
        if not k.published and k.held == k.landed and k.landed < MIN_LANDED * c.draws
    }
    return out or None


def _same_claims(robot: Robot, claims: dict[int, float], g: Family) -> bool:
    """Whether ``g`` states the equations ``claims`` (published, or untested as well)."""
    theirs = {x.index: x.value for x in g.fixed} or (_untested(g) or {})
    if set(theirs) != set(claims):
        return False
    return all(_distance(robot, j, v, theirs[j]) < VALUE_TOL for j, v in claims.items())


def _merge(robot: Robot, families: list[Family]) -> list[Family]:
    out: list[Family] = []
    slices = [f for f in families if f.certificate is not None]
    # Untested fragments last, so that the family stating their equations is there.
    for f in sorted(families, key=lambda f: _untested(f) is not None):
        host = next((g for g in slices if g is not f and _inside(robot, f, g)), None)
        if host is not None and host in out:
            host.members.extend(f.members)
            continue
        target = None
        claims = _untested(f)
        if claims is not None:
            # A fragment whose claims were never refuted, only not reached: a piece of
            # the family stating those equations (same codimension), if there is one.
            codim = f.certificate.codimension if f.certificate is not None else -1
            target = next(
                (
                    g
                    for g in out
                    if g.certificate is not None
                    and g.certificate.codimension == codim
                    and _same_claims(robot, claims, g)
                ),
                None,
            )
        if target is None:
            target = next((g for g in out if _same(robot, g, f)), None)
        if target is None:
            out.append(f)
            continue
        target.members.extend(f.members)
        c, d = target.certificate, f.certificate
        assert c is not None and d is not None
        # Fragments show different joints dominating the same second condition.
        defining = tuple(n for n in robot.joints if n in set(c.defining) | set(d.defining))
        target.certificate = Certificate(
            c.draws, c.claims, c.codimension, c.dimension, defining, c.merged + d.merged
        )
        target.depends_on = list(defining)
    out = _nested(robot, out)
    for f in out:
        f.fixed = tuple(held(robot, x.index, x.value) for x in f.fixed)
    out.sort(key=lambda f: (-len(f.members), f.key.sort_text()))
    return out


def _nested(robot: Robot, families: list[Family]) -> list[Family]:
    """A family publishing no value whose defining joints are among another such
    family's (same codimension) is a piece of it seen where a normal component is
    small, as grouping merges nested surfaces; certify makes new surfaces (a claim
    dropped), so the rule runs again here.  Kinova's 1-hit "surface depending on
    j2s6s200_joint_2" (its claim refuted, so no equation on joint 2 alone) lies in
    the shoulder surface depending on joints 2 and 3."""
    out = list(families)
    merged = True
    while merged:
        merged = False
        loose = [f for f in out if not f.fixed and f.certificate is not None]
        for a in loose:
            ca = a.certificate
            host = next(
                (
                    b
                    for b in loose
                    if b is not a
                    and b.certificate.codimension == ca.codimension
                    and set(ca.defining) <= set(b.certificate.defining)
                    and (
                        set(ca.defining) < set(b.certificate.defining)
                        or len(b.members) > len(a.members)
                    )
                ),
                None,
            )
            if host is None:
                continue
            host.members.extend(a.members)
            c = host.certificate
            host.certificate = Certificate(
                c.draws, c.claims, c.codimension, c.dimension, c.defining, c.merged + ca.merged
            )
            out.remove(a)
            merged = True
            break
    return out
