"""Robots with several limbs: each limb swept on its own, the results side by side.

A humanoid, a quadruped or a dual-arm robot has one kinematic chain per end
effector (:mod:`singscan.model.limbs`), each with its own joints and singular set.
:func:`sweep_limbs` sweeps them one after the other with the same coverage
options (the same seed gives the same samples per limb) and keeps them
together in a :class:`LimbSweeps`, whose JSON is ``singscan.sweep-limbs/1``:
one ``singscan.sweep/1`` object per limb, with its ``limb`` name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from singscan.classify.analysis import Settings
from singscan.engines.driver import run_sweep
from singscan.model.robot import Robot
from singscan.sampling.plan import make_plan
from singscan.sweep.result import SweepResult, SweepSettings


@dataclass(frozen=True)
class LimbSweeps:
    """The sweeps of the limbs of one robot.

    Attributes:
        name: the robot's name; ``source`` what was loaded.
        limbs: the names of all its limbs, in order.
        results: one sweep per limb done, in the order of ``limbs``; fewer than
            ``limbs`` when the run was interrupted (the last one is then partial).
    """

    name: str
    source: str
    limbs: tuple[str, ...]
    results: tuple[SweepResult, ...]

    @property
    def partial(self) -> bool:
        """Whether some limb was not swept to the end."""
        return len(self.results) < len(self.limbs) or any(r.partial for r in self.results)

    def flags(self) -> set[str]:
        """Conditions met in any limb (for ``--fail-on``)."""
        out: set[str] = set()
        for r in self.results:
            out |= r.flags()
        return out

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.sweep-limbs/1`` object (see ``singscan schema sweep-limbs``)."""
        return {
            "schema": "singscan.sweep-limbs/1",
            "robot": {"name": self.name, "source": self.source, "limbs": list(self.limbs)},
            "partial": self.partial,
            "limbs": [dict(r.to_json(), limb=r.robot.frame) for r in self.results],
        }


def sweep_limbs(
    robots: Sequence[Robot],
    *,
    method: str | None = None,
    samples: int | None = None,
    grid: Sequence[int] | None = None,
    seed: int = 0,
    settings: Settings | None = None,
    sweep: SweepSettings | None = None,
    workers: int | str = 1,
    progress: Callable[[str, int, int], None] | None = None,
) -> LimbSweeps:
    """Sweep every limb with the same coverage options.

    Args:
        robots: one :class:`Robot` per limb (:func:`singscan.model.loading.load_limbs`).
        method, samples, grid, seed: coverage of each limb's joint space, as
            :func:`singscan.sampling.plan.make_plan` takes them.
        settings, sweep: as :func:`singscan.engines.driver.run_sweep` takes them.
        workers: processes, or ``"auto"``: decided for each limb from its own
            plan (:func:`singscan.engines.workers.plan_workers`).
        progress: called with (limb, chunks done, chunks) after each chunk.

    Returns:
        The sweeps; Ctrl-C keeps the limbs done and the partial one.

    Raises:
        OptionError: a coverage option does not fit some limb (checked for all
            limbs before any is swept).
        ValueError: ``robots`` is empty.
    """
    if not robots:
        raise ValueError("robots must hold at least one limb")
    plans = [make_plan(r.limits, method, samples, grid, seed) for r in robots]
    results: list[SweepResult] = []
    for r, plan in zip(robots, plans):
        step = None
        if progress is not None:
            step = _progress_for(progress, r.frame)
        res = run_sweep(r, plan, settings, sweep, workers, progress=step)
        results.append(res)
        if res.partial:
            break
    first = robots[0]
    return LimbSweeps(
        name=first.name,
        source=first.source,
        limbs=tuple(r.frame for r in robots),
        results=tuple(results),
    )


def _progress_for(
    progress: Callable[[str, int, int], None], limb: str
) -> Callable[[int, int], None]:
    return lambda done, total: progress(limb, done, total)
