"""Builders: Pinocchio models for chains described by numbers (planar nR arms,
DH tables), and :func:`build_robot`, which makes a :class:`~singscan.model.robot.Robot`
of any model by choosing its frame, moving joints, limits, task and length scale
(each choice validated in :mod:`singscan.model.choices`).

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

import singscan.model.limbs as limbs_mod
from singscan.exceptions import RobotSpecError
from singscan.model.choices import (
    check_limits,
    check_scale_in_range,
    check_scale_keeps_rank,
    frame_and_joints,
    model_limits,
    pick_length_scale,
    planar_task,
    resolve_task,
)
from singscan.model.kinematics import is_prismatic
from singscan.model.robot import Robot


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
    with_torso: bool = False,
) -> Robot:
    """Wrap a Pinocchio model: choose frame, moving joints, limits, task and scale.

    Args:
        model: the Pinocchio model (kept, not copied: do not modify it afterwards).
        name: display name, also used to prefix error messages.
        source: what the robot came from, reported in JSON.
        frame: end-effector frame name; default the end effector of the
            model's only limb (:func:`singscan.model.limbs.limbs`).
        task: a task name (``full``, ``position``, ``orientation``,
            ``planar``) or task rows among ``x y z wx wy wz``; default
            ``default_task``, or ``position`` for a point contact when that is
            ``full`` (:func:`singscan.model.limbs.default_task`).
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
        with_torso: by default an arm that shares a chain (a torso) with another
            limb moves only its joints below the branch point, the torso held;
            True moves the whole chain (:func:`singscan.model.limbs.own_joints`).

    Returns:
        The :class:`Robot`.

    Raises:
        LimbChoiceError: no ``frame`` and the model has several limbs.
        RobotSpecError: an unknown frame or joint, a multi-DOF or repeated
            joint, bad limits, task or length scale, or kinematics that cannot
            be evaluated (a model can parse and yet give non-finite Jacobians).
    """
    where = name
    frame_name, frame_id, ids = frame_and_joints(model, frame, joints, where, with_torso)
    prismatic = np.array([is_prismatic(model.joints[j]) for j in ids])
    lim = model_limits(model, ids) if limits is None else check_limits(limits, len(ids), where)
    # A planar mechanism in a 6-D task shows nothing: analyse it in its plane (unless
    # a task or the joints are given, or a spec gives its own default).
    plane = (
        planar_task(model, ids, _neutral_or(model, q_ref))
        if task is None and joints is None and default_task == "full"
        else None
    )
    if task is None and default_task == "full":
        default_task = limbs_mod.default_task(frame_name, len(ids))
        if plane and default_task == "position":  # a point contact: its in-plane position
            plane = plane[:2]
    rows = plane or resolve_task(task if task is not None else default_task, where)
    scale = pick_length_scale(model, ids, frame_id, lim, prismatic, length_scale, where)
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
    if plane and not _moves(robot):
        # The joints do not move the frame in its plane at all (zero links): the
        # planar task would say nothing; the default task instead.
        rows = resolve_task(default_task, where)
        robot = Robot.from_recipe(
            model, name, source, frame_name, rows, robot.joints, lim, scale, q_ref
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
        reach = pick_length_scale(model, ids, frame_id, lim, prismatic, None, where)
        at_reach = Robot.from_recipe(
            model, name, source, frame_name, rows, robot.joints, lim, reach, robot.q_ref
        )
        check_scale_keeps_rank(robot, at_reach, where)
        check_scale_in_range(scale, reach, True, where)
    else:
        check_scale_in_range(scale, scale, False, where)
    return robot


def _neutral_or(model: pin.Model, q_ref: Sequence[float] | np.ndarray | None) -> np.ndarray:
    """``q_ref`` when it fits the model, else the neutral configuration."""
    if q_ref is not None and np.shape(q_ref) == (model.nq,):
        return np.asarray(q_ref, dtype=float)
    return pin.neutral(model)


def _moves(robot: Robot) -> bool:
    """Whether the task rows see any joint motion, at two fixed configurations."""
    rng = np.random.default_rng(0)
    try:
        for q in (robot.clip(np.zeros(robot.n)), robot.sample(rng, 1)[0]):
            J = robot.jacobian(q)
            if np.all(np.isfinite(J)) and float(np.abs(J).max(initial=0.0)) > 1e-12:
                return True
    except Exception:  # noqa: BLE001 (build_robot reports kinematics that cannot be evaluated)
        return True
    return False
