"""The :class:`Robot` value: a ``pinocchio.Model`` with the frame, moving
joints, limits, task and length scale singscan analyses, and its kinematics.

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

A :class:`Robot` is immutable (frozen, read-only arrays) and hashes by
identity, so modules that derive data from it (kernels, generic rank) cache
that data in a ``weakref.WeakKeyDictionary`` of their own.  It pickles from
its recipe (the model and the build arguments), so it travels to any worker.
:func:`singscan.model.builders.build_robot` makes one from a model (see
:mod:`singscan.model.loading` for files, specs and names).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from singscan.exceptions import ConfigurationError
from singscan.model.kinematics import (
    ROW_NAMES,
    frame_jacobian,
    has_mimic_joints,
    is_continuous,
    is_prismatic,
)
from singscan.model.limbs import frame_index


def _frozen(values: Any, dtype: Any = None) -> np.ndarray:
    """A read-only copy, so a Robot cannot be changed through its arrays."""
    arr = np.array(values, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Robot:
    """A kinematic chain ready for analysis (immutable; equal only to itself).

    Attributes:
        name: display name.
        model: the Pinocchio model (all joints, moving or not).
        frame: end-effector frame name; ``frame_id`` its Pinocchio index.
        joints: names of the moving joints, in the order of ``q``.
        limits: ``(n, 2)`` lower/upper bounds of each moving joint (rad or m).
        task: names of the task rows (subset of ``x y z wx wy wz``).
        length_scale: length units per radian used to scale the linear rows.
        q_ref: Pinocchio configuration of the joints that do not move.
        source: what the robot was loaded from (path, spec or robot name).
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
    rows: np.ndarray = field(init=False, repr=False)
    row_scale: np.ndarray = field(init=False, repr=False)
    joint_scale: np.ndarray = field(init=False, repr=False)
    # (task rows, joint columns) of the 6 x nv frame Jacobian, and the unit-free
    # weights as broadcastable views: built once, not at every jacobian().
    _task_ix: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _row_w: np.ndarray = field(init=False, repr=False)
    _col_w: np.ndarray = field(init=False, repr=False)
    # Pinocchio's algorithms need a Data to write into.  It is scratch space,
    # overwritten by every call and never read between calls, so it is not
    # part of the value (not compared, not pickled, rebuilt on unpickling).
    _data: pin.Data = field(init=False, repr=False)

    def __post_init__(self) -> None:
        put = object.__setattr__  # frozen: derived fields are set once, here
        put(self, "joints", list(self.joints))
        put(self, "joint_ids", [int(j) for j in self.joint_ids])
        for name in ("idx_q", "idx_v"):
            put(self, name, _frozen(getattr(self, name), int))
        for name in ("continuous", "prismatic"):
            put(self, name, _frozen(getattr(self, name), bool))
        put(self, "limits", _frozen(self.limits, float).reshape(-1, 2))
        put(self, "q_ref", _frozen(self.q_ref, float))
        put(self, "task", tuple(self.task))
        put(self, "length_scale", float(self.length_scale))
        put(self, "rows", _frozen([ROW_NAMES.index(r) for r in self.task], int))
        # Row weights turn the physical Jacobian into the unit-free one.
        put(
            self,
            "row_scale",
            _frozen([1.0 / self.length_scale if r < 3 else 1.0 for r in self.rows], float),
        )
        # Prismatic joints move in units of L: their columns become unit-free too.
        put(self, "joint_scale", _frozen(np.where(self.prismatic, self.length_scale, 1.0)))
        put(self, "_task_ix", np.ix_(self.rows, self.idx_v))
        put(self, "_row_w", self.row_scale[:, None])
        put(self, "_col_w", self.joint_scale[None, :])
        put(self, "_data", self.model.createData())

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # The recipe, not the state: pinocchio.Model pickles (~20 kB for a
        # 6-7 joint arm) and rebuilding takes under a millisecond, whereas a
        # file path need not exist on the machine that unpickles.
        check_serialisable(self.model)
        return (_unpickle, self._recipe(self.q_ref))

    def _recipe(self, q_ref: np.ndarray) -> tuple[Any, ...]:
        return (
            self.model,
            self.name,
            self.source,
            self.frame,
            self.task,
            list(self.joints),
            self.limits.tolist(),
            self.length_scale,
            q_ref.tolist(),
        )

    @classmethod
    def from_recipe(
        cls,
        model: pin.Model,
        name: str,
        source: str,
        frame: str,
        task: Sequence[str],
        joints: Sequence[str],
        limits: Sequence[Sequence[float]] | np.ndarray,
        length_scale: float,
        q_ref: Sequence[float] | np.ndarray,
    ) -> Robot:
        """The robot of already validated choices (:func:`~singscan.model.builders.build_robot`).

        Args:
            model: the Pinocchio model.
            name: display name; source: what it was loaded from.
            frame: end-effector frame name.
            task: task rows among ``x y z wx wy wz``.
            joints: names of the moving joints (1-DOF), in the order of ``q``.
            limits: ``(n, 2)`` bounds per moving joint (rad or m).
            length_scale: length units per radian (> 0).
            q_ref: Pinocchio configuration ``(nq,)`` of the joints that do not move.

        Returns:
            The :class:`Robot`.
        """
        ids = [int(model.getJointId(str(j))) for j in joints]
        jm = [model.joints[j] for j in ids]
        return cls(
            name=name,
            model=model,
            frame=frame,
            # A joint frame may share the name: the body frame is meant.
            frame_id=frame_index(model, frame),
            joints=[str(j) for j in joints],
            joint_ids=ids,
            idx_q=np.array([m.idx_q for m in jm], dtype=int),
            idx_v=np.array([m.idx_v for m in jm], dtype=int),
            continuous=np.array([is_continuous(m) for m in jm], dtype=bool),
            prismatic=np.array([is_prismatic(m) for m in jm], dtype=bool),
            limits=np.asarray(limits, dtype=float),
            task=tuple(task),
            length_scale=float(length_scale),
            q_ref=np.asarray(q_ref, dtype=float),
            source=source,
        )

    def with_model(self, model: pin.Model) -> Robot:
        """The same robot (joints, frame, task, limits, length scale, held joints)
        on another Pinocchio model of the same tree, e.g. with perturbed placements.

        Args:
            model: a model with the same joint and frame names as :attr:`model`.

        Returns:
            A new :class:`Robot`; ``self`` is unchanged.
        """
        return Robot.from_recipe(
            model,
            self.name,
            self.source,
            self.frame,
            self.task,
            self.joints,
            self.limits,
            self.length_scale,
            self.q_ref,
        )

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
    def check_q(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Validate a configuration.

        Args:
            q: one value per moving joint (rad or m).

        Returns:
            ``q`` as a float array of shape ``(n,)``.

        Raises:
            ConfigurationError: non-numeric, wrong length or non-finite values.
        """
        try:
            arr = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"q must be numbers: {exc}") from None
        if arr.size != self.n:
            raise ConfigurationError(
                f"{self.name} has {self.n} moving joint{'' if self.n == 1 else 's'} "
                f"({', '.join(self.joints)}) "
                f"but {arr.size} q value{' was' if arr.size == 1 else 's were'} given"
            )
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"q values must be finite, got {arr.tolist()}")
        return arr

    def to_pinocchio(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pinocchio configuration vector ``(nq,)`` for the moving-joint values
        ``q`` (rad or m), the other joints at ``q_ref``."""
        full = self.q_ref.copy()
        for k in range(self.n):
            i = self.idx_q[k]
            if self.continuous[k]:
                full[i] = math.cos(q[k])
                full[i + 1] = math.sin(q[k])
            else:
                full[i] = q[k]
        return full

    def holding(self, values: Mapping[str, float]) -> Robot:
        """The same robot with joints that do not move held at other values.

        Args:
            values: joint name → value (rad for revolute, m for prismatic
                joints).  Entries for moving joints are ignored: their value
                comes from ``q`` at every evaluation.

        Returns:
            A new :class:`Robot` equal to this one except for ``q_ref``.

        Raises:
            ConfigurationError: an unknown joint name, a joint with more than
                one degree of freedom, or a non-finite value.
        """
        q_ref = self.q_ref.copy()
        moving = set(self.joints)
        for name, value in values.items():
            if not self.model.existJointName(str(name)):
                raise ConfigurationError(f"{self.name} has no joint {name!r} to hold")
            jmodel = self.model.joints[self.model.getJointId(str(name))]
            if jmodel.nv != 1:
                raise ConfigurationError(
                    f"joint {name!r} has {jmodel.nv} degrees of freedom; only 1-DOF joints "
                    "can be held at a value"
                )
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ConfigurationError(f"joint {name!r}: value must be a number") from None
            if not math.isfinite(v):
                raise ConfigurationError(f"joint {name!r}: value must be finite, got {v}")
            if name in moving:
                continue
            if is_continuous(jmodel):
                q_ref[jmodel.idx_q : jmodel.idx_q + 2] = (math.cos(v), math.sin(v))
            else:
                q_ref[jmodel.idx_q] = v
        return Robot.from_recipe(*self._recipe(q_ref))

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Configurations drawn uniformly within the joint limits.

        Args:
            rng: the random generator.
            count: number of configurations.

        Returns:
            A ``(count, n)`` array (rad or m).
        """
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        return lo + (hi - lo) * rng.random((count, self.n))

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Project ``q`` onto the joint-limit box."""
        return np.clip(q, self.limits[:, 0], self.limits[:, 1])

    # -- kinematics -----------------------------------------------------------
    def placement(self, q: np.ndarray) -> pin.SE3:
        """World placement of the end-effector frame.

        Args:
            q: one value per moving joint (rad or m).

        Returns:
            The frame's ``pinocchio.SE3`` (translation in the model's length unit).
        """
        pin.framesForwardKinematics(self.model, self._data, self.to_pinocchio(q))
        return self._data.oMf[self.frame_id].copy()

    def joint_placement(self, q: np.ndarray, joint_id: int) -> pin.SE3:
        """World placement of Pinocchio joint ``joint_id`` at ``q`` (0 is the world)."""
        pin.forwardKinematics(self.model, self._data, self.to_pinocchio(q))
        return self._data.oMi[joint_id].copy()

    def base_placement(self, q: np.ndarray) -> pin.SE3:
        """World placement, at ``q``, of the body the first moving joint is attached to."""
        return self.joint_placement(q, self.model.parents[self.joint_ids[0]])

    def jacobian(self, q: np.ndarray, scaled: bool = True) -> np.ndarray:
        """Task Jacobian ``∂x/∂q`` restricted to the task rows.

        Args:
            q: one value per moving joint (rad or m).
            scaled: unit-free (linear rows divided by ``length_scale``,
                prismatic columns multiplied by it) when True; physical units
                (m/rad, m/m, rad/rad, rad/m) when False.

        Returns:
            The ``(m, n)`` Jacobian.
        """
        J6 = frame_jacobian(self.model, self._data, self.to_pinocchio(q), self.frame_id)
        J = J6[self._task_ix]
        return J * self._row_w * self._col_w if scaled else J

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


def check_serialisable(model: pin.Model) -> None:
    """Refuse to serialise a model that Pinocchio cannot rebuild.

    Pinocchio 4.1 writes mimic joints (pickle or text archive) but the model it
    reads back crashes the process when evaluated, so such a robot stays in
    the process that loaded it (and in forked workers, which share memory).

    Raises:
        ConfigurationError: the model has mimic joints.
    """
    if has_mimic_joints(model):
        raise ConfigurationError(
            "a robot with mimic joints cannot be sent to another process or machine "
            "(Pinocchio 4.1 does not read mimic joints back); run it in one process, "
            "or with local --workers where processes fork"
        )


def _unpickle(*recipe: Any) -> Robot:
    return Robot.from_recipe(*recipe)
