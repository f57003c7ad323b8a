"""Option bundles: a group of options several commands share, declared once and
received by a command as one frozen value.

Typer reads a command's options from its signature, one parameter each.  A
parameter whose default is a :class:`Bundle` stands for the bundle's whole group:
:func:`bundled` writes the group's parameters into the signature Typer reads, in
the bundle's order and at the place of the stand-in (so ``--help`` lists them
exactly where the command declared them one by one), and calls the command with
the one value :attr:`Bundle.build` makes of them.  The bundle's value is data
only: what it loads or validates is done by the command, at the point it always
was, so every error comes in the same order.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class Field:
    """One option of a bundle.

    Attributes:
        param: the parameter name Typer sees (its Click name; an argument's shown name).
        annotation: its type, as Typer reads it (``str | None``, ``bool``, …).
        declaration: its ``typer.Option`` / ``typer.Argument``.
        attr: the keyword of :attr:`Bundle.build` it fills (default: ``param``).
    """

    param: str
    annotation: Any
    declaration: Any
    attr: str = ""

    @property
    def keyword(self) -> str:
        """The keyword of the bundle's builder this option fills."""
        return self.attr or self.param


@dataclass(frozen=True)
class Bundle:
    """A group of options and the one value they make.

    Attributes:
        build: called with each field's value by its :attr:`Field.keyword`.
        fields: the options, in the order ``--help`` lists them.
    """

    build: Callable[..., Any]
    fields: tuple[Field, ...]


def bundled(command: F) -> F:
    """The command with every :class:`Bundle` stand-in of its signature unfolded.

    Args:
        command: a function whose parameters' defaults are Typer declarations,
            some of them :class:`Bundle` s.

    Returns:
        A function of the unfolded signature (what Typer reads) that calls
        ``command`` with each bundle's value in the place of its options.

    Raises:
        TypeError: two options of the unfolded signature share a name.
    """
    signature = inspect.signature(command)
    module_globals = command.__globals__
    parameters: list[inspect.Parameter] = []
    bundles: dict[str, Bundle] = {}
    for p in signature.parameters.values():
        if isinstance(p.default, Bundle):
            bundles[p.name] = p.default
            parameters += [
                inspect.Parameter(f.param, p.kind, default=f.declaration, annotation=f.annotation)
                for f in p.default.fields
            ]
        else:
            annotation = p.annotation
            if isinstance(annotation, str):  # ``from __future__ import annotations``
                annotation = eval(annotation, module_globals)  # noqa: S307 (our own source)
            parameters.append(p.replace(annotation=annotation))
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise TypeError(f"{command.__name__}: a bundle repeats an option name in {names}")

    @functools.wraps(command)
    def unfolded(**values: Any) -> Any:
        for name, bundle in bundles.items():
            values[name] = bundle.build(**{f.keyword: values.pop(f.param) for f in bundle.fields})
        return command(**values)

    unfolded.__signature__ = signature.replace(  # type: ignore[attr-defined]
        parameters=parameters, return_annotation=None
    )
    # Not a view of ``command``: its signature is another one, so tools that unwrap (Sphinx
    # reading the defaults from the source) must read this function, not ``command``.
    del unfolded.__wrapped__
    unfolded.__annotations__ = {p.name: p.annotation for p in parameters}
    return unfolded  # type: ignore[return-value]
