"""Events of one measure along a path, reduced block by block.

A *dip* is a stretch of path below a threshold; its lowest point is the event
(see :mod:`singscan.path`).  Blocks of checked points arrive one at a time and
share their boundary point, so a dip that reaches the end of a block stays
open until the next block says whether it goes on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .path_result import PathPoint
from .path_search import dips

__all__ = ["Dips"]


class Dips:
    """Events of one measure, block by block: each dip below ``threshold``
    becomes (at most) one event at its lowest point, once it is known to end.

    Consecutive blocks share their boundary point; when it is below the
    threshold, the last dip of one block and the first of the next are one.
    """

    def __init__(
        self,
        threshold: float,
        event: Callable[[float], PathPoint | None],
        events: list[PathPoint],
    ) -> None:
        self.threshold = threshold
        self.event = event
        self.events = events
        self.open: tuple[float, float] | None = None

    def _emit(self, dip: tuple[float, float]) -> None:
        e = self.event(dip[0])
        if e is not None:
            self.events.append(e)

    def add(self, S: np.ndarray, values: np.ndarray, refined: list[tuple[float, float]]) -> None:
        found = dips(S, values, self.threshold, refined)
        if self.open is not None:
            if found and values[0] < self.threshold:
                first = found[0]
                found[0] = first if first[1] < self.open[1] else self.open
            else:
                self._emit(self.open)
            self.open = None
        if found and values[-1] < self.threshold:
            self.open = found.pop()
        for dip in found:
            self._emit(dip)

    def close(self) -> None:
        if self.open is not None:
            self._emit(self.open)
            self.open = None
