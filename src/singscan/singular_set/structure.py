"""Structural or accidental: does a singular family, and its class, survive a small
change of the link lengths and offsets?

"Some singular sets are dictated by the joint-axis arrangement alone
(structural), while others arise only for special link-length combinations
(accidental)."  Test: perturb the translations of the moving joints' placements
and of the end-effector frame's placement by random vectors of size
``rel · L`` (L the length scale, the arm's reach; axis directions kept), a few
times; from the family's classified points, refine onto the perturbed model's
singular set and classify there.

* The **set** is structural when every perturbed model has it, with the same
  equation (a refined point within ``SET_MOVE`` of the original, whose family key
  holds the same joints).  Not found is not absent: when no projection from the
  family's points lands, the perturbed model's ``σ_{r_g}/σ_1`` is minimised near
  them (sampled over the box of half-width ``SET_MOVE`` around each point, then a
  bounded local minimisation from the best), and the set is *absent* from that
  model only when this floor is at least ``ABSENT_FACTOR`` times the rank
  tolerance.  The set is accidental when some model lacks it in that sense;
  ``unsure`` when it was not found but σ comes close to 0 (the floor is in the JSON).
* The verdict does not hang on last bits: refined points are put into the joint
  range by ``singscan._util.angles.into_range`` (a point of a set on a ±π limit that
  lands a few ulps past it, on either side, is kept), so machines whose BLAS or
  CPU differ in the last bit agree.
* The **class** is structural when it is the same in every perturbed model where
  the set exists; accidental otherwise ("the class changes from interior to
  boundary": the equal-link 2R folded onto its base is interior only because
  ℓ1 = ℓ2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from singscan._util.angles import wrap, wrap_joints
from singscan.classify.analysis import Settings
from singscan.classify.classification import classify_many
from singscan.measures.metrics import numerical_rank
from singscan.model.robot import Robot
from singscan.singular_set.families import Family, spread
from singscan.singular_set.grouping import family_key
from singscan.singular_set.refinement import (
    Refined,
    normal_magnitudes,
    project_along,
    ratio_and_sigma,
    refine,
)

#: Relative size of the placement perturbations (fraction of the length scale).
DEFAULT_REL = 1e-3
#: A perturbed set counts as the same set when a refined point moved less than this
#: (unit-free joint units) from where it started.
SET_MOVE = 0.05
#: Angle (rad) by which ``--tilt`` turns each joint's axis.
DEFAULT_TILT = 1e-3
#: A tilted fixed-joint set keeps its equation ``q_j = c'`` when the projections of
#: the family's points along ``q_j`` agree within this fraction of the tilt angle.
KEEP_SPREAD = 0.02
#: A perturbed model lacks a set when ``σ_{r_g}/σ_1`` stays above this many rank
#: tolerances within ``SET_MOVE`` of every one of the family's points.
ABSENT_FACTOR = 100.0
#: Points sampled per start when looking for that floor.
FLOOR_SAMPLES = 64


@dataclass(frozen=True)
class Structure:
    """How one family fares under perturbations of the link lengths and offsets.

    Attributes:
        trials: perturbed models tried.
        set_found: in how many of them the set exists with the same equation.
        classes: the class found in each model where the set exists.
        original: the family's class in the unperturbed model.
    """

    trials: int
    set_found: int
    classes: tuple[str, ...]
    original: str
    absent: int = 0
    floor: float | None = None

    @property
    def set_kind(self) -> str:
        """structural (found in every model) | accidental (absent from one: σ bounded
        away from 0 near the family) | unsure (not found, not shown absent)."""
        if self.set_found == self.trials:
            return "structural"
        return "accidental" if self.absent else "unsure"

    @property
    def class_kind(self) -> str:
        """structural | accidental | unknown (the set never survived)."""
        if not self.classes:
            return "unknown"
        return "structural" if all(c == self.original for c in self.classes) else "accidental"

    def words(self) -> str:
        """What changed, in a sentence."""
        text = f"set {self.set_kind} (found in {self.set_found}/{self.trials} perturbed models"
        if self.floor is not None:
            text += (
                f"; where not found, σ_min/σ_max ≥ {self.floor:.2g} within {SET_MOVE:g} "
                "of the family's points"
            )
        text += ")"
        changed = sorted({c for c in self.classes if c != self.original})
        if changed:
            text += (
                f"; the class changes from {self.original} to {' / '.join(changed)} when the "
                "link lengths and offsets move by a relative 1e-3"
            )
        elif self.classes:
            text += f"; class {self.original} in every one"
        return text

    def to_json(self) -> dict[str, object]:
        return {
            "set": self.set_kind,
            "class": self.class_kind,
            "trials": self.trials,
            "set_found": self.set_found,
            "classes": list(self.classes),
            "absent": self.absent,
            **({"sigma_floor": self.floor} if self.floor is not None else {}),
            "words": self.words(),
        }


def perturbed(robot: Robot, rng: np.random.Generator, rel: float = DEFAULT_REL) -> Robot:
    """A copy of ``robot`` with its placements' translations moved by ``rel · L``.

    Args:
        robot: the robot.
        rng: random generator.
        rel: size of each translation change, relative to the length scale L.

    Returns:
        A new robot (same joints, limits, task, length scale); axis directions kept.
    """
    model = pin.Model(robot.model)
    size = rel * robot.length_scale
    for j in robot.joint_ids:
        M = model.jointPlacements[j]
        d = rng.standard_normal(3)
        model.jointPlacements[j] = pin.SE3(M.rotation, M.translation + size * d / np.linalg.norm(d))
    F = model.frames[robot.frame_id]
    d = rng.standard_normal(3)
    F.placement = pin.SE3(
        F.placement.rotation, F.placement.translation + size * d / np.linalg.norm(d)
    )
    model.frames[robot.frame_id] = F
    return robot.with_model(model)


@dataclass(frozen=True)
class Tilt:
    """How one family fares when the joint axes are tilted (``--tilt``).

    Attributes:
        trials: tilted models tried.
        kept: models with the same kind of set (a fixed-joint family still
            ``q_j = c'``, with ``|c' − c|`` up to ``shift``; another family still
            found next to its points).
        moved: fixed-joint families only: models where a singular set is still
            next to every point but ``q_j`` differs from point to point (the
            equation now involves other joints).
        shift: the largest ``|c' − c|`` (rad or length unit) over the kept models.
        angle: the tilt angle (rad).
    """

    trials: int
    kept: int
    moved: int
    shift: float
    angle: float

    @property
    def removed(self) -> int:
        """Models where no singular set is next to the family's points."""
        return self.trials - self.kept - self.moved

    @property
    def set_kind(self) -> str:
        """structural (kept in every tilted model) | accidental."""
        return "structural" if self.kept == self.trials else "accidental"

    def words(self) -> str:
        """What tilting does, in a sentence."""
        text = f"tilting the axes by {self.angle:g} rad: "
        if self.set_kind == "structural":
            return (
                text
                + f"the set persists in {self.trials}/{self.trials} models"
                + (f" (its value moves by up to {self.shift:.2g})" if self.shift > 0 else "")
            )
        parts = []
        if self.removed:
            parts.append(f"removes it in {self.removed}/{self.trials}")
        if self.moved:
            parts.append(
                f"turns it into a surface through other joints in {self.moved}/{self.trials}"
            )
        return (
            text
            + " and ".join(parts)
            + (" (it exists because axes are exactly parallel or intersecting)")
        )

    def to_json(self) -> dict[str, object]:
        return {
            "set": self.set_kind,
            "trials": self.trials,
            "kept": self.kept,
            "moved": self.moved,
            "removed": self.removed,
            "shift": self.shift,
            "angle": self.angle,
            "words": self.words(),
        }


