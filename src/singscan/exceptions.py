"""Errors singscan raises for bad input.

Every error here is the user's to fix (a wrong file, a wrong number of joint
values, an unknown name...).  The CLI prints ``error: <message>`` on one line
and exits with code 2; Python users can catch :class:`SingscanError`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .limbs import Limb


class SingscanError(Exception):
    """Base class: bad input that singscan refuses with a one-line message."""


class RobotSpecError(SingscanError):
    """A robot could not be loaded: missing file, malformed spec, unknown name."""


class ConfigurationError(SingscanError):
    """A joint configuration is unusable: wrong length, non-numeric or non-finite."""


class OptionError(SingscanError):
    """A command-line or API option is out of its domain (e.g. a non-positive tolerance)."""


class TrajectoryError(SingscanError):
    """A trajectory file is missing, empty, ragged or does not match the robot."""


class MissingExtraError(SingscanError):
    """An optional dependency (an extra such as ``singscan[plot]``) is not installed."""


class LimbChoiceError(RobotSpecError):
    """A robot has several limbs and the request needs one (``frame`` or ``limb``).

    Attributes:
        robot: the robot's name.
        limbs: the :class:`singscan.limbs.Limb` values to choose from.
    """

    def __init__(self, robot: str, limbs: Sequence[Limb]) -> None:
        self.robot = robot
        self.limbs = tuple(limbs)
        listed = ", ".join(f"{lb.name} ({lb.n} joints)" for lb in self.limbs)
        super().__init__(f"{robot} has {len(self.limbs)} limbs, choose one with limb: {listed}")
