"""Command-line option values: the CLI's own syntax (``--q -1.57 0.3``,
``--grid 11 21``, ``--fail-on singular,gimbal-lock``) parsed into the values
the library takes.

How the CLI spells a library parameter as a flag is :mod:`singscan.cli.flags`
(:data:`FLAGS` and :func:`error_message` are re-exported here); the options
the commands share are declared in :mod:`singscan.cli.declarations`.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING

import typer

from singscan.cli.flags import COMMAND_FLAGS, FLAGS, error_message  # noqa: F401 (re-exported)
from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from singscan.model.robot import Robot

#: Options that take several values: `--q -1.57 0.3 0` is rewritten to `--q=-1.57,0.3,0`.
MULTI_VALUE = ("--q", "--grid", "--joints")
FAIL_ON = ("singular", "ill-conditioned", "gimbal-lock")
# ASCII digits only: float() also reads "1_0" as 10 and Arabic-Indic digits,
# which on a command line are more likely a mistake than a number.
_NUMBER = re.compile(
    r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(inf|infinity|nan)$", re.I | re.ASCII
)
_INTEGER = re.compile(r"^[-+]?\d+$", re.ASCII)

# Typer's public API exposes BadParameter, not its base UsageError (click's,
# vendored by typer >= 0.20); every command-line usage error derives from it.
USAGE_ERROR: type[Exception] = next(
    c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError"
)


def _numbers(tok: str) -> bool:
    """True for one number or a comma/space-separated list of them (``"-0.4 -2.0"``)."""
    items = [t for t in re.split(r"[\s,]+", tok) if t]
    return bool(items) and all(_NUMBER.match(t) for t in items)


def gather_multi_values(argv: list[str]) -> list[str]:
    """Join the values after a multi-value option into one comma-separated value.

    Values run until the next option (a token starting with ``-`` that is not
    a number, nor a quoted list of numbers), so negative numbers are values,
    not option names.
    """
    result: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in MULTI_VALUE:
            values = []
            i += 1
            while i < len(argv) and not (argv[i].startswith("-") and not _numbers(argv[i])):
                values.append(argv[i])
                i += 1
            result.append(f"{tok}={','.join(values)}")
            continue
        result.append(tok)
        i += 1
    return result


#: Options given once per value (``--xacro-arg a:=1 --xacro-arg b:=2``).
REPEATABLE = frozenset({"--help", "--xacro-arg", "--package-path"})


def refuse_repeated_options(argv: list[str]) -> None:
    """Refuse an option given twice (Click would silently keep the last one).

    Args:
        argv: the arguments, after :func:`gather_multi_values`.

    Raises:
        OptionError: an option appears more than once (before any ``--``).
    """
    seen: set[str] = set()
    for tok in argv:
        if tok == "--":
            break
        if not tok.startswith("--") or _NUMBER.match(tok):
            continue
        name = tok.split("=", 1)[0]
        if name in seen and name not in REPEATABLE:
            raise OptionError(f"{name} is given more than once: give it once")
        seen.add(name)


def refuse_empty_values(argv: list[str]) -> None:
    """Refuse an empty (or blank) argument: ``--checkpoint ""``, ``--scheduler=``.

    Without this check an empty value means "no value" to some options (no
    checkpoint, no scheduler, no ``--fail-on`` condition) and the command runs
    without what was asked for, silently.  No singscan option or argument has
    a meaningful empty value.

    Args:
        argv: the arguments as given (before :func:`gather_multi_values`).

    Raises:
        OptionError: an argument is empty or only white space.
    """
    previous = ""
    for tok in argv:
        if tok == "--":
            break
        if tok.startswith("--") and "=" in tok:
            name, value = tok.split("=", 1)
            if not value.strip() and name not in MULTI_VALUE:
                raise OptionError(f"{name} has an empty value: give one, or leave {name} out")
        elif not tok.strip() and previous not in MULTI_VALUE:  # those say "needs a value"
            if previous.startswith("--") and "=" not in previous:
                raise OptionError(
                    f"{previous} has an empty value: give one, or leave {previous} out"
                )
            raise OptionError("an argument is empty: remove it, or give its value")
        previous = tok


def split_items(text: str, what: str) -> list[str]:
    """The items of a comma- or space-separated option value, none empty.

    Args:
        text: the option value (``--q -1 0.3`` arrives as ``-1,0.3``).
        what: the flag, for the message.

    Returns:
        The items, in order.

    Raises:
        OptionError: no item, or an empty one between commas (``0.3,,1``).
    """
    parts = [p.strip() for p in text.split(",")]
    if len(parts) > 1 and not all(parts):
        raise OptionError(f"{what} has an empty value in {text!r}")
    items = [t for p in parts for t in p.split()]
    if not items:
        raise OptionError(f"{what} needs at least one value")
    return items


def strict_float(text: str | float) -> float:
    """A number as the CLI reads it: ASCII digits, no ``_`` separators.

    Args:
        text: the option value.

    Returns:
        The number (inf and nan included: the library refuses them by name).

    Raises:
        typer.BadParameter: not a number.
    """
    if not isinstance(text, str):  # a default value
        return float(text)
    t = text.strip()
    if not _NUMBER.match(t):
        raise typer.BadParameter(f"{text!r} is not a number")
    return float(t)


def strict_int(text: str | int) -> int:
    """An integer written in ASCII digits (``--seed``; its range is the library's).

    Args:
        text: the option value.

    Returns:
        The integer.

    Raises:
        typer.BadParameter: not an integer.
    """
    if not isinstance(text, str):  # a default value
        return int(text)
    t = text.strip()
    if not _INTEGER.match(t):
        raise typer.BadParameter(f"{text!r} is not an integer")
    return int(t)


def parse_numbers(text: str, what: str) -> list[float]:
    """Comma/space-separated finite numbers.

    Args:
        text: the option value.
        what: the flag, for the message (``--q``).

    Returns:
        The numbers, in the units given.

    Raises:
        OptionError: no value, an empty one, or one not a finite number
            written in ASCII digits (the message names it).
    """
    items = split_items(text, what)
    values = []
    for t in items:
        try:
            if not _NUMBER.match(t):
                raise ValueError(t)
            v = float(t)
        except ValueError:
            raise OptionError(
                f"{what} value {t!r} is not a number"
                + (
                    " (give ROBOT before the option)"
                    if "/" in t or "." in t and not _NUMBER.match(t)
                    else ""
                )
            ) from None
        if not math.isfinite(v):
            raise OptionError(f"{what} value {t!r} is not finite")
        values.append(v)
    return values


def parse_q(text: str, robot: Robot, deg: bool) -> list[float]:
    """``--q``: one value per moving joint.

    Args:
        text: the option value.
        robot: the robot whose moving joints the values are for.
        deg: revolute values are in degrees.

    Returns:
        The configuration in rad (revolute) and the length unit (prismatic).

    Raises:
        OptionError: a value is not a finite number.
        ConfigurationError: the count does not match the moving joints.
    """
    values = parse_numbers(text, "--q")
    if deg:
        import numpy as np

        from singscan._util.units import from_degrees

        head = values[: robot.n]
        values = (
            from_degrees(np.asarray(head), robot.prismatic[: len(head)]).tolist()
            + values[robot.n :]
        )
    return robot.check_q(values).tolist()


def parse_fail_on(text: str | None) -> set[str]:
    """``--fail-on``: conditions among :data:`FAIL_ON`, comma-separated.

    Args:
        text: the option value, or None.

    Returns:
        The conditions (empty without the option).

    Raises:
        OptionError: an unknown condition.
    """
    if not text:
        return set()
    items = {t.strip() for t in text.split(",") if t.strip()}
    bad = sorted(items - set(FAIL_ON))
    if bad:
        raise OptionError(
            f"--fail-on: unknown condition {', '.join(bad)} "
            f"(use {', '.join(FAIL_ON)}, comma-separated)"
        )
    return items


def parse_count(text: str, what: str) -> int:
    """A positive integer option value (``1e6`` is accepted when it is whole).

    Args:
        text: the option value.
        what: the flag, for the message.

    Returns:
        The integer.

    Raises:
        OptionError: not a positive whole number.
    """
    try:
        if not _NUMBER.match(text.strip()):
            raise ValueError(text)
        value = float(text)
    except ValueError:
        raise OptionError(f"{what} must be a positive integer, got {text!r}") from None
    if not math.isfinite(value) or value != int(value) or value <= 0:
        raise OptionError(f"{what} must be a positive integer, got {text!r}")
    return int(value)


def split_names(text: str, what: str = "--joints") -> list[str]:
    """Names given space- or comma-separated (``--joints A B`` arrives as ``A,B``).

    Args:
        text: the option value.
        what: the flag, for the message.

    Returns:
        The names, in order.

    Raises:
        OptionError: no name (``--joints ""``), or an empty one between commas.
    """
    return split_items(text, what)


def parse_grid(text: str | None) -> list[int] | None:
    """``--grid``: one positive integer, or one per joint.

    Args:
        text: the option value, or None.

    Returns:
        The grid counts, or None without the option.

    Raises:
        OptionError: no value, or one not a positive integer.
    """
    if text is None:
        return None
    return [parse_count(t, "--grid") for t in split_items(text, "--grid")]
