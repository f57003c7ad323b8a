"""Robots: every source (planar spec, DH table, URDF, MJCF, example-robot-data)
becomes one :class:`Robot` wrapping a ``pinocchio.Model``.

Conventions, used everywhere in singscan:

* ``q`` is one value per *moving* joint (rad for revolute, m for prismatic),
  whatever Pinocchio stores (continuous joints are cos/sin pairs there).
* The task Jacobian is the frame Jacobian in ``LOCAL_WORLD_ALIGNED``
  (rows ``x y z wx wy wz``: linear velocity of the frame origin, then angular
  velocity, both in world axes), restricted to the task rows, with the linear
  rows divided by ``length_scale`` L (length units per radian) and the
  prismatic columns multiplied by L, so that the matrix is unit-free: it is
  the Jacobian of ``x/L`` with respect to the unit-free joint coordinates
  ``q̃ = q / joint_scale`` (``joint_scale`` = L for prismatic joints, 1 for
  revolute ones).  A robot in millimetres has the same scaled Jacobian as the
  same robot in metres, and ranks, condition numbers and tolerances do not
  depend on units.  Null-space vectors are in ``q̃``; a step ``v`` in them is
  ``joint_scale · v`` in ``q``.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from . import limbs as limbs_mod
from .exceptions import ConfigurationError, LimbChoiceError, RobotSpecError

ROW_NAMES: tuple[str, ...] = ("x", "y", "z", "wx", "wy", "wz")
TASKS: dict[str, tuple[str, ...]] = {
    "full": ROW_NAMES,
    "position": ("x", "y", "z"),
    "orientation": ("wx", "wy", "wz"),
    # The lesson's planar task: the end-effector position in the xy plane.
    "planar": ("x", "y"),
}
SPEC_TYPES = ("planar", "dh", "urdf", "mjcf", "example-robot-data")
SPEC_KEYS = {
    "name",
    "type",
    "links",
    "dh",
    "path",
    "robot",
    "frame",
    "task",
    "joints",
    "limits",
    "length_scale",
}
BUILTIN_DIR = Path(__file__).parent / "robots"
DEFAULT_ROBOT = "planar_2r"


@dataclass
class Robot:
    """A kinematic chain ready for analysis.

    Attributes:
        name: display name.
        model: the Pinocchio model (all joints, moving or not).
        frame: end-effector frame name; ``frame_id`` its Pinocchio index.
        joints: names of the moving joints, in the order of ``q``.
        limits: ``(n, 2)`` lower/upper bounds of each moving joint (rad or m).
        task: names of the task rows (subset of ``x y z wx wy wz``).
        length_scale: metres per radian used to scale the linear rows.
        q_ref: Pinocchio configuration of the joints that do not move.
    """

    name: str
    model: pin.Model
    frame: str
    frame_id: int
    joints: list[str]
    joint_ids: list[int]
    idx_q: np.ndarray
    idx_v: np.ndarray
    continuous: np.ndarray
    prismatic: np.ndarray
    limits: np.ndarray
    task: tuple[str, ...]
    length_scale: float
    q_ref: np.ndarray
    source: str = "builtin"
    data: pin.Data = field(init=False, repr=False)
    rows: np.ndarray = field(init=False, repr=False)
    cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.rows = np.array([ROW_NAMES.index(r) for r in self.task], dtype=int)
        # Row weights turn the physical Jacobian into the unit-free one.
        self.row_scale = np.array([1.0 / self.length_scale if r < 3 else 1.0 for r in self.rows])
        # Prismatic joints move in units of L: their columns become unit-free too.
        self.joint_scale = np.where(self.prismatic, self.length_scale, 1.0)

    # -- sizes ------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of moving joints (length of ``q``)."""
        return len(self.joints)

    @property
    def m(self) -> int:
        """Number of task rows."""
        return len(self.rows)

    # -- configurations -----------------------------------------------------
    def check_q(self, q: Sequence[float]) -> np.ndarray:
        """Validate a configuration: one finite number per moving joint."""
        try:
            arr = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"q must be numbers: {exc}") from None
        if arr.size != self.n:
            raise ConfigurationError(
                f"{self.name} has {self.n} moving joints ({', '.join(self.joints)}) "
                f"but {arr.size} q value{'s' if arr.size != 1 else ''} were given"
            )
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"q values must be finite, got {arr.tolist()}")
        return arr

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration vector for the moving-joint values ``q``."""
        full = self.q_ref.copy()
        for k in range(self.n):
            i = self.idx_q[k]
            if self.continuous[k]:
                full[i] = math.cos(q[k])
                full[i + 1] = math.sin(q[k])
            else:
                full[i] = q[k]
        return full

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` configurations drawn uniformly within the joint limits."""
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        return lo + (hi - lo) * rng.random((count, self.n))

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Project ``q`` onto the joint-limit box."""
        return np.clip(q, self.limits[:, 0], self.limits[:, 1])

    # -- kinematics -----------------------------------------------------------
    def placement(self, q: np.ndarray) -> pin.SE3:
        """World placement of the end-effector frame at ``q`` (metres)."""
        pin.framesForwardKinematics(self.model, self.data, self.to_pinocchio(q))
        return self.data.oMf[self.frame_id].copy()

    def jacobian(self, q: np.ndarray, scaled: bool = True) -> np.ndarray:
        """Task Jacobian ``(m, n)``.

        Physical units (m/rad, m/m, rad/rad) with ``scaled=False``; unit-free
        (linear rows divided by ``length_scale``) by default.
        """
        J6 = pin.computeFrameJacobian(
            self.model, self.data, self.to_pinocchio(q), self.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        J = J6[np.ix_(self.rows, self.idx_v)]
        return J * self.row_scale[:, None] * self.joint_scale[None, :] if scaled else J

    def task_error(self, q: np.ndarray, target: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
        """Unit-free task-space error ``target ⊖ f(q)`` and the scaled Jacobian.

        Linear part: ``(p_target - p(q)) / length_scale``; angular part:
        ``log3(R_target R(q)ᵀ)`` (world axes, rad).  Only task rows are returned.
        Computed together because the probes need both at every iteration.
        """
        fq = self.to_pinocchio(q)
        J6 = pin.computeFrameJacobian(
            self.model, self.data, fq, self.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        pin.updateFramePlacement(self.model, self.data, self.frame_id)
        M = self.data.oMf[self.frame_id]
        e6 = np.concatenate(
            [target.translation - M.translation, pin.log3(target.rotation @ M.rotation.T)]
        )
        return (
            e6[self.rows] * self.row_scale,
            J6[np.ix_(self.rows, self.idx_v)] * self.row_scale[:, None] * self.joint_scale[None, :],
        )

    def displaced(self, pose: pin.SE3, u: np.ndarray) -> pin.SE3:
        """The pose ``pose ⊕ u`` for a unit-free task displacement ``u`` (task rows)."""
        d6 = np.zeros(6)
        d6[self.rows] = u / self.row_scale
        R = pin.exp3(d6[3:]) @ pose.rotation
        return pin.SE3(R, pose.translation + d6[:3])

    def summary(self) -> dict[str, Any]:
        """The ``robot`` object of the JSON reports."""
        return {
            "name": self.name,
            "source": self.source,
            "nq": self.n,
            "joints": list(self.joints),
            "frame": self.frame,
            "task": list(self.task),
            "length_scale": self.length_scale,
        }


# ---------------------------------------------------------------------------
# Building Pinocchio models for planar and DH chains
# ---------------------------------------------------------------------------
def _add_chain(
    model: pin.Model,
    placements: list[pin.SE3],
    prismatic: list[bool],
    tip: pin.SE3,
    names: list[str],
) -> None:
    parent = 0
    inertia = pin.Inertia.Random()
    for k, (M, pris) in enumerate(zip(placements, prismatic)):
        jm = pin.JointModelPZ() if pris else pin.JointModelRZ()
        parent = model.addJoint(parent, jm, M, names[k])
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{k + 1}", parent, pin.SE3.Identity(), pin.FrameType.BODY))
    model.addFrame(pin.Frame("ee", parent, tip, pin.FrameType.OP_FRAME))


def planar_model(links: Sequence[float]) -> pin.Model:
    """Planar nR chain: revolute joints about z, link k of length ``links[k]`` along x."""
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


def dh_model(rows: Sequence[dict]) -> pin.Model:
    """Serial chain from standard DH rows.

    Joint k acts about (revolute) or along (prismatic) the z axis of frame k-1;
    ``theta`` (revolute) and ``d`` (prismatic) are offsets added to the joint
    value.  The transform of row k is placed *after* joint k, which is exact
    because ``Rz(theta)`` and ``Tz(d)`` commute with the joint motion.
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
        [r.get("name", f"joint{k + 1}") for k, r in enumerate(rows)],
    )
    return model


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------
def _example_robot_data_names() -> list[str]:
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