def tilted(robot: Robot, rng: np.random.Generator, angle: float = DEFAULT_TILT) -> Robot:
    """A copy of ``robot`` with every moving joint's frame turned by ``angle``.

    Each joint placement's rotation is composed with a rotation by ``angle`` about a
    random axis perpendicular to the joint's own axis, so the axis itself tilts by
    ``angle`` relative to its parent link (a joint mounted out of true); lengths and
    offsets are kept.

    Args:
        robot: the robot.
        rng: random generator.
        angle: tilt angle (rad).

    Returns:
        A new robot (same joints, limits, task, length scale).
    """
    model = pin.Model(robot.model)
    for j in robot.joint_ids:
        M = model.jointPlacements[j]
        axis = _joint_axis(model, j)
        w = np.cross(axis, rng.standard_normal(3))
        model.jointPlacements[j] = pin.SE3(
            M.rotation @ pin.exp3(angle * w / np.linalg.norm(w)), M.translation
        )
    return robot.with_model(model)


def _joint_axis(model: pin.Model, j: int) -> np.ndarray:
    """The joint's axis in its own frame: the angular part of its motion subspace
    (the linear part for a prismatic joint)."""
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    # Pinocchio hands a one-column Jacobian back as a vector (a one-joint model).
    J = np.asarray(pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL))
    column = J.reshape(6, model.nv)[:, model.joints[j].idx_v]
    axis = column[3:] if np.linalg.norm(column[3:]) > 0 else column[:3]
    return axis / np.linalg.norm(axis)


