"""Complete analysis of one configuration: ``analyze(robot, q) -> Analysis``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import singscan.measures.metrics as metrics
from singscan._util.json_safe import finite
from singscan.classify.classification import Classification, classify_many
from singscan.classify.reach import ProbeSettings
from singscan.defaults import DEFAULT_EULER
from singscan.exceptions import OptionError
from singscan.measures.euler import DEFAULT_GIMBAL_TOL, EulerReport, check_convention, euler_report
from singscan.model.rank import generic_rank  # noqa: F401 (analysis API)
from singscan.model.robot import Robot


@dataclass(frozen=True)
class Settings:
    """Thresholds shared by ``check``, ``sweep`` and ``path``.

    tol: relative rank tolerance (σ_i > tol·max(σ_1, 1) counts).
    kappa: condition number above which pseudoinverse IK is ill-conditioned.
    euler: Euler convention for the representation check; gimbal_tol: |det T| threshold.
    backend: batched-evaluation backend (auto, numba, numpy, pinocchio); None:
    $SINGSCAN_BACKEND, else auto (see :mod:`singscan.kernels.backend`).
    """

    tol: float = metrics.DEFAULT_TOL
    kappa: float = metrics.DEFAULT_KAPPA
    euler: str = DEFAULT_EULER
    gimbal_tol: float = DEFAULT_GIMBAL_TOL
    dls_epsilon: float = metrics.DEFAULT_DLS_EPSILON
    dls_lambda_max: float = metrics.DEFAULT_DLS_LAMBDA_MAX
    probe: ProbeSettings = field(default_factory=ProbeSettings)
    backend: str | None = None

    def __post_init__(self) -> None:
        for name in ("tol", "kappa", "gimbal_tol", "dls_epsilon", "dls_lambda_max"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise OptionError(
                    f"{{{name}}} must be a positive number, got {value!r}", parameter=name
                )
        if self.gimbal_tol >= 1:
            # |det T| is |cos β| or |sin β|, at most 1: every pose would be gimbal-locked.
            raise OptionError(
                f"{{gimbal_tol}} must be below 1 (|det T| is at most 1), got {self.gimbal_tol}",
                parameter="gimbal_tol",
            )
        if self.tol >= 1:
            raise OptionError(
                f"{{tol}} must be below 1 (it is relative to σ_max), got {self.tol}",
                parameter="tol",
            )
        check_convention(self.euler)


@dataclass
class Analysis:
    """Everything singscan knows about one configuration (unit-free Jacobian)."""

    robot: Robot
    q: np.ndarray
    jacobian: np.ndarray
    singular_values: np.ndarray
    rank: int
    generic_rank: int
    sigma_min: float
    condition_number: float
    manipulability: float
    classification: Classification
    null_space: np.ndarray  # (n, k) columns: self-motion directions
    euler: EulerReport
    pinv_norm: float  # 1/σ_{r_g}
    pinv_truncated_norm: float  # ‖J⁺‖₂ = 1/σ_r
    ill_conditioned: bool
    damping: float
    damped_norm: float
    position: np.ndarray
    settings: Settings
    outside_limits: bool = False  # q is outside the joint limits

    @property
    def singular(self) -> bool:
        return self.rank < self.generic_rank

    @property
    def flags(self) -> list[str]:
        """Names of the conditions met: singular, ill-conditioned, gimbal-lock."""
        out = []
        if self.singular:
            out.append("singular")
        if self.ill_conditioned:
            out.append("ill-conditioned")
        if self.euler.gimbal_lock:
            out.append("gimbal-lock")
        return out

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.check/1`` object (see ``singscan schema check``)."""
        c = self.classification
        return {
            "schema": "singscan.check/1",
            "robot": self.robot.summary(),
            "q": self.q.tolist(),
            "position": self.position.tolist(),
            "rank": self.rank,
            "generic_rank": self.generic_rank,
            "singular_values": self.singular_values.tolist(),
            "sigma_min": self.sigma_min,
            "condition_number": finite(self.condition_number),
            "manipulability": self.manipulability,
            "classification": c.kind,
            "singular": self.singular,
            "reason": c.reason,
            "method": c.method,
            "null_space": self.null_space.T.tolist(),
            "lost_directions": c.lost_directions.tolist(),
            "hessian_eigenvalues": c.hessian_eigenvalues,
            "certain": c.certain,
            "uncertainty": c.uncertainty,
            "blocked_direction": None if (b := c.blocked_direction) is None else b.tolist(),
            "evidence": [t.to_json() for t in c.evidence],
            "euler": self.euler.to_json(),
            "pseudoinverse": {
                "norm": finite(self.pinv_norm),
                "truncated_norm": finite(self.pinv_truncated_norm),
                "ill_conditioned": self.ill_conditioned,
                "kappa": self.settings.kappa,
                "damping": self.damping,
                "damped_norm": finite(self.damped_norm),
            },
            "settings": {
                "tol": self.settings.tol,
                "kappa": self.settings.kappa,
                "euler": self.settings.euler,
                "gimbal_tol": self.settings.gimbal_tol,
            },
            "flags": self.flags,
            "outside_limits": self.outside_limits,
        }


