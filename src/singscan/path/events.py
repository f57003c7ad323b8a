"""Events of one measure along a path, reduced block by block.

A *dip* is a stretch of path below a threshold; its lowest point is the event
(see :mod:`singscan.path.check`).  Blocks of checked points arrive one at a time and
share their boundary point, so a dip that reaches the end of a block stays
open until the next block says whether it goes on.  A dip is analysed while
its block is at hand (an open one is carried with its analysis, since the
waypoints around it may be gone when it ends), and :meth:`Dips.step` changes
nothing until :meth:`Dips.commit`, so that a block given up half-way (an
interrupt) leaves no trace.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from singscan.path.search import dips

__all__ = ["Dip", "Dips"]

#: What an event is to the caller (the walk keeps events to analyse later).
E = TypeVar("E")


@dataclass(frozen=True)
class Dip(Generic[E]):
    """The lowest point of a dip so far: path parameter, value, and its event
    (``None`` when that point is not an event of this measure)."""

    s: float
    value: float
    event: E | None


class Dips(Generic[E]):
    """Events of one measure, block by block: each dip below ``threshold``
    becomes (at most) one event at its lowest point, once it is known to end.

    Consecutive blocks share their boundary point; when it is below the
    threshold, the last dip of one block and the first of the next are one.
    """

    def __init__(self, threshold: float) -> None:
        self.threshold = threshold
        self.open: Dip[E] | None = None

    def step(
        self,
        S: np.ndarray,
        values: np.ndarray,
        refined: list[tuple[float, float]],
        events: Callable[[list[float]], list[E | None]],
    ) -> tuple[list[E], Dip[E] | None]:
        """The events a block ends and the dip it leaves open (state unchanged).

        Args:
            S: the block's checked path parameters (its first is the previous block's last).
            values: the measure at ``S``.
            refined: searched minima ``(s, value)`` between the checked points.
            events: the event (or ``None``) at each of some path parameters of
                this block, analysed together (one batch per block).

        Returns:
            The events of the dips that end in this block, and the dip still
            open at its end (to :meth:`commit`).
        """
        found: list[Dip[E] | tuple[float, float]] = list(dips(S, values, self.threshold, refined))
        ended: list[Dip[E] | tuple[float, float]] = []
        if self.open is not None:
            if found and values[0] < self.threshold:
                first = found[0]
                if isinstance(first, tuple) and not first[1] < self.open.value:
                    found[0] = self.open
            else:
                ended.append(self.open)
        left = found.pop() if found and values[-1] < self.threshold else None
        ended += found

        todo = [d for d in [*ended, left] if isinstance(d, tuple)]
        made = dict(zip(map(id, todo), events([d[0] for d in todo]) if todo else []))

        def analysed(d: Dip[E] | tuple[float, float]) -> Dip[E]:
            return d if isinstance(d, Dip) else Dip(d[0], d[1], made[id(d)])

        out = [e for e in (analysed(d).event for d in ended) if e is not None]
        return out, None if left is None else analysed(left)

    def commit(self, left: Dip[E] | None) -> None:
        """Take the open dip a :meth:`step` returned."""
        self.open = left

    def close(self) -> list[E]:
        """The event of the dip still open at the end of the path (analysed already;
        the state is unchanged, so the path's result can be asked for again)."""
        return [] if self.open is None or self.open.event is None else [self.open.event]
