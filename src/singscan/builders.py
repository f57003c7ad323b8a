"""Builders: Pinocchio models for chains described by numbers (planar nR arms,
DH tables), and :func:`build_robot`, which makes a :class:`~singscan.robot.Robot`
of any model by choosing its frame, moving joints, limits, task and length scale.

The model builders make a serial chain of 1-DOF joints acting about (revolute) or
along (prismatic) the local z axis, one body per joint, a ``link<k>`` frame on
each joint and an ``ee`` operational frame at the tip.  Lengths are in the
spec's length unit (metres for the built-in robots), angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from . import limbs as limbs_mod
from . import metrics
from .exceptions import LimbChoiceError, RobotSpecError
from .kinematics import ROW_NAMES, TASKS, is_continuous, is_prismatic
from .robot import Robot


def _add_chain(
    model: pin.Model,
    placements: list[pin.SE3],
    prismatic: list[bool],
    tip: pin.SE3,
    names: list[str],
) -> None:
    parent = 0
    # The analysis is kinematic: any inertia does, and a non-zero one keeps
    # Pinocchio's dynamics algorithms well defined for users who call them.
    inertia = pin.Inertia.Identity()  # fixed: the same spec always builds the same model
    for k, (M, pris) in enumerate(zip(placements, prismatic)):
        jm = pin.JointModelPZ() if pris else pin.JointModelRZ()
        parent = model.addJoint(parent, jm, M, names[k])
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{k + 1}", parent, pin.SE3.Identity(), pin.FrameType.BODY))
    model.addFrame(pin.Frame("ee", parent, tip, pin.FrameType.OP_FRAME))


def planar_model(links: Sequence[float]) -> pin.Model:
    """Planar nR chain in the xy plane.

    Joint k turns about z; link k, of length ``links[k]``, lies along the x
    axis of joint k, so at ``q = 0`` the arm is stretched along world x and
    the ``ee`` frame sits at ``(Σ links, 0, 0)``.

    Args:
        links: link lengths ℓ1 … ℓn (length units, typically m), at least one.

    Returns:
        A model with joints ``joint1`` … ``jointn`` (revolute, about z).
    """
    model = pin.Model()
    n = len(links)
    placements = [pin.SE3.Identity()] + [
        pin.SE3(np.eye(3), np.array([links[k], 0.0, 0.0])) for k in range(n - 1)
    ]
    tip = pin.SE3(np.eye(3), np.array([links[-1], 0.0, 0.0]))
    _add_chain(model, placements, [False] * n, tip, [f"joint{k + 1}" for k in range(n)])
    return model


def _dh_transform(a: float, alpha: float, d: float, theta: float) -> pin.SE3:
    """Standard (distal) DH: ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    R = np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])
    return pin.SE3(R, np.array([a * ct, a * st, d]))


def dh_model(rows: Sequence[Mapping[str, Any]]) -> pin.Model:
    """Serial chain from standard (distal) DH rows.

    Row k gives ``a`` (length), ``alpha`` (rad), ``d`` (length), ``theta``
    (rad), optionally ``joint`` (``revolute``, the default, or ``prismatic``)
    and ``name``.  Joint k acts about (revolute) or along (prismatic) the z
    axis of frame k-1; ``theta`` (revolute) and ``d`` (prismatic) are offsets
    added to the joint value.  The transform of row k is placed *after* joint
    k, which is exact because ``Rz(theta)`` and ``Tz(d)`` commute with the
    joint motion.

    Args:
        rows: the DH rows, base to tip, with numeric ``a alpha d theta``.

    Returns:
        A model with one joint per row (named ``name`` or ``joint<k>``).

    Raises:
        KeyError: a row lacks one of ``a alpha d theta`` (spec loading fills
            and validates them before calling).
    """
    model = pin.Model()
    transforms = [_dh_transform(r["a"], r["alpha"], r["d"], r["theta"]) for r in rows]
    placements = [pin.SE3.Identity()] + transforms[:-1]
    prismatic = [r.get("joint", "revolute") == "prismatic" for r in rows]
    _add_chain(
        model,
        placements,
        prismatic,
        transforms[-1],
        [str(r.get("name", f"joint{k + 1}")) for k, r in enumerate(rows)],
    )
    return model


