"""Verdicts in words: which way a blocked direction points, one reason sentence.

Directions are named from the geometry of the first moving joint (its origin
``o₁`` and axis ``a₁``, read from the frame Jacobian) and the end-effector
position ``p``: *outward radial* (along ``p - o₁``: the arm at its largest
reach), *inward radial*, *towards / away from axis 1* (the component of
``p - o₁`` normal to ``a₁``), *along axis 1*; a mostly angular direction is
named by its rotation axis.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from singscan.model.robot import Robot

#: |cos| above which a direction is named after a geometric one.
NAMED_COS = 0.7


def _split(robot: Robot, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d6 = np.zeros(6)
    d6[robot.rows] = u
    return d6[:3], d6[3:]


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in np.where(np.abs(v) < 5e-13, 0.0, v)) + "]"


def direction_words(robot: Robot, q: np.ndarray, x_star: pin.SE3, u: np.ndarray) -> str:
    """Name the unit task direction ``u`` (unit-free) at configuration ``q``.

    Args:
        robot: the robot.
        q: configuration (rad / m); x_star: its end-effector placement.
        u: unit direction in task rows.

    Returns:
        e.g. ``"outward radial from joint1"``, ``"towards the joint1 axis"``,
        ``"rotation about [0, 0, 1]"``; '' when no name fits.
    """
    lin, ang = _split(robot, u)
    nl, na = float(np.linalg.norm(lin)), float(np.linalg.norm(ang))
    if nl < 0.3:
        return f"rotation about {_vec(ang / na)}" if na > 0 else ""
    first = robot.joints[0]
    data = robot.model.createData()  # own workspace: the robot's is not ours to write
    fq = robot.to_pinocchio(q)
    J6 = pin.computeFrameJacobian(robot.model, data, fq, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
    J6 = np.asarray(J6).reshape(6, -1)  # Pinocchio returns a 6-vector when nv = 1
    o1 = data.oMi[robot.joint_ids[0]].translation
    axis = J6[3:, robot.idx_v[0]]
    r = x_star.translation - o1
    names: list[tuple[float, str, str]] = []
    scale = robot.length_scale
    if np.linalg.norm(r) > 1e-6 * scale:
        c = lin @ r / (nl * np.linalg.norm(r))
        names.append((c, f"outward radial from {first}", f"inward radial towards {first}"))
    if np.linalg.norm(axis) > 0.5 and not robot.prismatic[0]:
        a = axis / np.linalg.norm(axis)
        perp = r - (r @ a) * a
        if np.linalg.norm(perp) > 1e-6 * scale:
            c = lin @ perp / (nl * np.linalg.norm(perp))
            names.append((c, f"away from the {first} axis", f"towards the {first} axis"))
        names.append((lin @ a / nl, f"along the {first} axis", f"against the {first} axis"))
    if not names:
        return ""
    c, plus, minus = max(names, key=lambda t: abs(t[0]))
    if abs(c) < NAMED_COS:
        return ""
    words = plus if c > 0 else minus
    return words + (" with rotation" if na > 0.3 else "")


def _self_motion(robot: Robot, null_space: np.ndarray) -> str:
    """Which joints take part in the self-motions (null space), in words."""
    if null_space.shape[1] == 0:
        return ""
    weight = np.linalg.norm(null_space, axis=1)
    names = [robot.joints[i] for i in np.flatnonzero(weight > 0.1)]
    return f"; self-motion of {', '.join(names)}" if names else ""


def describe(
    robot: Robot,
    q: np.ndarray,
    x_star: pin.SE3,
    kind: str,
    lost: np.ndarray,
    blocked: np.ndarray | None,
    null_space: np.ndarray,
    uncertainty: str = "",
) -> str:
    """One sentence: the verdict, where the end effector is, the lost directions.

    Args:
        robot: the robot; q: singular configuration; x_star: its placement.
        kind: boundary | interior.
        lost: lost directions as rows; blocked: the blocked unit direction (boundary).
        null_space: ``(n, d)`` self-motion directions.
        uncertainty: why the probe could not decide ('' when certain).
    """
    motion = _self_motion(robot, null_space)
    dirs = "; ".join(_vec(u) for u in lost)
    word = "direction" if len(lost) == 1 else "directions"
    if kind == "interior":
        where = "end effector inside the workspace, reached all around by other configurations"
        text = f"interior singularity: {where}; lost {word} {dirs}{motion}"
    else:
        detail = "end effector on the workspace boundary"
        if blocked is not None:
            words = direction_words(robot, q, x_star, blocked)
            if words.startswith("outward radial"):
                detail = "arm fully stretched (largest reach)"
            elif words.startswith("inward radial"):
                detail = "arm folded (smallest reach)"
            elif words:
                detail += f", blocked {words}"
            if len(lost) > 1:
                detail += f"; blocked direction {_vec(blocked)}"
        text = f"boundary singularity: {detail}; lost {word} {dirs}{motion}"
    return text + (f" — UNCERTAIN: {uncertainty}" if uncertainty else "")
