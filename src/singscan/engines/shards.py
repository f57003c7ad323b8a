"""Shards: a sweep split into N independent runs, and their merge.

Shard K of N covers the chunks k ≡ K (mod N) of the plan (an interleave, so
every shard gets samples from the whole plan and about the same work).  It
writes a *partial result* (``singscan.partial/1``): the sweep's fingerprint,
the robot's recipe, plan and settings, the tally of its chunks, and
``digest``, the SHA-256 of the canonical JSON of all the rest
(:func:`singscan.model.recipe.digest`), so that a part edited after it was written
(its tally, its shard, its ``partial`` flag) — or corrupted into other valid
JSON — is refused by name instead of merged.
:func:`merge_parts` checks that the parts are the N shards of one sweep — same
fingerprint, each shard once, every chunk covered — and aggregates them into
the result one run would have given (``singscan.sweep/1``).
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from singscan.classify.analysis import Settings, generic_rank
from singscan.classify.reach import ProbeSettings
from singscan.engines.checkpoint import Checkpoint
from singscan.engines.driver import Engine, Progress, run_chunks
from singscan.engines.pools import ClassifyPool
from singscan.exceptions import OptionError
from singscan.model.recipe import RobotRecipe, digest
from singscan.model.robot import Robot, check_serialisable
from singscan.sampling.plan import Plan
from singscan.sweep.aggregation import aggregate
from singscan.sweep.result import SweepResult, SweepSettings
from singscan.sweep.tally import Tally
from singscan.sweep.tasks import SweepTask, make_task

SCHEMA = "singscan.partial/1"


@dataclass(frozen=True)
class Shard:
    """Shard ``index`` of ``count`` (0 ≤ index < count)."""

    index: int
    count: int

    def chunks(self, total: int) -> list[int]:
        """Chunk indices of this shard among ``total`` chunks."""
        return list(range(self.index, total, self.count))

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def parse_shard(text: str) -> Shard:
    """``K/N`` → :class:`Shard`.

    Raises:
        OptionError: not two integers with 0 ≤ K < N.
    """
    # ASCII digits only: int() also reads full-width and other Unicode digits ('０/3').
    m = re.fullmatch(r"\s*([-+]?\d+)\s*/\s*([-+]?\d+)\s*", text, re.ASCII)
    if m is None:
        raise OptionError(f"{{shard}} must be K/N (e.g. 0/4), got {text!r}", parameter="shard")
    k, n = int(m.group(1)), int(m.group(2))
    if not (n >= 1 and 0 <= k < n):
        raise OptionError(f"{{shard}} K/N needs 0 ≤ K < N, got {text!r}", parameter="shard")
    return Shard(k, n)


def part_json(
    task: SweepTask,
    robot_summary: dict[str, Any],
    shard: Shard,
    tally: Tally,
    partial: bool,
    elapsed: float,
) -> dict[str, Any]:
    """The ``singscan.partial/1`` object of one shard's run (``digest`` last)."""
    obj: dict[str, Any] = {
        "schema": SCHEMA,
        **task.describe(),
        "shard": {"index": shard.index, "count": shard.count},
        "partial": partial,
        "chunks_total": task.plan.chunks,
        "elapsed_s": elapsed,
        "robot": robot_summary,
        "recipe": task.recipe.to_json(),
        "plan": asdict(task.plan),
        "settings": asdict(task.settings),
        "sweep": {k: v for k, v in asdict(task.sweep).items() if k != "keep_samples"},
        "generic_rank": task.generic_rank,
        "tally": tally.to_json(),
    }
    obj["digest"] = part_digest(obj)
    return obj


def part_digest(obj: dict[str, Any]) -> str:
    """SHA-256 (hex) of a partial result's canonical JSON, its ``digest`` left out."""
    return digest({k: v for k, v in obj.items() if k != "digest"})