def axis_structure(
    robot: Robot,
    families: list[Family],
    rg: int,
    settings: Settings,
    trials: int = 3,
    angle: float = DEFAULT_TILT,
    seed: int = 0,
) -> list[Tilt]:
    """Which families exist only because joint axes are exactly parallel or intersecting.

    For a fixed-joint family ``q_j = c``, the family's points are projected along
    ``q_j`` alone onto each tilted model's singular set
    (:func:`singscan.singular_set.refinement.project_along`): no root means the tilt removed
    the set; roots that agree within ``KEEP_SPREAD · angle`` mean the set is still
    ``q_j = c'``; roots that differ mean it became a surface involving other joints
    (the equation relied on the axis arrangement).  Other families are refined
    onto each tilted model from their points (kept when a point stays within
    ``SET_MOVE``).

    Args:
        robot: the robot swept.
        families: the sweep's families.
        rg: generic rank; settings: tolerance settings.
        trials: tilted models (≥ 1).
        angle: tilt angle (rad).
        seed: seed of the tilts.

    Returns:
        One :class:`Tilt` per family, in order.
    """
    rng = np.random.default_rng(seed)
    models = [tilted(robot, rng, angle) for _ in range(trials)]
    out = []
    for f in families:
        Q = np.array([member.q for member in f.members])
        starts = Q[spread(Q, 6)]
        kept = moved = 0
        shift = 0.0
        for m in models:
            if f.key.single:
                j = f.key.joint
                c = project_along(m, starts, j, rg, settings.tol, settings.backend)[:, j]
                if not np.all(np.isfinite(c)):
                    continue
                d = c - f.key.fixed_value
                if not robot.prismatic[j]:
                    d = wrap(d)
                scale = robot.joint_scale[j]
                if float(np.ptp(d)) / scale <= KEEP_SPREAD * angle:
                    kept += 1
                    shift = max(shift, float(np.abs(d).max()))
                else:
                    moved += 1
                continue
            near = [refine(m, q0, rg, settings.tol) for q0 in starts]
            if all(q is not None and _moved(m, q, q0) <= SET_MOVE for q, q0 in zip(near, starts)):
                kept += 1
        out.append(Tilt(trials, kept, moved, shift, angle))
    return out


def _moved(robot: Robot, q: np.ndarray, q0: np.ndarray) -> float:
    """How far a refined point moved (unit-free; revolute turns wrapped, so a point
    that crossed ±π into the other end of a full-turn range moved little)."""
    return float(np.linalg.norm(wrap_joints(robot.prismatic, q - q0) / robot.joint_scale))


def _same_set(robot: Robot, family: Family, q: np.ndarray, rg: int, tol: float) -> bool:
    r = Refined(q=q, normal=normal_magnitudes(robot, q, rg, tol), sample=0, singular_sample=False)
    key, _, _ = family_key(robot, r, rg, tol)
    return key.kind == family.key.kind and key.joints == family.key.joints


