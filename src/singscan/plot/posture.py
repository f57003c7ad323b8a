"""A picture of a posture: the arm as a 3-D stick figure, the task direction it
has lost as an arrow at the end effector, its self-motion drawn faintly.

A roboticist recognises a singularity by the arm's shape ("wrist axes lined
up", "elbow straight"), not by a joint vector.  :func:`posture_of` computes
what is drawn, from the model's placements only:

* the chain: the world origin, then the origin of every joint that supports
  the end-effector frame (Pinocchio's ``oMi``), then the frame itself
  (``oMf``), in the model's length unit;
* each moving joint's axis in the world: the angular part of its Jacobian
  column (revolute) or the linear part (prismatic);
* the lost direction: the left singular vector ``u_m`` of the smallest
  singular value of the unit-free task Jacobian ``J`` (the direction of the
  task the joints move least, not at all at a singular posture), split into
  its translation (``x y z`` rows) and rotation (``wx wy wz`` rows) parts;
* the self-motion: the last right singular vector ``v_n`` of ``J`` (its
  null space when the arm is redundant; at a singular posture of a
  non-redundant arm, the joint motion that leaves the task still to first
  order), drawn as the chain at ``q ± t · v_n`` for a few ``t`` (unit-free
  joint coordinates).

:func:`draw_posture` draws it with matplotlib (the ``plot`` extra).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from singscan.model.robot import Robot

#: Steps (unit-free joint coordinates, ~rad) of the faint self-motion chains.
SELF_MOTION_STEPS = (-0.3, -0.15, 0.15, 0.3)
_LINEAR = ("x", "y", "z")
_ANGULAR = ("wx", "wy", "wz")


@dataclass(frozen=True)
class Posture:
    """What a posture picture shows (world frame, the model's length unit)."""

    #: ``(k + 2, 3)``: world origin, the k supporting joints' origins, the end effector
    points: np.ndarray
    #: names of the rows of ``points``
    names: tuple[str, ...]
    #: ``(n, 3)`` unit world axis of each moving joint, at ``points[axis_rows]``
    axes: np.ndarray
    axis_rows: tuple[int, ...]
    #: lost translation direction (unit); None without linear rows or share
    lost_translation: np.ndarray | None
    #: lost rotation axis (unit); None without angular rows or share
    lost_rotation: np.ndarray | None
    #: ``u_m`` in task rows, σ_min / σ_max
    lost: np.ndarray
    ratio: float
    #: chains (each like ``points``) at ``q ± t · v_n``
    self_motion: tuple[np.ndarray, ...]


def _chain(robot: Robot, q_pin: np.ndarray, data: pin.Data, joints: list[int]) -> np.ndarray:
    pin.framesForwardKinematics(robot.model, data, q_pin)
    pts = [np.zeros(3)] + [data.oMi[j].translation.copy() for j in joints]
    pts.append(data.oMf[robot.frame_id].translation.copy())
    return np.array(pts)


def _unit(v: np.ndarray) -> np.ndarray | None:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-9 else None


def posture_of(robot: Robot, q: Any) -> Posture:
    """The stick figure, lost direction and self-motion of ``robot`` at ``q``.

    Args:
        robot: the robot.
        q: one value per moving joint (rad / m).

    Returns:
        The :class:`Posture` (see the module docstring for each part).
    """
    q = robot.check_q(q)
    model = robot.model
    data = model.createData()
    parent = model.frames[robot.frame_id].parentJoint
    joints = [int(j) for j in model.supports[parent] if j != 0]
    q_pin = robot.to_pinocchio(q)
    points = _chain(robot, q_pin, data, joints)
    names = ("world", *(model.names[j] for j in joints), model.frames[robot.frame_id].name)
    pin.computeJointJacobians(model, data, q_pin)
    axes, rows = [], []
    for jid, iv in zip(robot.joint_ids, robot.idx_v):
        column = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)[:, iv]
        revolute = np.linalg.norm(column[3:]) > 1e-12
        axis = _unit(column[3:] if revolute else column[:3])
        axes.append(np.zeros(3) if axis is None else axis)
        rows.append(joints.index(jid) + 1 if jid in joints else 0)
    J = robot.jacobian(q)
    U, s, Vt = np.linalg.svd(J)
    k = min(J.shape) - 1
    u = U[:, k]
    lin, ang = _split(robot, u)
    v = Vt[-1]
    chains = []
    for t in SELF_MOTION_STEPS:
        qt = q + t * v * robot.joint_scale
        chains.append(_chain(robot, robot.to_pinocchio(qt), data, joints))
    return Posture(
        points=points,
        names=names,
        axes=np.array(axes),
        axis_rows=tuple(rows),
        lost_translation=_unit(lin),
        lost_rotation=_unit(ang),
        lost=u,
        ratio=float(s[k] / s[0]) if s[0] > 0 else 0.0,
        self_motion=tuple(chains),
    )