def builtin_specs() -> dict[str, Path]:
    """Robot specs shipped with singscan, by name."""
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.yaml"))}


def _load_example_robot_data(name: str) -> pin.Model:
    names = _example_robot_data_names()
    if name not in names:
        raise RobotSpecError(f"unknown example-robot-data robot {name!r} (see `singscan robots`)")
    # Each limb of a robot is built from the same model: load it once, hand out copies.
    return pin.Model(_example_robot_data_model(name))


@functools.lru_cache(maxsize=4)
def _example_robot_data_model(name: str) -> pin.Model:
    import example_robot_data
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS[name]
    if getattr(loader, "sdf_filename", "") and not getattr(pin, "WITH_SDFORMAT", False):
        # example-robot-data blames the Pinocchio version; the build lacks SDFormat.
        raise RobotSpecError(
            f"{name!r} is an SDF model and this Pinocchio build has no SDF support "
            "(pinocchio.WITH_SDFORMAT is False)"
        )
    try:
        return example_robot_data.load(name).model
    except Exception as exc:  # the loaders raise assorted types
        text = str(exc).strip()
        first = text.splitlines()[0] if text else type(exc).__name__
        if "mesh" in text.lower():
            raise RobotSpecError(
                f"example-robot-data could not load {name!r}: a mesh file Pinocchio needs "
                f"is missing from this install ({first})"
            ) from None
        raise RobotSpecError(f"example-robot-data could not load {name!r}: {first}") from None


