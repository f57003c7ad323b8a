"""The Pinocchio facts the :class:`~singscan.model.robot.Robot` value rests on.

* The rows of the frame Jacobian in ``LOCAL_WORLD_ALIGNED``, ``x y z wx wy wz``
  (linear velocity of the frame origin, then angular velocity, both in world
  axes), and the named tasks made of them.
* :func:`frame_jacobian`: that Jacobian, always a ``(6, nv)`` matrix.
* The kinds of joint singscan tells apart: continuous (cos/sin pair in
  Pinocchio's configuration), prismatic (moves in length units) and mimic
  (follows another joint).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

ROW_NAMES: tuple[str, ...] = ("x", "y", "z", "wx", "wy", "wz")
TASKS: dict[str, tuple[str, ...]] = {
    "full": ROW_NAMES,
    "position": ("x", "y", "z"),
    "orientation": ("wx", "wy", "wz"),
    # The lesson's planar task: the end-effector position in the xy plane.
    "planar": ("x", "y"),
}


def frame_jacobian(model: pin.Model, data: pin.Data, q: np.ndarray, frame_id: int) -> np.ndarray:
    """Pinocchio's frame Jacobian in ``LOCAL_WORLD_ALIGNED``, always ``(6, nv)``.

    Pinocchio hands a one-column matrix back as a vector, so a one-joint
    model would otherwise give a ``(6,)`` array; the frame placement in
    ``data.oMf[frame_id]`` is updated too.

    Args:
        model: the Pinocchio model; data: its workspace (overwritten).
        q: Pinocchio configuration ``(nq,)``.
        frame_id: Pinocchio index of the frame.

    Returns:
        The ``(6, nv)`` Jacobian (linear rows in the model's length unit per
        rad or per length unit, angular rows in rad/rad or rad per length unit).
    """
    J6 = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    return np.asarray(J6).reshape(6, model.nv)


def has_mimic_joints(model: pin.Model) -> bool:
    """Whether a Pinocchio model has mimic joints (joints that follow another)."""
    return any("Mimic" in jm.shortname() for jm in model.joints)


def is_continuous(jmodel: Any) -> bool:
    """Whether a Pinocchio joint model is a continuous (unbounded, cos/sin) revolute joint."""
    return bool(jmodel.nq == 2 and jmodel.nv == 1)


def is_prismatic(jmodel: Any) -> bool:
    """Whether a Pinocchio joint model is prismatic (moves in length units)."""
    return "Prismatic" in jmodel.shortname() or jmodel.shortname() in (
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
    )
