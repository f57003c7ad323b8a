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
  holds the same joints); accidental when a perturbation removes it.
* The **class** is structural when it is the same in every perturbed model where
  the set exists; accidental otherwise ("the class changes from interior to
  boundary": the equal-link 2R folded onto its base is interior only because
  ℓ1 = ℓ2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .analysis import Settings
from .classify import classify
from .families import Family, spread
from .grouping import family_key
from .metrics import numerical_rank
from .robot import Robot
from .singular_set import Refined, normal_magnitudes, refine

#: Relative size of the placement perturbations (fraction of the length scale).
DEFAULT_REL = 1e-3
#: A perturbed set counts as the same set when a refined point moved less than this
#: (unit-free joint units) from where it started.
SET_MOVE = 0.05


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

    @property
    def set_kind(self) -> str:
        """structural | accidental."""
        return "structural" if self.set_found == self.trials else "accidental"

    @property
    def class_kind(self) -> str:
        """structural | accidental | unknown (the set never survived)."""
        if not self.classes:
            return "unknown"
        return "structural" if all(c == self.original for c in self.classes) else "accidental"

    def words(self) -> str:
        """What changed, in a sentence."""
        text = f"set {self.set_kind} (found in {self.set_found}/{self.trials} perturbed models)"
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
    return Robot.from_recipe(
        model,
        robot.name,
        robot.source,
        robot.frame,
        robot.task,
        robot.joints,
        robot.limits,
        robot.length_scale,
        robot.q_ref,
    )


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
        families: classified families (:func:`singscan.families.classify_families`).
        rg: generic rank; settings: tolerance and probe settings.
        trials: perturbed models (≥ 1).
        rel: size of the perturbations, relative to the length scale.
        seed: seed of the perturbations.

    Returns:
        One :class:`Structure` per family, in order.
    """
    rng = np.random.default_rng(seed)
    models = [perturbed(robot, rng, rel) for _ in range(trials)]
    out = []
    for f in families:
        Q = np.array([member.q for member in f.members])
        starts = []
        for q0 in list(f.examples.values()) + [Q[i] for i in spread(Q, 4)]:
            q0 = np.asarray(q0, dtype=float)
            # A set on a ±π limit moves outside it on one side: start from both copies.
            flip = ~robot.prismatic & (np.abs(np.abs(q0) - np.pi) < 1e-6)
            starts += [q0, np.where(flip, -q0, q0)] if flip.any() else [q0]
        found, classes = 0, []
        for m in models:
            for q0 in starts:
                q = refine(m, q0, rg, settings.tol)
                if q is None or np.linalg.norm((q - q0) / m.joint_scale) > SET_MOVE:
                    continue
                if not _same_set(m, f, q, rg, settings.tol):
                    continue
                U, s, Vt = np.linalg.svd(m.jacobian(q))
                rank = int(numerical_rank(s, settings.tol))
                kind = classify(m, q, U, Vt, rank, rg, settings.probe).kind
                found += 1
                classes.append(kind)
                break
        out.append(Structure(trials, found, tuple(classes), f.classification))
    return out