def family_structure(
    robot: Robot,
    families: list[Family],
    rg: int,
    settings: Settings,
    trials: int = 3,
    rel: float = DEFAULT_REL,
    seed: int = 0,
) -> list[Structure]:
    """Structural or accidental, per family (set and class), from perturbed models.

    Args:
        robot: the robot swept.
        families: classified families (:func:`singscan.singular_set.families.classify_families`).
        rg: generic rank; settings: tolerance and probe settings.
        trials: perturbed models (≥ 1).
        rel: size of the perturbations, relative to the length scale.
        seed: seed of the perturbations.

    Returns:
        One :class:`Structure` per family, in order.
    """
    rng = np.random.default_rng(seed)
    models = [perturbed(robot, rng, rel) for _ in range(trials)]
    # The points found on each model, classified together at the end (a
    # verdict depends on its point alone: classify_many's rows never interact).
    found_on: list[list[tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]]]
    found_on = [[] for _ in models]
    tally = []
    for f in families:
        Q = np.array([member.q for member in f.members])
        starts = []
        for q0 in list(f.examples.values()) + [Q[i] for i in spread(Q, 4)]:
            q0 = np.asarray(q0, dtype=float)
            # A set on a ±π limit moves outside it on one side: start from both copies.
            flip = ~robot.prismatic & (np.abs(np.abs(q0) - np.pi) < 1e-6)
            starts += [q0, np.where(flip, -q0, q0)] if flip.any() else [q0]
        where, absent, floors = [], 0, []
        for k, m in enumerate(models):
            for q0 in starts:
                q = refine(m, q0, rg, settings.tol)
                if q is None or _moved(m, q, q0) > SET_MOVE:
                    continue
                if not _same_set(m, f, q, rg, settings.tol):
                    continue
                U, s, Vt = np.linalg.svd(m.jacobian(q))
                rank = int(numerical_rank(s, settings.tol))
                where.append((k, len(found_on[k])))
                found_on[k].append((q, U, Vt, rank, s))
                break
            else:
                floor = sigma_floor(m, np.array(starts), rg, settings.backend, seed)
                floors.append(floor)
                absent += floor >= ABSENT_FACTOR * settings.tol
        tally.append((f, where, absent, min(floors) if floors else None))
    kinds = [
        [c.kind for c in classify_many(m, points, rg, settings.probe)] if points else []
        for m, points in zip(models, found_on)
    ]
    return [
        Structure(
            trials,
            len(where),
            tuple(kinds[k][i] for k, i in where),
            f.classification,
            absent,
            floor,
        )  # fmt: skip
        for f, where, absent, floor in tally
    ]


def sigma_floor(
    robot: Robot, starts: np.ndarray, rg: int, backend: str | None = None, seed: int = 0
) -> float:
    """The smallest ``σ_{r_g}/max(σ_1, 1)`` found within ``SET_MOVE`` of some points.

    Around each start, ``FLOOR_SAMPLES`` points drawn uniformly in the box of
    half-width ``SET_MOVE`` (unit-free joint units, inside the limits) are evaluated
    in one batch; from the best, a bounded L-BFGS-B minimisation of the ratio in the
    same box.  A sampled floor, not a proof: a set thinner than the sampling that the
    local minimisation also misses would go unseen; a set removed by a perturbation
    of relative size ``rel`` leaves a floor of order ``rel``.

    Args:
        robot: the (perturbed) robot; starts: ``(k, n)`` points (rad / length unit).
        rg: generic rank; backend: evaluation backend.
        seed: seed of the samples.

    Returns:
        The smallest ratio seen (unit-free).
    """
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    scale = np.asarray(robot.joint_scale)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    best = np.inf
    for q0 in np.asarray(starts, dtype=float).reshape(-1, robot.n):
        a = np.maximum(q0 - SET_MOVE * scale, lo)
        b = np.minimum(q0 + SET_MOVE * scale, hi)
        Q = np.concatenate([q0[None], a + (b - a) * rng.random((FLOOR_SAMPLES, robot.n))])
        r, _ = ratio_and_sigma(robot, Q, rg, 1.0, backend)
        i = int(np.argmin(r))
        res = minimize(
            lambda x: float(ratio_and_sigma(robot, x[None, :], rg, 1.0, backend)[0][0]),
            Q[i],
            method="L-BFGS-B",
            bounds=list(zip(a, b)),
            options={"maxiter": 40},
        )
        best = min(best, float(r[i]), float(res.fun))
    return best