def sweep_shard(
    engine: Engine,
    robot: Robot,
    plan: Plan,
    shard: Shard,
    settings: Settings | None = None,
    sweep: SweepSettings | None = None,
    checkpoint_dir: str | None = None,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Run one shard of a sweep and return its partial result.

    Args:
        engine: where to run the shard's chunks (see :mod:`singscan.engines.driver`).
        robot, plan, settings, sweep: the whole sweep's, as for ``run_sweep``.
        shard: which chunks to cover.
        checkpoint_dir: resume from and write to this checkpoint directory.
        progress: called with (chunks done, chunks of this shard).

    Returns:
        The ``singscan.partial/1`` object (``partial`` true when Ctrl-C stopped it).

    Raises:
        OptionError: per-sample output asked for, or a foreign checkpoint.
    """
    check_serialisable(robot.model)  # the part file carries the recipe to `merge`
    settings = settings or Settings()
    sweep = sweep or SweepSettings()
    if sweep.keep_samples:
        raise OptionError(
            "{shard} writes chunk summaries, not per-sample output: drop {out}/{plot}",
            parameter="shard",
        )
    t0 = time.perf_counter()
    task = make_task(robot, plan, settings, sweep, generic_rank(robot, settings.tol))
    checkpoint = Checkpoint(checkpoint_dir, task) if checkpoint_dir else None
    todo = shard.chunks(plan.chunks)
    tally, partial = run_chunks(robot, task, engine, todo, checkpoint, progress)
    return part_json(task, robot.summary(), shard, tally, partial, time.perf_counter() - t0)


@dataclass(frozen=True)
class Part:
    """A partial result read back (see :func:`read_part`)."""

    path: str
    task: SweepTask
    shard: Shard
    partial: bool
    elapsed: float
    tally: Tally


def read_part(path: str | Path) -> Part:
    """Read and check one partial result.

    Raises:
        OptionError: unreadable, not a partial result, its contents do not
            match its digest (edited or corrupted) or its own fingerprint
            (another singscan version).
    """
    where = str(path)
    try:
        obj = json.loads(Path(path).read_text())
    except OSError as exc:
        raise OptionError(f"cannot read {where}: {exc.strerror}") from None
    except ValueError:
        raise OptionError(f"{where} is not JSON (truncated?)") from None
    if not isinstance(obj, dict) or obj.get("schema") != SCHEMA:
        raise OptionError(f"{where} is not a singscan partial result ({SCHEMA})")
    if obj.get("digest") != part_digest(obj):
        raise OptionError(
            f"{where} does not match its digest: "
            + (
                "it has none (written by another singscan version?)"
                if "digest" not in obj
                else "edited or corrupted since it was written"
            )
            + ": run that shard again"
        )
    try:
        s = obj["settings"]
        settings = Settings(**{**s, "probe": ProbeSettings(**s["probe"])})
        fields: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in obj["plan"].items()
        }
        plan = Plan(**fields)
        sweep = SweepSettings(**obj["sweep"])
        task = SweepTask(
            RobotRecipe.from_json(obj["recipe"]), plan, settings, sweep, int(obj["generic_rank"])
        )
        shard = Shard(int(obj["shard"]["index"]), int(obj["shard"]["count"]))
        tally = Tally.from_json(obj["tally"])
        part = Part(where, task, shard, bool(obj["partial"]), float(obj["elapsed_s"]), tally)
    except (KeyError, TypeError, ValueError, OptionError) as exc:
        raise OptionError(f"{where} is a malformed partial result ({exc})") from None
    if task.fingerprint != obj.get("fingerprint"):
        raise OptionError(
            f"{where} does not match its own fingerprint (edited, or written by "
            "another singscan version)"
        )
    return part


def merge_parts(paths: Sequence[str | Path]) -> SweepResult:
    """Merge the N shards of one sweep into the result of one run.

    Args:
        paths: the partial results, one per shard, in any order.

    Returns:
        The merged sweep (``workers`` = number of shards, ``elapsed`` = their sum).

    Raises:
        OptionError: no parts; a part is unreadable, interrupted, from another
            robot, plan or settings, or with another shard count; a shard is
            missing or given twice.
    """
    if not paths:
        raise OptionError("merge needs at least one partial result")
    parts = [read_part(p) for p in paths]
    first = parts[0]
    seen: dict[int, str] = {}
    for part in parts:
        if part.task.fingerprint != first.task.fingerprint:
            differ = [k for k in part.task.parts if part.task.parts[k] != first.task.parts[k]]
            raise OptionError(
                f"{part.path} is from another sweep than {first.path} "
                f"(different {', '.join(differ) or 'sweep'})"
            )
        if part.shard.count != first.shard.count:
            raise OptionError(
                f"{part.path} is shard {part.shard} but {first.path} is shard {first.shard}"
            )
        if part.shard.index in seen:
            raise OptionError(
                f"shard {part.shard} given twice ({seen[part.shard.index]} and {part.path})"
            )
        seen[part.shard.index] = part.path
        expected = set(part.shard.chunks(part.task.plan.chunks))
        if part.partial or part.tally.chunks != expected:
            raise OptionError(
                f"{part.path} is an interrupted shard {part.shard} "
                f"({len(part.tally.chunks & expected)} of {len(expected)} chunks): run it again"
            )
    missing = [str(k) for k in range(first.shard.count) if k not in seen]
    if missing:
        raise OptionError(
            f"missing shard{'s' if len(missing) > 1 else ''} "
            f"{', '.join(f'{k}/{first.shard.count}' for k in missing)}"
        )
    tally = Tally()
    for part in parts:
        tally.merge(part.tally)
    task = first.task
    robot = task.recipe.build()
    n = first.shard.count
    # As a sweep of n workers: up to n processes share the classification.
    pool = ClassifyPool(n) if n > 1 else None
    return aggregate(robot, task, tally, sum(p.elapsed for p in parts), False, n, pool)
