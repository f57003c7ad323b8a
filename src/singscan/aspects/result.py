"""The result of an aspect count: frozen values and their JSON (``singscan.aspects/1``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

SCHEMA = "singscan.aspects/1"


def _q(q: np.ndarray) -> list[float]:
    return [float(v) for v in q]


@dataclass(frozen=True)
class Aspect:
    """One aspect (a component of certified joins among the samples).

    Attributes:
        index: 0-based, by decreasing sample count.
        samples: regular samples joined into it.
        volume_fraction: its share of the joint domain (samples / all samples).
        volume_stderr: the binomial standard error of that share.
        det_sign: sign of det J (+1 / -1) for a square Jacobian, else ``None``.
        label: the proven invariants (separator name → piece), equal on the whole aspect.
        representative: the configuration (rad / m) of its sample farthest from any
            singularity by certified radius.
        representative_radius: that radius (unit-free, rad).
        bounded_by: ``(other aspect, separator)`` for neighbouring sample pairs across it.
    """

    index: int
    samples: int
    volume_fraction: float
    volume_stderr: float
    det_sign: int | None
    label: dict[str, int]
    representative: np.ndarray
    representative_radius: float
    bounded_by: tuple[tuple[int, str, int], ...]

    def to_json(self) -> dict[str, Any]:
        """The aspect's JSON object."""
        return {
            "index": self.index,
            "samples": self.samples,
            "volume_fraction": self.volume_fraction,
            "volume_stderr": self.volume_stderr,
            "det_sign": self.det_sign,
            "label": dict(self.label),
            "representative": _q(self.representative),
            "representative_radius": self.representative_radius,
            "bounded_by": [
                {"aspect": a, "separator": s, "neighbour_pairs": c} for a, s, c in self.bounded_by
            ],
        }


@dataclass(frozen=True)
class Evidence:
    """What the count rests on.

    Attributes:
        samples: configurations drawn; regular: those of full rank.
        walks: certified-join walks tried; certified: those that succeeded.
        evaluations: Jacobian evaluations the walks took.
        components: components of the join graph among the regular samples.
        minor: components below the aspect share (not counted as aspects).
        unassigned: regular samples in minor components.
        history: ``(samples, components, lower bound)`` after each stage.
        lower_bound: distinct proven labels among the samples (a proven lower bound).
        separators: the names of the label columns.
    """

    samples: int
    regular: int
    walks: int
    certified: int
    evaluations: int
    components: int
    minor: int
    unassigned: int
    history: tuple[tuple[int, int, int], ...]
    lower_bound: int
    separators: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        """The evidence's JSON object."""
        return {
            "samples": self.samples,
            "regular_samples": self.regular,
            "walks": self.walks,
            "certified_joins": self.certified,
            "walk_evaluations": self.evaluations,
            "components": self.components,
            "minor_components": self.minor,
            "unassigned_samples": self.unassigned,
            "history": [
                {"samples": s, "components": c, "lower_bound": lb} for s, c, lb in self.history
            ],
            "lower_bound": self.lower_bound,
            "separators": list(self.separators),
        }


@dataclass(frozen=True)
class Witness:
    """Two IK solutions of one pose in one aspect and a certified path between them.

    Attributes:
        position: the pose's position (m); rotation: its rotation matrix.
        aspect: the aspect holding both.
        solutions: the two configurations (rad / m).
        path: waypoints (rad / m) from one to the other; each segment, taken the
            shorter way round on circle joints, was certified singularity-free.
    """

    position: np.ndarray
    rotation: np.ndarray
    aspect: int
    solutions: tuple[np.ndarray, np.ndarray]
    path: tuple[np.ndarray, ...]

    def to_json(self) -> dict[str, Any]:
        """The witness's JSON object."""
        return {
            "position": _q(self.position),
            "rotation": [_q(r) for r in self.rotation],
            "aspect": self.aspect,
            "solutions": [_q(s) for s in self.solutions],
            "path": [_q(p) for p in self.path],
        }


@dataclass(frozen=True)
class Branches:
    """IK solutions of sampled poses and the aspects they fall in.

    Attributes:
        poses: poses tried; starts: random starts per pose.
        solutions: ``(poses,)`` solutions found per pose.
        per_aspect: solutions found in each aspect (summed over poses).
        unassigned: solutions no certified walk joined to a counted aspect.
        max_in_one_aspect: the most solutions of one pose in one aspect.
        verdict: ``cuspidal``, ``not cuspidal`` or ``undecided``.
        certain: whether the verdict is proven (a witness) or only supported.
        witness: the witness of a cuspidal verdict.
        rests_on: one sentence on what the verdict rests on.
    """

    poses: int
    starts: int
    solutions: tuple[int, ...]
    per_aspect: tuple[int, ...]
    unassigned: int
    max_in_one_aspect: int
    verdict: str
    certain: bool
    witness: Witness | None
    rests_on: str

    def to_json(self) -> dict[str, Any]:
        """The JSON object of the IK branches and the verdict."""
        return {
            "poses": self.poses,
            "starts": self.starts,
            "solutions_per_pose": list(self.solutions),
            "solutions_per_aspect": list(self.per_aspect),
            "unassigned_solutions": self.unassigned,
            "max_solutions_in_one_aspect": self.max_in_one_aspect,
            "verdict": self.verdict,
            "certain": self.certain,
            "witness": self.witness.to_json() if self.witness is not None else None,
            "rests_on": self.rests_on,
        }


@dataclass(frozen=True)
class AspectsResult:
    """Aspects and cuspidality of one robot (one limb).

    Attributes:
        robot: ``Robot.summary()``.
        domain: ``circle`` / ``interval`` per joint.
        generic_rank: the rank of J at a generic configuration.
        square: whether J is square (det J defined).
        count: the number of aspects found.
        certain: whether the count is settled (see :mod:`singscan.aspects`).
        note: what holds for this robot's shape (redundant, non-square).
        aspects: the aspects.
        evidence: what the count rests on.
        branches: IK branches and the cuspidality verdict.
        located: the aspect of each configuration passed as ``points`` (-1: not joined).
        samples: ``(N, n)`` the samples (rad / m), for pictures; not in the JSON.
        sample_aspect: ``(N,)`` the aspect of each (-1: singular or in a fragment).
        settings: the settings used; elapsed: seconds.
    """

    robot: dict[str, Any]
    domain: tuple[str, ...]
    generic_rank: int
    square: bool
    count: int
    certain: bool
    note: str
    aspects: tuple[Aspect, ...]
    evidence: Evidence
    branches: Branches | None
    located: tuple[int, ...]
    settings: dict[str, Any]
    elapsed: float
    samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    sample_aspect: np.ndarray = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False
    )

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.aspects/1`` object."""
        return {
            "schema": SCHEMA,
            "robot": self.robot,
            "domain": list(self.domain),
            "generic_rank": self.generic_rank,
            "square": self.square,
            "count": self.count,
            "certain": self.certain,
            "note": self.note,
            "aspects": [a.to_json() for a in self.aspects],
            "evidence": self.evidence.to_json(),
            "ik": self.branches.to_json() if self.branches is not None else None,
            "located": list(self.located),
            "settings": dict(self.settings),
            "elapsed_s": self.elapsed,
        }
