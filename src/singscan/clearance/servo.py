"""Singularity thresholds for MoveIt Servo, from the arm's own singular families.

What MoveIt Servo computes (:data:`SERVO_SOURCE`: ``moveit_servo`` 2.15.0,
``moveit_ros/moveit_servo/src/utils/common.cpp``, function
``velocityScalingFactorForSingularity``, read at moveit2 commit 8fcb5d2 of
2026-08-19; the same computation since the Servo refactoring of 2.9): the
Jacobian of the move group from
``RobotState::getJacobian(group)`` — the 6 × n geometric Jacobian of the
group's tip link at its origin, rows linear velocity (m/s) then angular
velocity (rad/s), in the model frame, **unscaled**: metres and radians mixed
as they come.  Its thin SVD (Eigen ``JacobiSVD``) gives ``σ_1 ≥ … ≥ σ_k``,
``k = min(6, n)``, and Servo's condition number is ``σ_1 / σ_dims`` with
``dims`` the size of the Cartesian command (6): ``σ_1 / σ_6``.  Servo scales
the commanded velocity by ``1 - (κ - lower) / (upper - lower)`` when
``lower < κ < hard_stop`` (upper = hard_stop when moving towards the
singularity, ``lower + (hard_stop - lower) · leaving_singularity_threshold_multiplier``
when moving away) and halts when ``κ ≥ hard_stop``.  Defaults: 17, 30 and 2
(:func:`servo_velocity_scale`).

An arm with fewer than 6 joints has only ``n`` singular values: Servo reads
``σ_6`` (and the 6th column of U) out of bounds, garbage in a release build,
and halts on nearly every Cartesian command (moveit2 #3411; the fix, moveit2
PR #3750, open, reads ``σ_n``).  For such arms this module computes the
κ = σ_1 / σ_n that Servo computes once that fix is in, and says so
(:attr:`ServoThresholds.warnings`).

That κ is the one computed here: Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame
Jacobian has the same rows up to a rotation of the base, which changes no
singular value.  The frame must be the group's tip link (``--frame``).  An
arm whose Jacobian never reaches rank ``k`` (a planar arm: rank 3) has
``κ = ∞`` everywhere: Servo halts on every Cartesian command whatever the
thresholds, and :func:`servo_thresholds` refuses it.

Method.  Random configurations within the limits are projected onto the
singular set of the full 6-D task (:func:`singscan.clearance.distance.project_to_singular`)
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

What the thresholds mean in degrees: along each sampled approach (both
directions of the normal from each singular point), the largest distance
from the set at which κ is still above the threshold is the distance at
which Servo starts slowing (``lower``) or halts (``hard_stop``) on that
approach; each family reports the median over its approaches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from singscan._util.median import median
from singscan.classify.analysis import Settings, generic_rank
from singscan.clearance.distance import family_label, normal_direction
from singscan.exceptions import OptionError
from singscan.model.robot import ROW_NAMES, Robot
from singscan.singular_set.projection import SingularSearch, run_steps

#: moveit_servo's defaults (lower_singularity_threshold, hard_stop_singularity_threshold).
SERVO_DEFAULTS = (17.0, 30.0)
#: Configurations projected onto the singular set.
DEFAULT_STARTS = 48
#: Uniform samples for the share of joint space slowed / stopped.
DEFAULT_SAMPLES = 20000
DEFAULT_QUANTILE = 0.05
#: leaving_singularity_threshold_multiplier: Servo's default, which singscan keeps.
SERVO_LEAVING_MULTIPLIER = 2.0
#: The computation reproduced, for messages and outputs.
SERVO_SOURCE = "moveit_servo 2.15.0, src/utils/common.cpp, velocityScalingFactorForSingularity"
#: Bounds that keep the work finite: a start costs a Newton projection (~5 ms),
#: a sample one Jacobian and SVD (~20 µs, in blocks of :data:`_BLOCK`).
MAX_STARTS = 100_000
MAX_SAMPLES = 10_000_000
MAX_SEED = 2**63 - 1
_BLOCK = 4096
#: Distances (rad) scanned along each approach for the thresholds in degrees.
_SCAN = np.radians(np.linspace(0.0, 45.0, 181))


def servo_dims(robot: Robot) -> int:
    """k = min(6, n): the singular value Servo's κ divides by (σ_6; σ_n with PR #3750)."""
    return min(6, robot.n)