def _check_xml(path: Path) -> None:
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        raise RobotSpecError(f"{path}: not valid XML ({exc})") from None


def _load_file_model(path: Path, kind: str) -> pin.Model:
    if path.is_dir():
        raise RobotSpecError(f"robot file {path} is a directory, not a file")
    if not path.is_file():
        raise RobotSpecError(f"robot file not found: {path}")
    _check_xml(path)
    try:
        if kind == "urdf":
            return pin.buildModelFromUrdf(str(path))
        return pin.buildModelFromMJCF(str(path))
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotSpecError(f"{path}: Pinocchio could not build a model ({first})") from None


def _read_spec(path: Path) -> dict:
    try:
        text = path.read_text()
    except OSError as exc:
        raise RobotSpecError(f"cannot read {path}: {exc.strerror}") from None
    try:
        spec = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise RobotSpecError(f"{path}: malformed YAML{at}") from None
    if not isinstance(spec, dict):
        raise RobotSpecError(f"{path}: a robot spec must be a YAML mapping")
    unknown = sorted(set(spec) - SPEC_KEYS)
    if unknown:
        raise RobotSpecError(
            f"{path}: unknown key{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(unknown)} (allowed: {', '.join(sorted(SPEC_KEYS))})"
        )
    if "type" not in spec:
        raise RobotSpecError(f"{path}: missing key 'type' (one of {', '.join(SPEC_TYPES)})")
    if spec["type"] not in SPEC_TYPES:
        raise RobotSpecError(
            f"{path}: unknown type {spec['type']!r} (one of {', '.join(SPEC_TYPES)})"
        )
    return spec