def analyze(
    robot: Robot, q: Sequence[float] | np.ndarray, settings: Settings | None = None
) -> Analysis:
    """Analyse one configuration: rank, singular values, classification, IK and Euler checks.

    With the unit-free task Jacobian ``J(q) = U Σ Vᵀ`` (see :mod:`singscan.model.robot`),
    ``q`` is singular when its numerical rank (σ_i > tol·max(σ_1, 1)) is below the
    robot's generic rank r_g; ``sigma_min`` is σ_{r_g} and ``kappa`` σ_1/σ_{r_g}.

    Args:
        robot: the robot.
        q: one value per moving joint (rad for revolute, m for prismatic joints).
        settings: thresholds; default :class:`Settings`.

    Returns:
        The :class:`Analysis` of ``q``.

    Raises:
        ConfigurationError: ``q`` has the wrong length or non-finite values.
        RobotSpecError: the robot's generic rank is 0.
    """
    return analyze_many(robot, [q], settings)[0]


def analyze_many(
    robot: Robot,
    Q: Sequence[Sequence[float] | np.ndarray],
    settings: Settings | None = None,
    classified: bool = True,
) -> list[Analysis]:
    """:func:`analyze` for many configurations, their classifications solved together.

    Each result is exactly what :func:`analyze` gives for that configuration
    alone (:func:`singscan.classify.classification.classify_many` batches only the probes'
    searches, whose rows never interact).

    Args:
        robot: the robot.
        Q: configurations, one value per moving joint each (rad / m).
        settings: thresholds; default :class:`Settings`.
        classified: ``False`` skips the classification (the costly part): each
            analysis then has the placeholder kind ``unclassified``, for a
            caller that needs rank, σ, κ and the Euler check now and analyses
            the points it keeps again later.

    Returns:
        One :class:`Analysis` per configuration, in order.

    Raises:
        ConfigurationError: a configuration of the wrong length or with non-finite values.
        RobotSpecError: the robot's generic rank is 0.
    """
    settings = settings or Settings()
    qs = [robot.check_q(q) for q in Q]
    if not qs:
        return []
    rg = generic_rank(robot, settings.tol)
    parts = []
    for q in qs:
        J = robot.jacobian(q)
        U, s, Vt = np.linalg.svd(J)
        parts.append((q, J, U, s, Vt, int(metrics.numerical_rank(s, settings.tol))))
    if classified:
        classes = classify_many(
            robot, [(q, U, Vt, rank, s) for q, _, U, s, Vt, rank in parts], rg, settings.probe
        )
    else:
        none = Classification("unclassified", np.zeros((0, robot.m)), "none")
        classes = [none] * len(parts)
    return [
        _analysis(robot, q, J, s, Vt, rank, rg, cls, settings)
        for (q, J, _, s, Vt, rank), cls in zip(parts, classes)
    ]


def _analysis(
    robot: Robot,
    q: np.ndarray,
    J: np.ndarray,
    s: np.ndarray,
    Vt: np.ndarray,
    rank: int,
    rg: int,
    cls: Classification,
    settings: Settings,
) -> Analysis:
    smin = metrics.sigma_min(s, rg)
    kappa = metrics.condition_number(s, rg, settings.tol)
    lam = metrics.dls_damping(smin, settings.dls_epsilon, settings.dls_lambda_max)
    M = robot.placement(q)
    return Analysis(
        robot=robot,
        q=q,
        jacobian=J,
        singular_values=s,
        rank=rank,
        generic_rank=rg,
        sigma_min=smin,
        condition_number=kappa,
        manipulability=metrics.manipulability(s, rg),
        classification=cls,
        null_space=Vt[rank:].T,
        euler=euler_report(M.rotation, settings.euler, settings.gimbal_tol),
        pinv_norm=1.0 / smin if rank >= rg and smin > 0 else math.inf,
        pinv_truncated_norm=1.0 / s[rank - 1] if rank > 0 else math.inf,
        ill_conditioned=not kappa <= settings.kappa,
        damping=lam,
        damped_norm=metrics.damped_norm(s[:rg], lam),
        position=M.translation.copy(),
        settings=settings,
        outside_limits=bool(np.any(q < robot.limits[:, 0]) or np.any(q > robot.limits[:, 1])),
    )
