"""The chain kernel's numpy arithmetic as a straight-line program.

:meth:`ChainKernel.entries <singscan.kernels.chain.ChainKernel.entries>` builds
its result through nested lists and the constant folding of
:mod:`~singscan.kernels.folding`: the same decisions (skip a multiplication by
0 or ±1, fold constants) are taken at every call, and for a small batch they
cost more than the arithmetic itself.  Here the method is run once on symbolic
values that record every array operation it performs; the record, compiled as
a Python function, then performs exactly those operations, in the same order,
on the same operands -- the same numbers, bit for bit, at a fraction of the
per-call cost.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


class _Tape:
    """The recorded statements and a counter for fresh names."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.count = 0

    def emit(self, expr: str) -> Var:
        self.count += 1
        name = f"t{self.count}"
        self.lines.append(f"    {name} = {expr}")
        return Var(self, name)


def _operand(x: Any) -> str:
    if isinstance(x, Var):
        return x.name
    if isinstance(x, float):
        return repr(x)  # round-trips exactly
    raise TypeError(f"unexpected operand {type(x).__name__} in the kernel program")


class Var:
    """A symbolic ``(B,)`` array: each operation appends one statement to the tape.

    In-place updates (``+=``, ``-=``) become new names: the kernel only updates its
    own temporaries in place, so the out-of-place statement computes the same
    values.
    """

    def __init__(self, tape: _Tape, name: str) -> None:
        self.tape, self.name = tape, name

    def _bin(self, op: str, a: Any, b: Any) -> Var:
        return self.tape.emit(f"{_operand(a)} {op} {_operand(b)}")

    def __mul__(self, o: Any) -> Var:
        return self._bin("*", self, o)

    def __rmul__(self, o: Any) -> Var:
        return self._bin("*", o, self)

    def __add__(self, o: Any) -> Var:
        return self._bin("+", self, o)

    def __radd__(self, o: Any) -> Var:
        return self._bin("+", o, self)

    def __sub__(self, o: Any) -> Var:
        return self._bin("-", self, o)

    def __rsub__(self, o: Any) -> Var:
        return self._bin("-", o, self)

    def __iadd__(self, o: Any) -> Var:
        return self.__add__(o)

    def __isub__(self, o: Any) -> Var:
        return self.__sub__(o)

    def __neg__(self) -> Var:
        return self.tape.emit(f"-{self.name}")

    def __getitem__(self, k: Any) -> Var:
        key = list(map(int, k)) if isinstance(k, (list, np.ndarray)) else int(k)
        return self.tape.emit(f"{self.name}[{key!r}]")

    def copy(self) -> Var:
        return self


def _nested(x: Any) -> str:
    if isinstance(x, list):
        return "[" + ", ".join(_nested(v) for v in x) + "]"
    return _operand(x)


def compile_entries(
    entries: Callable[..., tuple[list, list, list]],
    sincos: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> Callable[[np.ndarray], tuple[list, list, list]]:
    """``entries(Qt, trig)`` recorded once and compiled: a function of ``Qt`` alone.

    Args:
        entries: the method, called as ``entries(Qt, trig)`` with ``trig`` the
            sin/cos function it uses.
        sincos: the real sin/cos function, called by the compiled program.

    Returns:
        A function with the result of ``entries(Qt, sincos)`` for any ``Qt``.
    """
    tape = _Tape()
    Qt = Var(tape, "Qt")

    def trig(x: Var) -> tuple[Var, Var]:
        tape.count += 1
        s, c = f"s{tape.count}", f"c{tape.count}"
        tape.lines.append(f"    {s}, {c} = sincos({_operand(x)})")
        return Var(tape, s), Var(tape, c)

    R, p, J = entries(Qt, trig)
    src = "def program(Qt):\n" + "\n".join(tape.lines)
    src += f"\n    return {_nested(R)}, {_nested(p)}, {_nested(J)}\n"
    scope: dict[str, Any] = {"sincos": sincos}
    exec(compile(src, "<chain kernel program>", "exec"), scope)
    program: Callable[[np.ndarray], tuple[list, list, list]] = scope["program"]
    return program