def _float(value: Any, what: str) -> float:
    if isinstance(value, bool):
        raise RobotSpecError(f"{what} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise RobotSpecError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(out) or abs(out) > 1e12:
        raise RobotSpecError(f"{what} must be a finite number of sensible size, got {value!r}")
    return out


def _model_from_spec(spec: dict, where: str, base: Path) -> pin.Model:
    kind = spec["type"]
    if kind == "planar":
        links = spec.get("links")
        if not isinstance(links, list) or not links:
            raise RobotSpecError(f"{where}: 'links' must be a non-empty list of lengths")
        lengths = [_float(v, f"{where}: link {k + 1}") for k, v in enumerate(links)]
        for k, ell in enumerate(lengths):
            if ell <= 0:
                raise RobotSpecError(f"{where}: link {k + 1} length must be positive, got {ell}")
        return planar_model(lengths)
    if kind == "dh":
        rows = spec.get("dh")
        if not isinstance(rows, list) or not rows:
            raise RobotSpecError(f"{where}: 'dh' must be a non-empty list of rows")
        parsed = []
        for k, row in enumerate(rows):
            if not isinstance(row, dict):
                raise RobotSpecError(f"{where}: dh row {k + 1} must be a mapping")
            bad = sorted(set(row) - {"a", "alpha", "d", "theta", "joint", "name"})
            if bad:
                raise RobotSpecError(f"{where}: dh row {k + 1}: unknown key {', '.join(bad)}")
            out = {
                key: _float(row.get(key, 0.0), f"{where}: dh row {k + 1} {key}")
                for key in ("a", "alpha", "d", "theta")
            }
            joint = row.get("joint", "revolute")
            if joint not in ("revolute", "prismatic"):
                raise RobotSpecError(
                    f"{where}: dh row {k + 1}: joint must be revolute or prismatic, got {joint!r}"
                )
            out["joint"] = joint
            if "name" in row:
                out["name"] = str(row["name"])
            parsed.append(out)
        return dh_model(parsed)
    if kind in ("urdf", "mjcf"):
        if "path" not in spec:
            raise RobotSpecError(f"{where}: type {kind} needs 'path'")
        return _load_file_model((base / str(spec["path"])).resolve(), kind)
    if "robot" not in spec:
        raise RobotSpecError(f"{where}: type example-robot-data needs 'robot'")
    return _load_example_robot_data(str(spec["robot"]))


def _resolve_task(task: Any, where: str) -> tuple[str, ...]:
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
    return jmodel.nv == 1


def _is_continuous(jmodel: Any) -> bool:
    return jmodel.nq == 2 and jmodel.nv == 1


def _is_prismatic(jmodel: Any) -> bool:
    return "Prismatic" in jmodel.shortname() or jmodel.shortname() in (
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
    )


def _reach(model: pin.Model, first_joint: int, frame_id: int, prismatic_stroke: float) -> float:
    """Upper bound of the distance the frame can reach from the first moving joint."""
    frame = model.frames[frame_id]
    total = float(np.linalg.norm(frame.placement.translation))
    j = frame.parentJoint
    while j > first_joint:
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
        j = model.parents[j]
    return total + prismatic_stroke


def _default_frame(model: pin.Model, where: str) -> str:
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


def build_robot(
    model: pin.Model,
    *,
    name: str,
    source: str = "builtin",
    frame: str | None = None,
    task: Any = None,
    joints: Sequence[str] | None = None,
    limits: Sequence[Sequence[float]] | None = None,
    length_scale: float | None = None,
    default_task: str = "full",
) -> Robot:
    """Wrap a Pinocchio model: choose frame, moving joints, limits, task and scale.

    Defaults: the end effector of the model's only limb
    (:func:`singscan.limbs.limbs`; several limbs raise
    :class:`~singscan.exceptions.LimbChoiceError`); the 1-DOF joints that move it (a
    floating base and multi-DOF joints never move); the model's limits, or
    [-π, π] for unbounded revolute joints and [-1, 1] m for unbounded
    prismatic ones; the full task, or the position task for a point contact
    (:func:`singscan.limbs.default_task`); length scale = the arm's reach (sum
    of the offsets from the first moving joint to the frame).
    """
    where = name
    if frame is not None and not isinstance(frame, str):
        raise RobotSpecError(f"{where}: frame must be a frame name, got {frame!r}")
    if joints is not None and (isinstance(joints, str) or not isinstance(joints, (list, tuple))):
        raise RobotSpecError(f"{where}: joints must be a list of joint names, got {joints!r}")
    frame_name = frame if frame is not None else _default_frame(model, where)
    try:
        frame_id = limbs_mod.frame_index(model, frame_name)
    except KeyError:
        raise RobotSpecError(f"{where}: unknown frame {frame_name!r}") from None
    parent = model.frames[frame_id].parentJoint
    if joints is None:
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
        raise RobotSpecError(f"{where}: no 1-DOF joint moves frame {frame_name!r}")
    jm = [model.joints[j] for j in ids]
    continuous = np.array([_is_continuous(m) for m in jm])
    prismatic = np.array([_is_prismatic(m) for m in jm])
    lim = np.zeros((len(ids), 2))
    for k, (_j, jmod) in enumerate(zip(ids, jm)):
        lo = model.lowerPositionLimit[jmod.idx_q]
        hi = model.upperPositionLimit[jmod.idx_q]
        if (
            continuous[k]
            or not (np.isfinite(lo) and np.isfinite(hi))
            or hi <= lo
            or max(abs(lo), abs(hi)) > 1e6
        ):
            lo, hi = (-1.0, 1.0) if prismatic[k] else (-math.pi, math.pi)
        lim[k] = (lo, hi)
    if limits is not None:
        try:
            given = np.asarray(limits, dtype=float)
        except (TypeError, ValueError):
            raise RobotSpecError(f"{where}: limits must be [[lower, upper], ...] numbers") from None
        if given.shape != (len(ids), 2):
            raise RobotSpecError(
                f"{where}: limits needs {len(ids)} [lower, upper] pairs, "
                f"got shape {list(given.shape)}"
            )
        if not np.all(np.isfinite(given)) or np.any(given[:, 1] <= given[:, 0]):
            raise RobotSpecError(f"{where}: each limit must be finite with lower < upper")
        lim = given
    if task is None and default_task == "full":
        default_task = limbs_mod.default_task(frame_name, len(ids))
    rows = _resolve_task(task if task is not None else default_task, where)
    stroke = float(sum(np.max(np.abs(lim[k])) for k in range(len(ids)) if prismatic[k]))
    if length_scale is None:
        length_scale = _reach(model, min(ids), frame_id, stroke) or 1.0
    else:
        length_scale = _float(length_scale, f"{where}: length_scale")
        if length_scale <= 0:
            raise RobotSpecError(f"{where}: length_scale must be positive, got {length_scale}")
    q_ref = pin.neutral(model)
    robot = Robot(
        name=name,
        model=model,
        frame=frame_name,
        frame_id=frame_id,
        joints=[model.names[j] for j in ids],
        joint_ids=list(ids),
        idx_q=np.array([m.idx_q for m in jm]),
        idx_v=np.array([m.idx_v for m in jm]),
        continuous=continuous,
        prismatic=prismatic,
        limits=lim,
        task=rows,
        length_scale=float(length_scale),
        q_ref=q_ref,
        source=source,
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
    return robot


def load_robot(
    source: str | Path | None = None,
    *,
    frame: str | None = None,
    limb: str | None = None,
    task: Any = None,
    joints: Sequence[str] | None = None,
    limits: Sequence[Sequence[float]] | None = None,
    length_scale: float | None = None,
) -> Robot:
    """Load a robot from a spec path, a URDF/MJCF path, a built-in spec name or
    an example-robot-data name.  ``None`` is the built-in planar 2R
    (ℓ1 = ℓ2 = 1 m, joints in [-π, π], task ``planar``).

    Keyword arguments override the spec's ``frame``, ``task``, ``joints``,
    ``limits`` and ``length_scale``.  ``limb`` names one of the limbs found by
    :func:`singscan.limbs.limbs` (limbs are named after their end-effector
    frame); without ``frame`` or ``limb`` a robot with several limbs raises
    :class:`~singscan.exceptions.LimbChoiceError`, which lists them.
    """
    src = DEFAULT_ROBOT if source is None else str(source)
    path = Path(src)
    spec: dict = {}
    base = Path.cwd()
    suffix = path.suffix.lower()
    builtins = builtin_specs()
    if suffix in (".yaml", ".yml"):
        if path.is_dir():
            raise RobotSpecError(f"robot spec {src} is a directory, not a file")
        if not path.is_file():
            raise RobotSpecError(f"robot spec not found: {src}")
        spec = _read_spec(path)
        base = path.parent
        name = str(spec.get("name", path.stem))
        model = _model_from_spec(spec, src, base)
    elif suffix in (".urdf", ".xml", ".mjcf"):
        kind = "urdf" if suffix == ".urdf" else "mjcf"
        model = _load_file_model(path, kind)
        name = path.stem
    elif src in builtins:
        spec = _read_spec(builtins[src])
        name = str(spec.get("name", src))
        model = _model_from_spec(spec, src, builtins[src].parent)
    elif path.suffix or "/" in src:
        raise RobotSpecError(
            f"cannot load {src!r}: expected a .yaml/.yml spec, a .urdf or "
            ".xml (MJCF) file, or a robot name (see `singscan robots`)"
        )
    else:
        model = _load_example_robot_data(src)
        name = src
        spec = {"type": "example-robot-data"}
    default_task = "planar" if spec.get("type") == "planar" else "full"
    if limb is not None:
        frame = _limb_frame(model, name, str(limb), frame)
    if joints is not None and limits is None and spec.get("limits") is not None:
        # The spec's limits belong to the spec's joints: carry them over by name.
        spec_robot = build_robot(
            model,
            name=name,
            frame=frame or spec.get("frame"),
            joints=spec.get("joints"),
            limits=spec["limits"],
            length_scale=1.0,
            task="full",
        )
        known = dict(zip(spec_robot.joints, spec_robot.limits.tolist()))
        spec = dict(spec, limits=None)
        inherited = known
    else:
        inherited = {}
    robot = build_robot(
        model,
        name=name,
        source=src,
        frame=frame if frame is not None else spec.get("frame"),
        task=task if task is not None else spec.get("task"),
        joints=joints if joints is not None else spec.get("joints"),
        limits=limits if limits is not None else spec.get("limits"),
        length_scale=length_scale if length_scale is not None else spec.get("length_scale"),
        default_task=default_task,
    )
    for k, jname in enumerate(robot.joints):
        if jname in inherited:
            robot.limits[k] = inherited[jname]
    # Worker processes of a parallel sweep rebuild the robot from these.
    robot.cache["load_args"] = dict(
        source=source,
        frame=frame,
        limb=None,
        task=task,
        joints=joints,
        limits=limits,
        length_scale=length_scale,
    )
    return robot


def _limb_frame(model: pin.Model, name: str, limb: str, frame: str | None) -> str:
    found = limbs_mod.limbs(model)
    names = [lb.name for lb in found]
    if limb not in names:
        listed = ", ".join(names) if names else "none found"
        raise RobotSpecError(f"{name}: unknown limb {limb!r} (limbs: {listed})")
    if frame is not None and frame != limb:
        raise RobotSpecError(
            f"{name}: limb {limb!r} ends at frame {limb!r}, not {frame!r}: give one of them"
        )
    return limb


def load_limbs(
    source: str | Path | None = None,
    *,
    frame: str | None = None,
    limb: str | None = None,
    task: Any = None,
    length_scale: float | None = None,
) -> list[Robot]:
    """Every limb of a robot, one :class:`Robot` each (the same arguments as
    :func:`load_robot`).  A single robot when ``frame``, ``limb`` or the spec picks
    one frame, or when the model has one limb.
    """
    try:
        return [load_robot(source, frame=frame, limb=limb, task=task, length_scale=length_scale)]
    except LimbChoiceError as exc:
        return [
            load_robot(source, frame=lb.frame, task=task, length_scale=length_scale)
            for lb in exc.limbs
        ]
