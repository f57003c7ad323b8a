"""The settings of an aspect search (:func:`singscan.aspects.find_aspects`)."""

from __future__ import annotations

from dataclasses import dataclass

from singscan.exceptions import SingscanError
from singscan.measures.metrics import DEFAULT_TOL


@dataclass(frozen=True)
class AspectSettings:
    """Settings of :func:`find_aspects`.

    Attributes:
        samples: random configurations drawn (more: smaller aspects found, fewer
            unjoined fragments near the singular set, a tighter volume estimate).
        neighbours: candidate joins per sample (nearest of the same label).
        min_share: a component holding less than this share of the regular
            samples is a fragment, not counted as an aspect.
        poses: poses whose IK solutions are mapped to aspects (0: none).
        starts: random IK starts per pose.
        seed: the random seed.
        tol: the relative rank tolerance.
        backend: the kernels backend (``None``: ``$SINGSCAN_BACKEND`` or auto).
    """

    samples: int = 4000
    neighbours: int = 10
    min_share: float = 0.001
    poses: int = 8
    starts: int = 96
    seed: int = 0
    tol: float = DEFAULT_TOL
    backend: str | None = None

    def __post_init__(self) -> None:
        checks = (
            ("samples", self.samples >= 16),
            ("neighbours", self.neighbours >= 1),
            ("min_share", 0.0 <= self.min_share < 1.0),
            ("poses", self.poses >= 0),
            ("starts", self.starts >= 1),
            ("seed", self.seed >= 0),  # numpy's generators take no negative seed
            ("tol", 0.0 < self.tol < 1.0),
        )
        for name, good in checks:
            if not good:
                raise SingscanError(
                    f"{{{name}}} is out of range: {getattr(self, name)!r}", parameter=name
                )
