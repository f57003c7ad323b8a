"""The measures of a batch of configurations, as one value."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from singscan.measures.metrics import sigma_ratio


@dataclass
class Batch:
    """Measures of ``N`` configurations of one robot (unit-free task Jacobian ``J``).

    Attributes:
        sigma_max: ``(N,)`` σ_1, the largest singular value of ``J``.
        sigma_min: ``(N,)`` σ_{r_g}, the singular value of index the generic
            rank r_g (0 when r_g = 0).
        manipulability: ``(N,)`` Π_{i≤r_g} σ_i (1 when r_g = 0).
        rank: ``(N,)`` int64, the numerical rank: the count of σ_i > tol·max(σ_1, 1).
        rotation: ``(N, 3, 3)`` rotation of the end-effector frame in the world.
        position: ``(N, 3)`` position of the end-effector frame, metres.
    """

    sigma_max: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    rank: np.ndarray
    rotation: np.ndarray
    position: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """``(N,)`` σ_min / σ_max (0 where σ_max = 0): the unit-free distance to singularity."""
        return sigma_ratio(self.sigma_min, self.sigma_max)


def empty_batch(N: int) -> Batch:
    """A :class:`Batch` of ``N`` uninitialised rows, for kernels to fill in place."""
    return Batch(
        np.empty(N),
        np.empty(N),
        np.empty(N),
        np.empty(N, dtype=np.int64),
        np.empty((N, 3, 3)),
        np.empty((N, 3)),
    )
