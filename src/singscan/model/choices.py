"""The choices that make a :class:`~singscan.model.robot.Robot` of a Pinocchio model,
each validated on its own: the end-effector frame, the moving joints, their
limits, the task rows and the length scale.

:func:`singscan.model.builders.build_robot` makes them in that order; spec loading
(:mod:`singscan.model.loading`) uses the same functions on a spec's entries, so a
mistake reads the same whichever way the robot is made.  Every error is a
:class:`~singscan.exceptions.RobotSpecError` prefixed by ``where`` (the
robot's name), except a model with several limbs and no frame
(:class:`~singscan.exceptions.LimbChoiceError`, which lists them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

import singscan.model.limbs as limbs_mod
from singscan.exceptions import LimbChoiceError, RobotSpecError
from singscan.model.kinematics import ROW_NAMES, TASKS, is_continuous, is_prismatic
from singscan.model.rank import estimate_generic_rank
from singscan.model.robot import Robot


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


def _with_mimic_leaders(model: pin.Model, frame_id: int, ids: Sequence[int]) -> list[int]:
    """``ids`` and the leaders, off the frame's chain, of the mimic joints on it.

    A gripper's jaw tip can hang on a joint that follows the other jaw's joint: that
    leader moves the frame without supporting it. (A mimic joint has no velocity of its
    own: its ``idx_v`` is its leader's.)
    """
    chain = set(model.supports[model.frames[frame_id].parentJoint])
    by_v = {model.joints[j].idx_v: j for j in range(1, model.njoints) if _one_dof(model.joints[j])}
    mimics = [j for j in chain if j > 0 and "Mimic" in model.joints[j].shortname()]
    leaders = {by_v[model.joints[j].idx_v] for j in mimics if model.joints[j].idx_v in by_v}
    return sorted(set(ids) | (leaders - chain))


def select_joints(
    model: pin.Model,
    joints: Sequence[str] | None,
    frame_id: int,
    where: str,
    with_torso: bool = False,
) -> list[int]:
    """Pinocchio ids of the moving joints.

    Args:
        model: the Pinocchio model.
        joints: joint names, or None for the 1-DOF joints that move the frame
            (a floating base and multi-DOF joints never move) below the limb's
            branch point (:func:`singscan.model.limbs.own_joints`: the torso an arm
            shares with another limb is held).
        with_torso: with ``joints`` None, the whole chain from the root, torso too.
        frame_id: Pinocchio index of the end-effector frame.
        where: prefix of error messages (the robot's name).

    Returns:
        The joint ids, in the order of ``q``.

    Raises:
        RobotSpecError: an unknown, multi-DOF or repeated joint, or none at all.
    """
    if joints is None and not with_torso:
        ids = _with_mimic_leaders(model, frame_id, limbs_mod.own_joints(model, frame_id)[0])
    elif joints is None:
        parent = model.frames[frame_id].parentJoint
        ids = [j for j in model.supports[parent] if j > 0 and _one_dof(model.joints[j])]
        ids = _with_mimic_leaders(model, frame_id, ids)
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


def frame_and_joints(
    model: pin.Model, frame: Any, joints: Any, where: str, with_torso: bool = False
) -> tuple[str, int, list[int]]:
    """The end-effector frame and the moving joints, as given or by default.

    Args:
        model: the Pinocchio model.
        frame: a frame name, or None for the end effector of the model's only limb.
        joints: a list of joint names, or None for the 1-DOF joints that move the frame.
        where: prefix of error messages (the robot's name).
        with_torso: include the chain above the limb's branch point (see
            :func:`select_joints`).

    Returns:
        The frame's name and Pinocchio index, and the moving joints' ids in the order of ``q``.

    Raises:
        LimbChoiceError: no ``frame`` and the model has several limbs.
        RobotSpecError: a frame that is not a name or not in the model, joints
            that are not a list, or an unknown, multi-DOF or repeated joint.
    """
    if frame is not None and not isinstance(frame, str):
        raise RobotSpecError(f"{where}: frame must be a frame name, got {frame!r}")
    if joints is not None and (isinstance(joints, str) or not isinstance(joints, (list, tuple))):
        raise RobotSpecError(f"{where}: joints must be a list of joint names, got {joints!r}")
    frame_name = frame if frame is not None else default_frame(model, where)
    frame_id = frame_index(model, frame_name, where)
    return frame_name, frame_id, select_joints(model, joints, frame_id, where, with_torso)


def model_limits(model: pin.Model, ids: Sequence[int]) -> np.ndarray:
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
    # hypot, not the norm of squares: links of 1e-200 must not read as an arm of size 0.
    total = math.hypot(*frame.placement.translation)
    j = frame.parentJoint
    while j > first_joint:
        total += math.hypot(*model.jointPlacements[j].translation)
        j = model.parents[j]
    return total + prismatic_stroke


def pick_length_scale(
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


#: A given length scale may lie this many decades either side of the arm's reach: further
#: out the unit-free Jacobian's entries are so large or small against the fixed damping and
#: tolerances of the searches that their answers change with the scale (a planar 2R at
#: 1e4 x its reach calls ``θ₂ = ±π`` boundary; at 1e-5 the damped steps are singular).
SCALE_DECADES = 3.0
#: Arm sizes (reach, length units) the analysis computes in: outside, products of two
#: lengths underflow or overflow in double precision.
SIZE_RANGE = (1e-9, 1e12)


def check_scale_in_range(scale: float, reach: float, given: bool, where: str) -> None:
    """Refuse an arm or a length scale outside the range the analysis is accurate in.

    Args:
        scale: the length scale ``L`` in use (length units per radian).
        reach: the arm's reach (the default scale; 1 for an arm of zero size).
        given: whether the user gave ``scale`` (else it is the reach).
        where: the robot's name, prefixing error messages.

    Raises:
        RobotSpecError: the reach is outside :data:`SIZE_RANGE`, or ``scale`` is more than
            :data:`SCALE_DECADES` decades from the reach.
    """
    lo, hi = SIZE_RANGE
    if not lo <= reach <= hi:
        raise RobotSpecError(
            f"{where}: the arm's size (reach {reach:.3g} length units) is out of the range "
            f"singscan computes in ({lo:g} … {hi:g}): give the model's lengths in other units"
        )
    span = 10.0**SCALE_DECADES
    if given and not reach / span <= scale <= reach * span:
        raise RobotSpecError(
            f"{where}: length_scale {scale:g} is too far from the arm's size (reach "
            f"{reach:.3g}): it is out of the range {reach / span:.3g} … {reach * span:.3g} "
            f"the analysis is accurate in; use a length scale near the reach, or leave it out"
        )


def check_scale_keeps_rank(robot: Robot, at_reach: Robot, where: str) -> None:
    """Refuse a length scale so far from the arm's size that the rank depends on it.

    The scaled Jacobian weighs linear rows by ``1/L`` against angular rows
    (and prismatic columns by ``L``); when ``L`` is many orders of magnitude
    from the arm's reach, one kind falls below the rank tolerance and the
    generic rank changes with ``L`` (a UR5 at ``L = 1e7`` reads rank 3).
    """
    with np.errstate(all="ignore"):  # 1/L can be huge: an overflow is an answer here
        given, reach = estimate_generic_rank(robot), estimate_generic_rank(at_reach)
    if given != reach:
        raise RobotSpecError(
            f"{where}: length_scale {robot.length_scale:g} is too far from the arm's size "
            f"(reach {at_reach.length_scale:.3g}): the generic rank would be {given} instead "
            f"of {reach}; use a length scale near the reach, or leave it out"
        )


#: Joint axes whose directions differ by less than this (the norm of their cross
#: product, unit vectors) are parallel; a frame origin closer than this many length
#: scales to an axis lies on it.
PARALLEL_TOL = 1e-9
#: World axes and the rows of the in-plane task about each: (in-plane position rows,
#: the rotation row).
_PLANES = {0: (("y", "z"), "wx"), 1: (("x", "z"), "wy"), 2: (("x", "y"), "wz")}


def _world_columns(model: pin.Model, ids: Sequence[int], q: np.ndarray) -> list[np.ndarray]:
    """Each moving joint's world motion column ``(v, ω)`` at ``q`` (LOCAL_WORLD_ALIGNED)."""
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    # (A one-DOF model's Jacobian comes back as a vector: reshaped to 6 × nv.)
    return [
        np.asarray(
            pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        ).reshape(6, -1)[:, model.joints[j].idx_v]
        for j in ids
    ]


def common_axis(model: pin.Model, ids: Sequence[int], q: np.ndarray) -> np.ndarray | None:
    """The world direction every moving revolute axis is parallel to, when they all
    are (a planar mechanism), else ``None``.

    Revolute axes are the angular parts of the joints' motion columns; a prismatic
    joint must slide perpendicular to that direction.  Parallel at one configuration
    means parallel at all: rotations about parallel axes keep them parallel.  Needs
    two moving joints or more.

    Args:
        model: the Pinocchio model; ids: the moving joints; q: a configuration ``(nq,)``.

    Returns:
        The unit direction ``(3,)``, or ``None``.
    """
    if len(ids) < 2:
        return None
    cols = _world_columns(model, ids, q)
    axes = [c[3:] / np.linalg.norm(c[3:]) for c in cols if np.linalg.norm(c[3:]) > 0]
    if not axes:
        return None
    a = axes[0]
    if any(np.linalg.norm(np.cross(a, b)) > PARALLEL_TOL for b in axes[1:]):
        return None
    for c in cols:
        if np.linalg.norm(c[3:]) == 0 and abs(float(a @ c[:3])) > PARALLEL_TOL * np.linalg.norm(
            c[:3]
        ):
            return None
    return a


def planar_task(model: pin.Model, ids: Sequence[int], q: np.ndarray) -> tuple[str, ...] | None:
    """The in-plane task of a planar mechanism whose common axis is a world axis:
    the two in-plane position rows, and the rotation about the axis when three or
    more joints move (two joints have rank 2: the in-plane position alone, where
    the textbook 2R singularities are); ``None`` otherwise.

    Args:
        model: the Pinocchio model; ids: the moving joints; q: a configuration ``(nq,)``.

    Returns:
        Task rows, or ``None`` (not planar, or an axis no world axis is parallel to).
    """
    a = common_axis(model, ids, q)
    if a is None:
        return None
    k = int(np.argmax(np.abs(a)))
    if np.linalg.norm(np.delete(a, k)) > PARALLEL_TOL:
        return None
    position, rotation = _PLANES[k]
    return position + ((rotation,) if len(ids) >= 3 else ())


def robot_notes(robot: Robot) -> list[str]:
    """One-line notes about how a robot is analysed that a user may not expect.

    * a planar mechanism (every moving axis parallel) analysed in its plane;
    * an end-effector frame whose origin lies on the last moving joint's axis, in a
      task that does not see that joint (no rotation row about it): the frame to
      use instead, if the model has one off the axis, or an offset to give.

    Args:
        robot: the robot.

    Returns:
        The notes (possibly none), each one sentence.
    """
    model, notes = robot.model, []
    q = robot.to_pinocchio(robot.clip(np.zeros(robot.n)))
    axis = common_axis(model, robot.joint_ids, q)
    if (
        axis is not None
        and planar_task(model, robot.joint_ids, q) == robot.task
        and not _declared_planar(robot.source)
    ):
        notes.append(
            "every moving joint axis is parallel (to "
            f"{'xyz'[int(np.argmax(np.abs(axis)))]}): analysed in the plane, task "
            f"{' '.join(robot.task)} (--task full for the 6-D task)"
        )
    own, shared = limbs_mod.own_joints(model, robot.frame_id)
    if shared and list(own) == list(robot.joint_ids):
        notes.append(
            f"swept from the branch point: {', '.join(model.names[j] for j in shared)} "
            f"(shared with another limb) held; whole chain: "
            f"{', '.join(model.names[j] for j in shared + own)} (--with-torso)"
        )
    last = max(robot.joint_ids)
    if not is_prismatic(model.joints[last]):
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        c = data.oMi[last].translation
        a = data.oMi[last].rotation @ _local_axis(model, last, q)
        L = robot.length_scale

        def off_axis(p: np.ndarray) -> float:
            return float(np.linalg.norm(np.cross(p - c, a)))

        # Only a task that does not see the joint at all (no rotation row about it).
        column = robot.jacobian(robot.clip(np.zeros(robot.n)))[:, robot.joint_ids.index(last)]
        unseen = float(np.linalg.norm(column)) <= PARALLEL_TOL
        if unseen and off_axis(data.oMf[robot.frame_id].translation) <= PARALLEL_TOL * L:
            below = [
                f
                for f in range(model.nframes)
                if _supported_by(model, model.frames[f].parentJoint, last)
                and off_axis(data.oMf[f].translation) > 1e-6 * L
            ]
            name = model.names[last]
            far = max(below, key=lambda f: off_axis(data.oMf[f].translation)) if below else None
            hint = (
                f"use --frame {model.frames[far].name}"
                if far is not None
                else "give a frame offset from that axis: a fixed joint with a non-zero origin"
            )
            notes.append(
                f"end-effector frame {robot.frame!r} lies on the axis of {name!r}, the last "
                f"moving joint: its position does not see that joint ({hint})"
            )
    return notes


def _local_axis(model: pin.Model, j: int, q: np.ndarray) -> np.ndarray:
    """A revolute joint's axis in its own frame (the angular part of its LOCAL column)."""
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    J = np.asarray(pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL)).reshape(6, -1)
    w = J[3:, model.joints[j].idx_v]
    return np.asarray(w / np.linalg.norm(w))


def _supported_by(model: pin.Model, joint: int, ancestor: int) -> bool:
    """Whether ``ancestor`` is ``joint`` or on its path to the root."""
    while joint > 0:
        if joint == ancestor:
            return True
        joint = model.parents[joint]
    return False


def _declared_planar(source: str) -> bool:
    """Whether the robot comes from a ``type: planar`` spec (planar by declaration:
    nothing to point out)."""
    from pathlib import Path

    path = Path(source)
    if not source.endswith((".yaml", ".yml")):
        path = Path(__file__).parents[1] / "robots" / f"{source}.yaml"  # a shipped spec
        if not path.is_file():
            return False
    import yaml  # only for a spec: a model file or a robot by name needs none

    try:
        with open(path, encoding="utf-8") as fh:
            spec = yaml.safe_load(fh)
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(spec, dict) and spec.get("type") == "planar"
