"""Errors singscan raises for bad input.

Every error here is the user's to fix (a wrong file, a wrong number of joint
values, an unknown name...).  The CLI prints ``error: <message>`` on one line
and exits with code 2; Python users can catch :class:`SingscanError`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any, Protocol


class _Chain(Protocol):
    """What an error needs of a limb (a :class:`singscan.model.limbs.Limb`): the bottom
    layer names no module above it."""

    @property
    def name(self) -> str: ...

    @property
    def n(self) -> int: ...

    @property
    def frame(self) -> str: ...


_PLACEHOLDER = re.compile(r"\{([A-Za-z_]\w*)\}")


class SingscanError(Exception):
    """Base class: bad input that singscan refuses with a one-line message.

    An error about one argument names it: ``parameter`` is that argument's
    Python name, and the message may write the names of arguments as
    ``{name}`` placeholders.  ``str(error)`` shows them as Python names
    (``band must be in (0, 1)``); a front end renders them its own way with
    :meth:`render` (the CLI shows ``--band must be in (0, 1)``).

    Args:
        message: the one-line message, placeholders ``{name}`` allowed.
        parameter: the Python name of the argument at fault, if one is.
    """

    def __init__(self, message: str, *, parameter: str | None = None) -> None:
        self.template = message
        self.parameter = parameter
        super().__init__(self.render())

    def render(self, names: Mapping[str, str] | None = None) -> str:
        """The message with each ``{name}`` replaced by ``names[name]`` (default: ``name``).

        Args:
            names: how a front end spells each argument, e.g. ``{"band": "--band"}``.

        Returns:
            The one-line message.
        """
        if self.parameter is None:
            return self.template
        spell = names or {}
        return _PLACEHOLDER.sub(lambda m: spell.get(m[1], m[1]), self.template)

    def __reduce__(self) -> tuple[Any, ...]:
        # Errors cross process boundaries (sweep workers): keep the template.
        return (_rebuild, (type(self), self.template, self.parameter))


def _rebuild(cls: type[SingscanError], message: str, parameter: str | None) -> SingscanError:
    return cls(message, parameter=parameter)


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

    Args:
        robot: the robot's name.
        limbs: the :class:`singscan.model.limbs.Limb` values to choose from.
    """

    def __init__(self, robot: str, limbs: Sequence[_Chain]) -> None:
        self.robot = robot
        self.limbs = tuple(limbs)
        listed = ", ".join(f"{lb.name} ({lb.n} joints)" for lb in self.limbs)
        super().__init__(
            f"{robot} has {len(self.limbs)} limbs, choose one with {{limb}}: {listed}",
            parameter="limb",
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.robot, self.limbs))
