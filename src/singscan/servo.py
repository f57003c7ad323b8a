"""Singularity thresholds for MoveIt Servo, from the arm's own singular families.

What MoveIt Servo computes (``moveit_servo``, ``velocityScalingFactorForSingularity``
in ``src/utils/common.cpp``): the Jacobian of the move group from
``RobotState::getJacobian(group)`` — the 6 × n geometric Jacobian of the
group's tip link at its origin, rows linear velocity (m/s) then angular
velocity (rad/s), in the model frame, **unscaled**: metres and radians mixed
as they come.  Its SVD (Eigen ``JacobiSVD``) gives ``σ_1 ≥ … ≥ σ_6`` and the
condition number ``κ = σ_1 / σ_6`` (the first over the sixth singular value,
the size of the Cartesian command).  Servo scales the commanded velocity by
``1 - (κ - lower) / (upper - lower)`` when ``lower < κ < hard_stop`` (upper =
hard_stop when moving towards the singularity, ``lower + (hard_stop - lower)
· leaving_singularity_threshold_multiplier`` when moving away) and halts
when ``κ ≥ hard_stop``.  Defaults: 17 and 30.

That κ is the one computed here: Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame
Jacobian has the same rows up to a rotation of the base, which changes no
singular value.  It needs at least 6 moving joints (Servo reads ``σ_6``).
The frame must be the group's tip link (``--frame``).

Method.  Random configurations within the limits are projected onto the
singular set of the full 6-D task (:func:`singscan.distance.project_to_singular`)
and labelled by family.  From each singular point ``q_s`` the configurations
``q_s ± d n̂`` (``n̂`` the unit normal of the set, joint coordinates in rad)
lie ``d`` away from the set; their Servo κ at ``d = stop`` and ``d = slow``
give the thresholds: ``hard_stop`` is the ``quantile`` (default 5 %) of κ
over all samples at ``stop``, ``lower`` the same at ``slow``, so that about
95 % of the sampled approaches are stopped within ``stop`` and slowed within
``slow`` of a singularity.  One threshold serves every family: where a family
is more benign than the quantile, Servo reacts farther away than asked.
The share of joint space each value would slow or stop is the share of
uniform samples within the limits with κ above it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import Settings
from .distance import family_label, normal_direction, project_to_singular
from .exceptions import OptionError
from .median import median
from .robot import ROW_NAMES, Robot

#: moveit_servo's defaults (lower_singularity_threshold, hard_stop_singularity_threshold).
SERVO_DEFAULTS = (17.0, 30.0)
#: Configurations projected onto the singular set.
DEFAULT_STARTS = 48
#: Uniform samples for the share of joint space slowed / stopped.
DEFAULT_SAMPLES = 20000
DEFAULT_QUANTILE = 0.05


def servo_condition_numbers(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """κ = σ_1/σ_6 of the unscaled 6 × n frame Jacobian, as MoveIt Servo computes it.

    Args:
        robot: the robot (``frame`` = the move group's tip link; n ≥ 6 moving joints).
        Q: ``(N, n)`` configurations (rad / m).

    Returns:
        ``(N,)`` condition numbers (``inf`` where σ_6 = 0).

    Raises:
        OptionError: fewer than 6 moving joints.
    """
    if robot.n < 6:
        raise OptionError(
            f"{robot.name} has {robot.n} moving joints; MoveIt Servo's condition number "
            "σ_1/σ_6 needs at least 6"
        )
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    import pinocchio as pin

    J = np.empty((Q.shape[0], 6, robot.n))
    data = robot.model.createData()
    for k, q in enumerate(Q):
        J6 = pin.computeFrameJacobian(
            robot.model, data, robot.to_pinocchio(q), robot.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        J[k] = J6[:, robot.idx_v]
    s = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s[:, 5] > 0, s[:, 0] / np.where(s[:, 5] > 0, s[:, 5], 1.0), np.inf)


@dataclass(frozen=True)
class FamilySamples:
    """Servo κ at the stop and slow distances from one singular family."""

    family: str
    points: int
    stop: np.ndarray
    slow: np.ndarray

    def to_json(self) -> dict[str, Any]:
        def stats(k: np.ndarray) -> dict[str, float]:
            return {
                "min": float(np.min(k)),
                "median": float(median(k)),
                "max": float(np.max(k)),
            }

        return {
            "family": self.family,
            "points": self.points,
            "stop": stats(self.stop),
            "slow": stats(self.slow),
        }


@dataclass(frozen=True)
class ServoThresholds:
    """Suggested ``lower_singularity_threshold`` / ``hard_stop_singularity_threshold``."""

    robot: Robot
    stop_deg: float
    slow_deg: float
    quantile: float
    lower: float
    hard_stop: float
    families: tuple[FamilySamples, ...]
    joint_space: np.ndarray  # κ of uniform samples within the limits

    def shares(self, lower: float, hard_stop: float) -> tuple[float, float]:
        """Shares of joint space slowed (lower < κ < hard_stop) and stopped (κ ≥ hard_stop)."""
        k = self.joint_space
        return float(np.mean((k > lower) & (k < hard_stop))), float(np.mean(k >= hard_stop))

    @property
    def ordered(self) -> bool:
        """lower < hard_stop, as Servo needs."""
        return self.lower < self.hard_stop

    def to_yaml(self, command: str = "") -> str:
        """The snippet to paste into the servo parameters."""
        slowed, stopped = self.shares(self.lower, self.hard_stop)
        d_slowed, d_stopped = self.shares(*SERVO_DEFAULTS)
        pct = 100 * (1 - self.quantile)
        lines = [
            f"# {command}" if command else "# singscan servo-thresholds",
            f"# kappa = sigma_1/sigma_6 of the unscaled 6x{self.robot.n} Jacobian of "
            f"{self.robot.frame} (m, rad), as moveit_servo computes it",
            f"# {pct:g}% of sampled approaches stop within {self.stop_deg:g} deg and slow "
            f"within {self.slow_deg:g} deg of a singularity",
            f"# these values slow {slowed:.1%} and stop {stopped:.1%} of joint space "
            f"(defaults 17/30: slow {d_slowed:.1%}, stop {d_stopped:.1%})",
        ]
        if not self.ordered:
            lines.append("# WARNING: lower >= hard stop; choose a larger --slow-deg")
        lines += [
            f"lower_singularity_threshold: {self.lower:.4g}",
            f"hard_stop_singularity_threshold: {self.hard_stop:.4g}",
        ]
        return "\n".join(lines) + "\n"

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.servo/1`` object (see ``singscan schema servo``)."""
        slowed, stopped = self.shares(self.lower, self.hard_stop)
        d_slowed, d_stopped = self.shares(*SERVO_DEFAULTS)
        return {
            "schema": "singscan.servo/1",
            "robot": self.robot.summary(),
            "stop_deg": self.stop_deg,
            "slow_deg": self.slow_deg,
            "quantile": self.quantile,
            "lower_singularity_threshold": self.lower,
            "hard_stop_singularity_threshold": self.hard_stop,
            "ordered": self.ordered,
            "slowed_fraction": slowed,
            "stopped_fraction": stopped,
            "defaults": {
                "lower_singularity_threshold": SERVO_DEFAULTS[0],
                "hard_stop_singularity_threshold": SERVO_DEFAULTS[1],
                "slowed_fraction": d_slowed,
                "stopped_fraction": d_stopped,
            },
            "joint_space_samples": int(self.joint_space.size),
            "families": [f.to_json() for f in self.families],
        }


def _check(stop_deg: float, slow_deg: float, quantile: float, starts: int, samples: int) -> None:
    for name, v in (("stop_deg", stop_deg), ("slow_deg", slow_deg)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v < 180):
            raise OptionError(
                f"{{{name}}} must be a number of degrees in (0, 180), got {v!r}", parameter=name
            )
    if slow_deg <= stop_deg:
        raise OptionError(
            f"{{slow_deg}} ({slow_deg:g}) must be larger than {{stop_deg}} ({stop_deg:g})",
            parameter="slow_deg",
        )
    if not (isinstance(quantile, (int, float)) and 0 <= quantile < 1):
        raise OptionError(f"{{quantile}} must be in [0, 1), got {quantile!r}", parameter="quantile")
    for name, n in (("starts", starts), ("samples", samples)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise OptionError(f"{{{name}}} must be a positive integer, got {n!r}", parameter=name)


def servo_thresholds(
    robot: Robot,
    stop_deg: float = 2.0,
    slow_deg: float = 10.0,
    quantile: float = DEFAULT_QUANTILE,
    starts: int = DEFAULT_STARTS,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    settings: Settings | None = None,
) -> ServoThresholds:
    """Servo thresholds that stop within ``stop_deg`` and slow within ``slow_deg``.

    Args:
        robot: the robot with the full 6-D task and the move group's tip frame.
        stop_deg: joint-space distance (°, Euclidean) at which Servo should halt.
        slow_deg: distance at which it should start slowing (> ``stop_deg``).
        quantile: share of sampled approaches allowed to react later than asked.
        starts: random configurations projected onto the singular set.
        samples: uniform samples measuring the share of joint space slowed / stopped.
        seed: random seed (same seed, same thresholds).
        settings: tolerances of the singular-set projection.

    Returns:
        The thresholds, the κ samples per family and over joint space.

    Raises:
        OptionError: bad arguments, a task other than the full 6 rows, fewer than
            6 moving joints, or no singular configuration found.
    """
    _check(stop_deg, slow_deg, quantile, starts, samples)
    if tuple(robot.task) != ROW_NAMES:
        raise OptionError(f"servo thresholds need the full 6-D task, got {' '.join(robot.task)}")
    servo_condition_numbers(robot, np.zeros((1, robot.n)))  # fail fast on n < 6
    settings = settings or Settings()
    rng = np.random.default_rng(seed)
    stop, slow = math.radians(stop_deg), math.radians(slow_deg)
    found: dict[str, list[np.ndarray]] = {}
    for q in robot.sample(rng, starts):
        qs = project_to_singular(robot, q, settings)
        if qs is not None:
            found.setdefault(family_label(robot, qs, 6, settings.tol), []).append(qs)
    if not found:
        raise OptionError(f"no singular configuration of {robot.name} found from {starts} starts")
    families = []
    for label, points in sorted(found.items(), key=lambda kv: -len(kv[1])):
        Q_stop, Q_slow = [], []
        for qs in points:
            n = normal_direction(robot, qs, rng, settings) * robot.joint_scale
            Q_stop += [qs + stop * n, qs - stop * n]
            Q_slow += [qs + slow * n, qs - slow * n]
        families.append(
            FamilySamples(
                label,
                len(points),
                servo_condition_numbers(robot, np.array(Q_stop)),
                servo_condition_numbers(robot, np.array(Q_slow)),
            )
        )
    all_stop = np.concatenate([f.stop for f in families])
    all_slow = np.concatenate([f.slow for f in families])
    return ServoThresholds(
        robot=robot,
        stop_deg=float(stop_deg),
        slow_deg=float(slow_deg),
        quantile=float(quantile),
        lower=float(np.quantile(all_slow, quantile)),
        hard_stop=float(np.quantile(all_stop, quantile)),
        families=tuple(families),
        joint_space=servo_condition_numbers(robot, robot.sample(rng, samples)),
    )


def plot_servo(res: ServoThresholds, path: str) -> None:
    """Histogram of Servo's κ over joint space and at the stop / slow distances."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.5), dpi=100)
    ax = fig.add_subplot()
    finite = res.joint_space[np.isfinite(res.joint_space)]
    top = max(float(np.max(finite)) if finite.size else 10.0, res.hard_stop * 2)
    bins = np.logspace(0, math.log10(top), 60)
    # Weights: each curve is the share of its samples per bin (bins are log-spaced).
    ax.hist(
        finite,
        bins=list(bins),
        weights=np.full(finite.size, 1 / max(finite.size, 1)),
        color="0.75",
        label="joint space (uniform)",
    )
    for values, colour, name in (
        (np.concatenate([f.slow for f in res.families]), "tab:orange", f"{res.slow_deg:g}°"),
        (np.concatenate([f.stop for f in res.families]), "tab:red", f"{res.stop_deg:g}°"),
    ):
        v = values[np.isfinite(values)]
        ax.hist(
            v,
            bins=list(bins),
            weights=np.full(v.size, 1 / max(v.size, 1)),
            histtype="step",
            lw=1.8,
            color=colour,
            label=f"{name} from a singular family",
        )
    ax.axvline(res.lower, color="tab:orange", ls="--", label=f"lower = {res.lower:.3g}")
    ax.axvline(res.hard_stop, color="tab:red", ls="--", label=f"hard stop = {res.hard_stop:.3g}")
    for value in SERVO_DEFAULTS:
        ax.axvline(value, color="0.3", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xlabel("MoveIt Servo condition number σ₁/σ₆ (unscaled Jacobian)")
    ax.set_ylabel("share of samples per bin")
    ax.set_title(f"{res.robot.name} · {res.robot.frame} (dotted: Servo defaults 17, 30)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