# ---------------------------------------------------------------------------
# build_robot: a model plus the choices of frame, joints, limits, task, scale
# ---------------------------------------------------------------------------
def finite_number(value: Any, what: str) -> float:
    """``value`` as a float of sensible size (|x| ≤ 1e12).

    Raises:
        RobotSpecError: a boolean, a non-number, or a non-finite or absurd value.
    """
    if isinstance(value, bool):
        raise RobotSpecError(f"{what} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise RobotSpecError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(out) or abs(out) > 1e12:
        raise RobotSpecError(f"{what} must be a finite number of sensible size, got {value!r}")
    return out


def resolve_task(task: Any, where: str) -> tuple[str, ...]:
    """Task rows, in ``x y z wx wy wz`` order, for a task name, a comma-separated
    string or a list of row names.

    Raises:
        RobotSpecError: an unknown name, an empty list or repeated rows.
    """
    if isinstance(task, str):
        if task in TASKS:
            return TASKS[task]
        task = [t.strip() for t in task.split(",") if t.strip()]
        if len(task) == 1 and task[0] not in ROW_NAMES:
            raise RobotSpecError(
                f"{where}: unknown task {task[0]!r} (one of {', '.join(TASKS)}, or a list of rows)"
            )
    if not isinstance(task, (list, tuple)) or not task:
        raise RobotSpecError(f"{where}: task must be one of {', '.join(TASKS)} or a list of rows")
    rows = [str(t) for t in task]
    bad = [r for r in rows if r not in ROW_NAMES]
    if bad or len(set(rows)) != len(rows):
        raise RobotSpecError(
            f"{where}: task rows must be distinct names among {', '.join(ROW_NAMES)}, got {rows}"
        )
    return tuple(r for r in ROW_NAMES if r in rows)


def _one_dof(jmodel: Any) -> bool:
    return bool(jmodel.nv == 1)


def select_joints(
    model: pin.Model, joints: Sequence[str] | None, frame_id: int, where: str
) -> list[int]:
    """Pinocchio ids of the moving joints.

    Args:
        model: the Pinocchio model.
        joints: joint names, or None for the 1-DOF joints that move the frame
            (a floating base and multi-DOF joints never move).
        frame_id: Pinocchio index of the end-effector frame.
        where: prefix of error messages (the robot's name).

    Returns:
        The joint ids, in the order of ``q``.

    Raises:
        RobotSpecError: an unknown, multi-DOF or repeated joint, or none at all.
    """
    if joints is None:
        parent = model.frames[frame_id].parentJoint
        ids = [j for j in model.supports[parent] if j > 0 and _one_dof(model.joints[j])]
    else:
        ids = []
        for jname in joints:
            if not model.existJointName(str(jname)):
                raise RobotSpecError(f"{where}: unknown joint {jname!r}")
            j = model.getJointId(str(jname))
            if not _one_dof(model.joints[j]):
                raise RobotSpecError(
                    f"{where}: joint {jname!r} has {model.joints[j].nv} "
                    "degrees of freedom; only 1-DOF joints can move"
                )
            if j in ids:
                raise RobotSpecError(f"{where}: joint {jname!r} listed twice")
            ids.append(j)
    if not ids:
        raise RobotSpecError(f"{where}: no 1-DOF joint moves frame {model.frames[frame_id].name!r}")
    return ids


def _model_limits(model: pin.Model, ids: Sequence[int]) -> np.ndarray:
    """The model's limits of the joints ``ids``, or [-π, π] (revolute) and
    [-1, 1] (prismatic) where the model gives none usable (continuous joints,
    infinite, empty or absurd ranges)."""
    lim = np.zeros((len(ids), 2))
    for k, j in enumerate(ids):
        jmod = model.joints[j]
        lo = model.lowerPositionLimit[jmod.idx_q]
        hi = model.upperPositionLimit[jmod.idx_q]
        if (
            is_continuous(jmod)
            or not (np.isfinite(lo) and np.isfinite(hi))
            or hi <= lo
            or max(abs(lo), abs(hi)) > 1e6
        ):
            lo, hi = (-1.0, 1.0) if is_prismatic(jmod) else (-math.pi, math.pi)
        lim[k] = (lo, hi)
    return lim


def check_limits(limits: Any, count: int, where: str) -> np.ndarray:
    """``limits`` as a ``(count, 2)`` array of finite ``lower < upper`` pairs.

    Raises:
        RobotSpecError: non-numbers, a wrong shape, or an empty or infinite range.
    """
    try:
        given = np.asarray(limits, dtype=float)
    except (TypeError, ValueError):
        raise RobotSpecError(f"{where}: limits must be [[lower, upper], ...] numbers") from None
    if given.shape != (count, 2):
        raise RobotSpecError(
            f"{where}: limits needs {count} [lower, upper] pairs, got shape {list(given.shape)}"
        )
    if not np.all(np.isfinite(given)) or np.any(given[:, 1] <= given[:, 0]):
        raise RobotSpecError(f"{where}: each limit must be finite with lower < upper")
    return given


def _reach(model: pin.Model, first_joint: int, frame_id: int, prismatic_stroke: float) -> float:
    """Upper bound of the distance the frame can reach from the first moving joint."""
    frame = model.frames[frame_id]
    total = float(np.linalg.norm(frame.placement.translation))
    j = frame.parentJoint
    while j > first_joint:
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
        j = model.parents[j]
    return total + prismatic_stroke


def _length_scale(
    model: pin.Model,
    ids: Sequence[int],
    frame_id: int,
    limits: np.ndarray,
    prismatic: np.ndarray,
    given: Any,
    where: str,
) -> float:
    """The given length scale (validated), or the arm's reach (1 if zero)."""
    if given is None:
        stroke = float(sum(np.max(np.abs(limits[k])) for k in range(len(ids)) if prismatic[k]))
        return _reach(model, min(ids), frame_id, stroke) or 1.0
    value = finite_number(given, f"{where}: length_scale")
    if value <= 0:
        raise RobotSpecError(f"{where}: length_scale must be positive, got {value}")
    return value


def default_frame(model: pin.Model, where: str) -> str:
    """The end effector of the model's only limb.

    Args:
        model: the Pinocchio model.
        where: the robot's name, prefixing error messages.

    Returns:
        The frame name.

    Raises:
        LimbChoiceError: the model has several limbs (the error lists them).
        RobotSpecError: nothing moves, or no branch has an end effector.
    """
    found = limbs_mod.limbs(model)
    if len(found) == 1:
        return found[0].frame
    if found:
        raise LimbChoiceError(where, found)
    if not limbs_mod.moving_joints(model):
        raise RobotSpecError(f"{where}: the model has no 1-DOF joint, nothing moves to analyse")
    raise RobotSpecError(
        f"{where}: no end-effector frame found (every branch ends in sensors): give a frame"
    )


def frame_index(model: pin.Model, frame: str, where: str) -> int:
    """Index of the frame named ``frame`` (a body frame when a joint frame shares its name).

    Raises:
        RobotSpecError: the model has no such frame.
    """
    try:
        return limbs_mod.frame_index(model, frame)
    except KeyError:
        raise RobotSpecError(f"{where}: unknown frame {frame!r}") from None


def build_robot(
    model: pin.Model,
    *,
    name: str,
    source: str = "builtin",
    frame: str | None = None,
    task: Any = None,
    joints: Sequence[str] | None = None,
    limits: Sequence[Sequence[float]] | np.ndarray | None = None,
    length_scale: float | None = None,
    default_task: str = "full",
    q_ref: Sequence[float] | np.ndarray | None = None,
) -> Robot:
    """Wrap a Pinocchio model: choose frame, moving joints, limits, task and scale.

    Args:
        model: the Pinocchio model (kept, not copied: do not modify it afterwards).
        name: display name, also used to prefix error messages.
        source: what the robot came from, reported in JSON.
        frame: end-effector frame name; default the end effector of the
            model's only limb (:func:`singscan.limbs.limbs`).
        task: a task name (``full``, ``position``, ``orientation``,
            ``planar``) or task rows among ``x y z wx wy wz``; default
            ``default_task``, or ``position`` for a point contact when that is
            ``full`` (:func:`singscan.limbs.default_task`).
        joints: names of the moving joints, in the order of ``q``; default
            the 1-DOF joints that move the frame (a floating base and
            multi-DOF joints never move).
        limits: ``[[lower, upper], ...]`` per moving joint (rad or m);
            default the model's limits, or [-π, π] for unbounded revolute
            joints and [-1, 1] for unbounded prismatic ones.
        length_scale: length units per radian that make the Jacobian
            unit-free; default the arm's reach (sum of the offsets from the
            first moving joint to the frame, plus the prismatic strokes).
        default_task: the task when ``task`` is None.
        q_ref: Pinocchio configuration ``(nq,)`` of the joints that do not
            move; default ``pinocchio.neutral(model)``.

    Returns:
        The :class:`Robot`.

    Raises:
        LimbChoiceError: no ``frame`` and the model has several limbs.
        RobotSpecError: an unknown frame or joint, a multi-DOF or repeated
            joint, bad limits, task or length scale, or kinematics that cannot
            be evaluated (a model can parse and yet give non-finite Jacobians).
    """
    where = name
    if frame is not None and not isinstance(frame, str):
        raise RobotSpecError(f"{where}: frame must be a frame name, got {frame!r}")
    if joints is not None and (isinstance(joints, str) or not isinstance(joints, (list, tuple))):
        raise RobotSpecError(f"{where}: joints must be a list of joint names, got {joints!r}")
    frame_name = frame if frame is not None else default_frame(model, where)
    frame_id = frame_index(model, frame_name, where)
    ids = select_joints(model, joints, frame_id, where)
    prismatic = np.array([is_prismatic(model.joints[j]) for j in ids])
    lim = _model_limits(model, ids) if limits is None else check_limits(limits, len(ids), where)
    if task is None and default_task == "full":
        default_task = limbs_mod.default_task(frame_name, len(ids))
    rows = resolve_task(task if task is not None else default_task, where)
    scale = _length_scale(model, ids, frame_id, lim, prismatic, length_scale, where)
    if q_ref is None:
        q_ref = pin.neutral(model)
    elif np.shape(q_ref) != (model.nq,):
        raise RobotSpecError(f"{where}: q_ref needs {model.nq} values, got {np.shape(q_ref)}")
    robot = Robot.from_recipe(
        model,
        name,
        source,
        frame_name,
        rows,
        [model.names[j] for j in ids],
        lim,
        scale,
        q_ref,
    )
    # A model can parse yet not evaluate (a zero joint axis, absurd sizes): say so now.
    try:
        J = robot.jacobian(robot.clip(np.zeros(robot.n)))
    except Exception as exc:
        raise RobotSpecError(
            f"{where}: the kinematics cannot be evaluated ({type(exc).__name__}: {exc})"
        ) from None
    if not np.all(np.isfinite(J)):
        raise RobotSpecError(f"{where}: the kinematics give non-finite Jacobians")
    if length_scale is not None:
        reach = _length_scale(model, ids, frame_id, lim, prismatic, None, where)
        at_reach = Robot.from_recipe(
            model, name, source, frame_name, rows, robot.joints, lim, reach, robot.q_ref
        )
        _check_scale_keeps_rank(robot, at_reach, where)
    return robot


def _generic_rank(robot: Robot) -> int:
    rng = np.random.default_rng(0)
    return metrics.generic_rank(robot.jacobian, lambda k: robot.sample(rng, k))


def _check_scale_keeps_rank(robot: Robot, at_reach: Robot, where: str) -> None:
    """Refuse a length scale so far from the arm's size that the rank depends on it.

    The scaled Jacobian weighs linear rows by ``1/L`` against angular rows
    (and prismatic columns by ``L``); when ``L`` is many orders of magnitude
    from the arm's reach, one kind falls below the rank tolerance and the
    generic rank changes with ``L`` (a UR5 at ``L = 1e7`` reads rank 3).
    """
    with np.errstate(all="ignore"):  # 1/L can be huge: an overflow is an answer here
        given, reach = _generic_rank(robot), _generic_rank(at_reach)
    if given != reach:
        raise RobotSpecError(
            f"{where}: length_scale {robot.length_scale:g} is too far from the arm's size "
            f"(reach {at_reach.length_scale:.3g}): the generic rank would be {given} instead "
            f"of {reach}; use a length scale near the reach, or leave it out"
        )