def servo_condition_numbers(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """κ = σ_1/σ_k (k = min(6, n)) of the unscaled 6 × n frame Jacobian, as Servo computes it.

    For n ≥ 6 this is Servo's σ_1/σ_6; for n < 6 the σ_1/σ_n of a Servo with
    moveit2 PR #3750 (an unpatched Servo reads σ_6 out of bounds).

    Args:
        robot: the robot (``frame`` = the move group's tip link).
        Q: ``(N, n)`` configurations (rad / m).

    Returns:
        ``(N,)`` condition numbers (``inf`` where σ_k = 0), computed in blocks
        (memory bounded in N).
    """
    import pinocchio as pin

    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    k = servo_dims(robot)
    data = robot.model.createData()
    out = np.empty(Q.shape[0])
    for start in range(0, Q.shape[0], _BLOCK):
        block = Q[start : start + _BLOCK]
        J = np.empty((block.shape[0], 6, robot.n))
        for i, qp in enumerate(_pinocchio_block(robot, block)):
            J6 = pin.computeFrameJacobian(
                robot.model, data, qp, robot.frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            J[i] = J6[:, robot.idx_v]
        s = np.linalg.svd(J, compute_uv=False)
        low = s[:, k - 1]
        safe = np.where(low > 0, low, 1.0)
        out[start : start + block.shape[0]] = np.where(low > 0, s[:, 0] / safe, np.inf)
    return out


def _pinocchio_block(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """:meth:`Robot.to_pinocchio` of every row of ``Q``, the same numbers, a column at a
    time (a continuous joint's cos and sin from :mod:`math`, as there)."""
    full = np.repeat(robot.q_ref[None, :], Q.shape[0], axis=0)
    for k in range(robot.n):
        i = int(robot.idx_q[k])
        if robot.continuous[k]:
            full[:, i] = [math.cos(x) for x in Q[:, k].tolist()]
            full[:, i + 1] = [math.sin(x) for x in Q[:, k].tolist()]
        else:
            full[:, i] = Q[:, k]
    return full


def servo_velocity_scale(
    kappa: float,
    towards: bool,
    lower: float = SERVO_DEFAULTS[0],
    hard_stop: float = SERVO_DEFAULTS[1],
    leaving_multiplier: float = SERVO_LEAVING_MULTIPLIER,
) -> float:
    """The factor Servo multiplies a Cartesian command by at condition number κ.

    ``1`` for ``κ ≤ lower``; ``0`` (halt) for ``κ ≥ hard_stop``; between them
    ``1 - (κ - lower) / (upper - lower)`` with ``upper = hard_stop`` when the
    command moves towards the singularity and ``lower + (hard_stop - lower) ·
    leaving_multiplier`` when it moves away.

    Args:
        kappa: Servo's condition number (:func:`servo_condition_numbers`).
        towards: the command moves towards the singularity.
        lower, hard_stop, leaving_multiplier: Servo's three parameters.

    Returns:
        The velocity scale.
    """
    if kappa >= hard_stop:
        return 0.0
    if kappa <= lower:
        return 1.0
    upper = hard_stop if towards else lower + (hard_stop - lower) * leaving_multiplier
    return 1.0 - (kappa - lower) / (upper - lower)


def _ros_double(value: float) -> str:
    """A YAML double for a ROS 2 parameter file: fixed point with a decimal point.

    ROS 2 parameters are typed: ``30`` is an integer and a double parameter
    refuses it, and YAML 1.1 reads ``1e+03`` as a string.  κ thresholds are
    ≥ 1, so one decimal is finer than any threshold needs.
    """
    return f"{value:.1f}"


def _within_deg(kappa_along: np.ndarray, threshold: float) -> float:
    """The largest scanned distance (°) with κ ≥ threshold, over approaches: the median."""
    above = kappa_along >= threshold  # (approaches, distances)
    # Last index still above the threshold (0 when only the singular point itself is).
    last = np.where(above.any(axis=1), above.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1), 0)
    return float(math.degrees(float(median(_SCAN[last]))))


@dataclass(frozen=True)
class FamilySamples:
    """Servo κ at the stop and slow distances from one singular family."""

    family: str
    points: int
    stop: np.ndarray
    slow: np.ndarray
    #: κ along each approach (both normal directions of each point) at :data:`_SCAN`.
    along: np.ndarray
    #: one singular configuration of the family (rad / m)
    example: np.ndarray

    def reacts_within(self, threshold: float) -> float:
        """Median distance (°) from this family at which κ reaches ``threshold``."""
        return _within_deg(self.along, threshold)

    def to_json(self, lower: float, hard_stop: float) -> dict[str, Any]:
        def stats(k: np.ndarray) -> dict[str, float]:
            k = k[np.isfinite(k)]
            if not k.size:  # σ_k = 0 at every sample: κ is unbounded
                k = np.array([np.finfo(float).max])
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
            "slows_within_deg": self.reacts_within(lower),
            "stops_within_deg": self.reacts_within(hard_stop),
            "example_q": [float(v) for v in self.example],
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
    #: what the user must know about Servo on this arm (fewer than 6 joints)
    warnings: tuple[str, ...] = ()

    def shares(self, lower: float, hard_stop: float) -> tuple[float, float]:
        """Shares of joint space slowed (lower < κ < hard_stop) and stopped (κ ≥ hard_stop)."""
        k = self.joint_space
        return float(np.mean((k > lower) & (k < hard_stop))), float(np.mean(k >= hard_stop))

    @property
    def ordered(self) -> bool:
        """lower < hard_stop, as Servo needs."""
        return self.lower < self.hard_stop

    def degrees(self) -> list[str]:
        """Per family: how far from it Servo starts slowing and halts, in degrees."""
        top = math.degrees(float(_SCAN[-1]))

        def deg(value: float) -> str:
            return f">= {top:.0f} deg" if value >= top else f"{value:.1f} deg"

        return [
            f"{f.family}: slows from {deg(f.reacts_within(self.lower))}, "
            f"halts from {deg(f.reacts_within(self.hard_stop))} (median of "
            f"{2 * f.points} approaches)"
            for f in self.families
        ]

    def _header(self, command: str) -> list[str]:
        slowed, stopped = self.shares(self.lower, self.hard_stop)
        d_slowed, d_stopped = self.shares(*SERVO_DEFAULTS)
        pct = 100 * (1 - self.quantile)
        k = servo_dims(self.robot)
        lines = [
            f"# {command}" if command else "# singscan servo-thresholds",
            f"# reproduces {SERVO_SOURCE}:",
            f"# kappa = sigma_1/sigma_{k} of the unscaled 6x{self.robot.n} Jacobian of "
            f"{self.robot.frame} (m, rad)",
            f"# {pct:g}% of sampled approaches stop within {self.stop_deg:g} deg and slow "
            f"within {self.slow_deg:g} deg of a singularity",
            f"# these values slow {slowed:.1%} and stop {stopped:.1%} of joint space "
            f"(defaults 17/30: slow {d_slowed:.1%}, stop {d_stopped:.1%})",
            "# distance (joint space, Euclidean) from each singular family:",
            *(f"#   {line}" for line in self.degrees()),
        ]
        lines += [f"# WARNING: {w}" for w in self.warnings]
        if not self.ordered:
            lines.append("# WARNING: lower >= hard stop; choose a larger --slow-deg")
        return lines

    def to_yaml(self, command: str = "") -> str:
        """The snippet to paste into the servo parameters (the two thresholds)."""
        lines = self._header(command) + [
            f"lower_singularity_threshold: {_ros_double(self.lower)}",
            f"hard_stop_singularity_threshold: {_ros_double(self.hard_stop)}",
        ]
        return "\n".join(lines) + "\n"

    def to_moveit(self, command: str = "", node: str = "servo_node") -> str:
        """A ROS 2 parameter file fragment for the Servo node, Servo's own nesting.

        ``servo_node`` (the node of ``moveit_servo``'s launch files) →
        ``ros__parameters`` → ``moveit_servo`` (the namespace Servo's
        ``ParamListener`` reads) → the three singularity parameters.
        """
        lines = self._header(command) + [
            "# ROS 2 parameter file of the Servo node; in a Servo config file loaded with",
            '# ParameterBuilder("moveit_servo").yaml(...), paste the three lines alone.',
            f"{node}:",
            "  ros__parameters:",
            "    moveit_servo:",
            f"      lower_singularity_threshold: {_ros_double(self.lower)}",
            f"      hard_stop_singularity_threshold: {_ros_double(self.hard_stop)}",
            "      leaving_singularity_threshold_multiplier: "
            f"{_ros_double(SERVO_LEAVING_MULTIPLIER)}"
            "  # Servo's default",
        ]
        return "\n".join(lines) + "\n"

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.servo/1`` object (see ``singscan schema servo``)."""
        slowed, stopped = self.shares(self.lower, self.hard_stop)
        d_slowed, d_stopped = self.shares(*SERVO_DEFAULTS)
        return {
            "schema": "singscan.servo/1",
            "robot": self.robot.summary(),
            "reproduces": SERVO_SOURCE,
            "servo_condition_number": f"sigma_1/sigma_{servo_dims(self.robot)}",
            "leaving_singularity_threshold_multiplier": SERVO_LEAVING_MULTIPLIER,
            "warnings": list(self.warnings),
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
            "families": [f.to_json(self.lower, self.hard_stop) for f in self.families],
        }


def _check(
    stop_deg: float, slow_deg: float, quantile: float, starts: int, samples: int, seed: int
) -> None:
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
    for name, n, top in (("starts", starts, MAX_STARTS), ("samples", samples, MAX_SAMPLES)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= top:
            raise OptionError(
                f"{{{name}}} must be an integer from 1 to {top:,}, got {n!r}", parameter=name
            )
    if (
        isinstance(seed, bool)
        or not isinstance(seed, (int, np.integer))
        or not 0 <= seed <= MAX_SEED
    ):
        raise OptionError(
            f"{{seed}} must be an integer from 0 to 2**63 - 1, got {seed!r}", parameter="seed"
        )


def few_joints_warning(robot: Robot) -> str:
    """What Servo does on an arm with fewer than 6 joints (moveit2 PR #3750), and what to do."""
    n = robot.n
    return (
        f"{robot.name} has {n} moving joints: moveit_servo (through 2.15) reads sigma_6 and "
        f"column 6 of U of a thin SVD that has only {n}, out of bounds; in a release build "
        "that is garbage memory, so Servo computes a meaningless condition number and halts "
        "('Very close to a singularity, emergency stop') on nearly every Cartesian command, "
        f"whatever the thresholds. These thresholds are for kappa = sigma_1/sigma_{n}, what "
        "Servo computes with moveit2 PR #3750: build Servo with that fix (or a release that "
        "has it); until then, servo this arm in joint mode"
    )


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
        OptionError: bad arguments, a task other than the full 6 rows, a
            Jacobian that never reaches rank min(6, n) (Servo's κ is infinite
            everywhere), or no singular configuration found.
    """
    _check(stop_deg, slow_deg, quantile, starts, samples, seed)
    if tuple(robot.task) != ROW_NAMES:
        raise OptionError(f"servo thresholds need the full 6-D task, got {' '.join(robot.task)}")
    settings = settings or Settings()
    k = servo_dims(robot)
    rg = generic_rank(robot, settings.tol)
    if rg < k:
        raise OptionError(
            f"{robot.name}: its 6x{robot.n} Jacobian never has rank {k} (generic rank {rg}), "
            f"so Servo's condition number sigma_1/sigma_{k} is infinite at every "
            "configuration and Servo halts on every Cartesian command whatever the "
            "thresholds: no thresholds to suggest (servo it in joint mode, or give Servo a "
            "move group whose Jacobian has full rank)"
        )
    rng = np.random.default_rng(seed)
    stop, slow = math.radians(stop_deg), math.radians(slow_deg)
    found: dict[str, list[np.ndarray]] = {}
    # project_to_singular of every start, the searches run in step: each follows
    # the path it follows alone (singscan.singular_set.projection.run_steps).
    search = SingularSearch(robot, rg, settings.tol)
    steps = [search.project_steps(q / robot.joint_scale) for q in robot.sample(rng, starts)]
    for x in run_steps(search, steps):
        if x is not None:
            qs = x * robot.joint_scale
            found.setdefault(family_label(robot, qs, rg, settings.tol), []).append(qs)
    if not found:
        hint = (
            f" (a 6x{robot.n} Jacobian may never lose rank: then Servo's kappa stays "
            "finite everywhere and no threshold is needed)"
            if robot.n < 6
            else ""
        )
        raise OptionError(
            f"no singular configuration of {robot.name} found from {{starts}} = {starts}{hint}",
            parameter="starts",
        )
    families = []
    for label, points in sorted(found.items(), key=lambda kv: -len(kv[1])):
        Q_stop, Q_slow, Q_along = [], [], []
        for qs in points:
            n = normal_direction(robot, qs, rng, settings) * robot.joint_scale
            # Both sides of the set: Servo meets it from either.
            Q_stop += [qs + stop * n, qs - stop * n]
            Q_slow += [qs + slow * n, qs - slow * n]
            Q_along += [qs + d * sign * n for sign in (1.0, -1.0) for d in _SCAN]
        along = servo_condition_numbers(robot, np.array(Q_along)).reshape(-1, _SCAN.size)
        families.append(
            FamilySamples(
                label,
                len(points),
                servo_condition_numbers(robot, np.array(Q_stop)),
                servo_condition_numbers(robot, np.array(Q_slow)),
                along,
                points[0],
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
        joint_space=_joint_space(robot, rng, samples),
        warnings=(few_joints_warning(robot),) if robot.n < 6 else (),
    )


def _joint_space(robot: Robot, rng: np.random.Generator, samples: int) -> np.ndarray:
    """κ of ``samples`` uniform configurations, drawn block by block (memory bounded)."""
    parts = []
    for start in range(0, samples, _BLOCK):
        parts.append(
            servo_condition_numbers(robot, robot.sample(rng, min(_BLOCK, samples - start)))
        )
    return np.concatenate(parts)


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
