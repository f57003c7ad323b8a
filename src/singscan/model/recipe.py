"""Robot recipes: everything needed to rebuild a :class:`~singscan.model.robot.Robot`
in another process or on another machine, without its files.

A recipe is the ``pinocchio.Model`` with its inertias normalised (it pickles,
~20 kB for a UR5 or Panda, and rebuilds in under a millisecond) plus the
arguments that chose the frame, moving joints, limits, task rows, length scale
and held posture.  It travels
inside every distributed task, and, as JSON (the model as Pinocchio's own text
archive, never a pickle), inside shard files so that ``singscan merge`` can
rebuild the robot without trusting executable data.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from singscan.exceptions import OptionError
from singscan.model.robot import Robot, check_serialisable


@dataclass(frozen=True)
class RobotRecipe:
    """The model and build arguments of a robot (see :func:`recipe_of`)."""

    model: pin.Model
    name: str
    source: str
    frame: str
    joints: tuple[str, ...]
    limits: tuple[tuple[float, float], ...]
    task: tuple[str, ...]
    length_scale: float
    q_ref: tuple[float, ...]

    def __getstate__(self) -> dict[str, Any]:
        # A recipe always serves as the sweep's fingerprint; it only refuses to travel.
        check_serialisable(self.model)
        return dict(self.__dict__)

    def build(self) -> Robot:
        """The robot this recipe describes (same Jacobians, limits and posture).

        Returns:
            A new :class:`Robot`; its caches start empty.
        """
        return Robot.from_recipe(
            self.model,
            self.name,
            self.source,
            self.frame,
            self.task,
            self.joints,
            np.array(self.limits, dtype=float),
            self.length_scale,
            np.array(self.q_ref, dtype=float),
        )

    def to_json(self) -> dict[str, Any]:
        """JSON form; the model is Pinocchio's text archive (exact floats)."""
        return {
            "model": self.model.saveToString(),
            "name": self.name,
            "source": self.source,
            "frame": self.frame,
            "joints": list(self.joints),
            "limits": [list(p) for p in self.limits],
            "task": list(self.task),
            "length_scale": self.length_scale,
            "q_ref": list(self.q_ref),
        }

    @classmethod
    def from_json(cls, obj: Any) -> RobotRecipe:
        """Inverse of :meth:`to_json`.

        Raises:
            OptionError: ``obj`` is not a recipe.
        """
        try:
            model = pin.Model()
            model.loadFromString(str(obj["model"]))
            return cls(
                model=model,
                name=str(obj["name"]),
                source=str(obj["source"]),
                frame=str(obj["frame"]),
                joints=tuple(str(j) for j in obj["joints"]),
                limits=tuple((float(a), float(b)) for a, b in obj["limits"]),
                task=tuple(str(t) for t in obj["task"]),
                length_scale=float(obj["length_scale"]),
                q_ref=tuple(float(v) for v in obj["q_ref"]),
            )
        except Exception as exc:  # any malformed field means "not a recipe"
            raise OptionError(f"robot recipe is malformed ({type(exc).__name__})") from None


def recipe_of(robot: Robot) -> RobotRecipe:
    """The recipe of ``robot``: rebuilding it gives the same kinematics.

    Args:
        robot: a loaded robot (its ``q_ref`` may have been changed after loading).

    Returns:
        A frozen :class:`RobotRecipe` (the model's inertias are not kept:
        nothing in singscan depends on them). A robot with mimic joints has
        one too (it fingerprints a sweep in this process), but it cannot be
        pickled (:func:`~singscan.model.robot.check_serialisable`).
    """
    # Kinematics only: inertias (which no analysis reads) are set to one fixed
    # value, so that the same robot always has the same recipe and fingerprint.
    model = pin.Model(robot.model)
    for i in range(len(model.inertias)):
        model.inertias[i] = pin.Inertia.Identity()
    return RobotRecipe(
        model=model,
        name=robot.name,
        source=str(robot.source),
        frame=robot.frame,
        joints=tuple(robot.joints),
        limits=tuple((float(a), float(b)) for a, b in robot.limits),
        task=tuple(robot.task),
        length_scale=float(robot.length_scale),
        q_ref=tuple(float(v) for v in robot.q_ref),
    )


def digest(obj: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of ``obj`` (sorted keys, exact floats)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()