def draw_posture(ax: Any, robot: Robot, posture: Posture, title: str | None = None) -> None:
    """Draw ``posture`` on a matplotlib 3-D axes (``projection="3d"``).

    The chain in black with a dot per joint origin, each moving joint's axis as
    a short blue segment through its origin, the lost translation as a red
    arrow and the lost rotation axis as a dashed purple arrow at the end
    effector (each as long as its share of ``u_m``), the self-motion chains in
    faint grey.
    """
    pts = posture.points
    reach = max(float(np.ptp(pts, axis=0).max()), float(np.abs(pts).max()), 1e-9)
    for chain in posture.self_motion:
        ax.plot(*chain.T, color="0.55", alpha=0.25, lw=1.2, gid="self-motion")
    ax.plot(*pts.T, color="k", lw=2.2, marker="o", ms=4, gid="chain")
    half = 0.12 * reach
    for axis, row in zip(posture.axes, posture.axis_rows):
        o = pts[row]
        seg = np.array([o - half * axis, o + half * axis])
        ax.plot(*seg.T, color="tab:blue", lw=1.4, gid="joint-axis")
    tip = pts[-1]
    length = 0.35 * reach
    lin_share = float(np.linalg.norm(_split(robot, posture.lost)[0]))
    ang_share = float(np.linalg.norm(_split(robot, posture.lost)[1]))
    if posture.lost_translation is not None and lin_share > 0.05:
        ax.quiver(*tip, *(length * lin_share * posture.lost_translation), color="tab:red",
                  lw=2, arrow_length_ratio=0.2, gid="lost-translation")  # fmt: skip
    if posture.lost_rotation is not None and ang_share > 0.05:
        ax.quiver(*tip, *(length * ang_share * posture.lost_rotation), color="tab:purple",
                  lw=1.6, linestyle="--", arrow_length_ratio=0.2, gid="lost-rotation")  # fmt: skip
    everything = np.vstack([pts, *posture.self_motion])
    centre = 0.5 * (everything.max(axis=0) + everything.min(axis=0))
    span = 0.5 * max(float(np.ptp(everything, axis=0).max()), 1e-9) * 1.25 + length * 0.5
    ax.set_xlim(centre[0] - span, centre[0] + span)
    ax.set_ylim(centre[1] - span, centre[1] + span)
    ax.set_zlim(centre[2] - span, centre[2] + span)
    ax.set_xlabel("x", fontsize=8)
    ax.set_ylabel("y", fontsize=8)
    ax.set_zlabel("z", fontsize=8)
    ax.tick_params(labelsize=6)
    ax.set_title(title or f"{robot.name} · σ_min/σ_max = {posture.ratio:.2g}", fontsize=9)


def _split(robot: Robot, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    full = dict.fromkeys(_LINEAR + _ANGULAR, 0.0)
    full.update(zip(robot.task, u))
    return np.array([full[r] for r in _LINEAR]), np.array([full[r] for r in _ANGULAR])


def posture_figure(robot: Robot, q: Any, title: str | None = None, size: float = 5.0) -> Any:
    """A matplotlib Figure with the posture of ``robot`` at ``q`` (see :func:`draw_posture`).

    Args:
        robot: the robot; q: its configuration (rad / m).
        title: the title (default: the robot's name and σ_min/σ_max).
        size: width and height in inches.

    Returns:
        The ``matplotlib.figure.Figure``.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size, size), dpi=100)
    ax = fig.add_subplot(projection="3d")
    draw_posture(ax, robot, posture_of(robot, q), title)
    fig.text(
        0.01,
        0.01,
        "black: arm (joint origins) · blue: joint axes · red: lost translation · "
        "purple dashed: lost rotation axis · grey: self-motion",
        fontsize=6,
        color="0.3",
    )
    return fig


def posture_png(robot: Robot, q: Any, title: str | None = None, size: float = 4.0) -> bytes:
    """The posture picture as PNG bytes (the HTML report's per-family picture)."""
    import io

    buf = io.BytesIO()
    posture_figure(robot, q, title, size).savefig(buf, format="png")
    return buf.getvalue()


def write_posture(robot: Robot, q: Any, path: str, title: str | None = None) -> None:
    """Draw the posture of ``robot`` at ``q`` to ``path`` (.png or .svg), atomically.

    Raises:
        OptionError: the file cannot be written (one line naming it).
    """
    from singscan._util.outputs import atomic_path, write_failed

    fig = posture_figure(robot, q, title)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(str(tmp))
    except OSError as exc:
        raise write_failed(path, exc) from None
