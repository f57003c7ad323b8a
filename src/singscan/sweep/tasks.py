"""Sweep tasks: pure functions (robot recipe, plan, settings, chunk indices) → chunk results.

A :class:`SweepTask` carries everything a chunk needs, the robot's recipe
included, so any process on any machine can run it and a task re-run after a
worker died gives the same result.  Its :attr:`~SweepTask.fingerprint` names
the robot, plan and settings; checkpoints and shards are checked against it.

Each worker process keeps the robots it built (their compiled kernels take
~0.6 s to prepare) keyed by fingerprint: a memo, so tasks stay pure.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from singscan.classify.analysis import Settings
from singscan.kernels import backend_for, prepare
from singscan.model.recipe import RobotRecipe, digest, recipe_of
from singscan.model.robot import Robot
from singscan.sampling.plan import Plan
from singscan.sweep.chunk import run_chunk
from singscan.sweep.result import ChunkResult, SweepSettings
from singscan.version import __version__

#: Test-only: a directory; a task that finds a file ``kill-once`` there removes
#: it and kills its own process (a worker dying mid-chunk, once).
KILL_HOOK_ENV = "SINGSCAN_TEST_KILL_DIR"
_BUILT: OrderedDict[str, Robot] = OrderedDict()
_KEEP_BUILT = 4


@dataclass(frozen=True)
class SweepTask:
    """What every chunk of one sweep needs.

    Attributes:
        recipe: the robot, as a recipe (see :mod:`singscan.model.recipe`).
        plan: the samples and their chunks.
        settings, sweep: thresholds and sweep treatment.
        generic_rank: the robot's generic rank (computed once by the caller).
    """

    recipe: RobotRecipe
    plan: Plan
    settings: Settings
    sweep: SweepSettings
    generic_rank: int
    parts: dict[str, str] = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        # Keep-samples only changes what is returned, not the result: not fingerprinted.
        sweep = {k: v for k, v in asdict(self.sweep).items() if k != "keep_samples"}
        parts = {
            "robot": digest(self.recipe.to_json()),
            "plan": digest(asdict(self.plan)),
            "settings": digest(
                {
                    "settings": asdict(self.settings),
                    "sweep": sweep,
                    "generic_rank": self.generic_rank,
                    "version": __version__,
                }
            ),
        }
        object.__setattr__(self, "parts", parts)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of robot, plan and settings (hex)."""
        return digest(self.parts)

    def describe(self) -> dict[str, Any]:
        """Fingerprint and its parts, as written into checkpoints and shards."""
        return {
            "fingerprint": self.fingerprint,
            **{f"{k}_digest": v for k, v in self.parts.items()},
        }


def make_task(
    robot: Robot, plan: Plan, settings: Settings, sweep: SweepSettings, generic_rank: int
) -> SweepTask:
    """The task of a sweep of ``robot`` (see :class:`SweepTask`); its backend is
    fixed from the plan's size, as :func:`singscan.engines.driver.run_sweep` fixes it."""
    settings = replace(settings, backend=backend_for(settings.backend, plan.total))
    return SweepTask(recipe_of(robot), plan, settings, sweep, generic_rank)


def remember(task: SweepTask, robot: Robot) -> None:
    """Let this process (and processes forked from it) reuse ``robot`` for ``task``."""
    _BUILT[task.fingerprint] = robot
    while len(_BUILT) > _KEEP_BUILT:
        _BUILT.popitem(last=False)


def robot_for(task: SweepTask) -> Robot:
    """The task's robot, built once per process."""
    key = task.fingerprint
    robot = _BUILT.get(key)
    if robot is None:
        robot = task.recipe.build()
        prepare(robot, backend=task.settings.backend)
        remember(task, robot)
    return robot


def run_task(task: SweepTask, indices: Sequence[int]) -> list[ChunkResult]:
    """Run chunks ``indices`` of the task's plan.

    Args:
        task: the sweep's task.
        indices: chunk indices, each in ``range(task.plan.chunks)``.

    Returns:
        One :class:`ChunkResult` per index, in the order given.
    """
    robot = robot_for(task)
    out = []
    for i in indices:
        _test_kill_hook()
        out.append(run_chunk(robot, task.plan, i, task.settings, task.sweep, task.generic_rank))
    return out


def _test_kill_hook() -> None:
    where = os.environ.get(KILL_HOOK_ENV)
    if not where:
        return
    try:
        os.unlink(os.path.join(where, "kill-once"))
    except FileNotFoundError:
        return
    os._exit(17)
