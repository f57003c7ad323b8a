"""Checkpoints: a directory of finished chunks, so that a re-run resumes.

Layout of ``DIR``:

* ``checkpoint.json`` — the sweep's fingerprint (robot, plan, settings) and a
  readable description; a directory written for another sweep is refused.
* ``chunk-<index>.json`` — one finished chunk: its fingerprint, index and
  tally (see :mod:`singscan.tally`), written to a temporary file and renamed,
  so a file is either whole or absent.  A file that does not parse, or does not
  match, is recomputed, never trusted.

Per-sample arrays (``--out``, ``--plot``) are not kept in checkpoints.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from .exceptions import OptionError
from .sweep_result import ChunkResult
from .tally import Tally
from .tasks import SweepTask

SCHEMA = "singscan.checkpoint/1"
HEADER = "checkpoint.json"


#: How a mismatch reads: "a sweep with another plan", "… with other settings".
_OTHER = {"robot": "another robot", "plan": "another plan", "settings": "other settings"}


class Checkpoint:
    """The checkpoint directory of one sweep.

    Args:
        directory: where the chunk files live (created if missing).
        task: the sweep's task; its fingerprint must match the directory's.

    Raises:
        OptionError: ``directory`` is a file, is not a checkpoint (other files
            and no header), or belongs to another robot, plan or settings.
    """

    def __init__(self, directory: str | os.PathLike[str], task: SweepTask) -> None:
        if task.sweep.keep_samples:
            raise OptionError(
                "{checkpoint_dir} keeps chunk summaries, not per-sample output: "
                "drop {out}/{plot} or {checkpoint_dir}",
                parameter="checkpoint_dir",
            )
        self.dir = Path(directory)
        self.task = task
        self.recomputed = 0
        if self.dir.exists() and not self.dir.is_dir():
            raise OptionError(
                f"{{checkpoint_dir}} {self.dir} is a file, not a directory",
                parameter="checkpoint_dir",
            )
        header = self.dir / HEADER
        if header.is_file():
            self._check(header)
        else:
            if self.dir.is_dir() and any(self.dir.iterdir()):
                raise OptionError(
                    f"{{checkpoint_dir}} {self.dir} is not empty and holds no {HEADER}: "
                    "not a singscan checkpoint",
                    parameter="checkpoint_dir",
                )
            try:
                self.dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OptionError(
                    f"{{checkpoint_dir}} {self.dir}: {exc.strerror}", parameter="checkpoint_dir"
                ) from None
            self._write(header, self._header())

    def _header(self) -> dict[str, Any]:
        t = self.task
        return {
            "schema": SCHEMA,
            **t.describe(),
            "robot": t.recipe.name,
            "plan": asdict(t.plan),
            "settings": asdict(t.settings),
            "sweep": {k: v for k, v in asdict(t.sweep).items() if k != "keep_samples"},
        }

    def _check(self, header: Path) -> None:
        try:
            found = json.loads(header.read_text())
            ok = found["schema"] == SCHEMA
        except (OSError, ValueError, KeyError, TypeError):
            ok = False
        if not ok:
            raise OptionError(
                f"{{checkpoint_dir}} {header} is not a singscan checkpoint header",
                parameter="checkpoint_dir",
            )
        mine = self.task.describe()
        if found.get("fingerprint") == mine["fingerprint"]:
            return
        differ = [
            what
            for what in ("robot", "plan", "settings")
            if found.get(f"{what}_digest") != mine[f"{what}_digest"]
        ]
        raise OptionError(
            f"{{checkpoint_dir}} {self.dir} belongs to a sweep with "
            f"{' and '.join(_OTHER[w] for w in differ) or 'another singscan version'} "
            f"(robot {found.get('robot')!r}): "
            "use another directory, or delete this one to start over",
            parameter="checkpoint_dir",
        )

    def path(self, index: int) -> Path:
        """The file of chunk ``index``."""
        return self.dir / f"chunk-{index:08d}.json"

    def load(self, indices: Iterable[int]) -> Tally:
        """The finished chunks among ``indices``; unreadable ones are left to recompute."""
        tally = Tally()
        fp = self.task.fingerprint
        for i in indices:
            p = self.path(i)
            if not p.exists():
                continue
            try:
                obj = json.loads(p.read_text())
                if obj["fingerprint"] != fp or obj["index"] != i:
                    raise ValueError("another chunk")
                one = Tally.from_json(obj["tally"])
                if one.chunks != {i}:
                    raise ValueError("another chunk")
            except (OSError, ValueError, KeyError, TypeError):
                self.recomputed += 1
                continue
            tally.merge(one)
        return tally

    def save(self, r: ChunkResult) -> None:
        """Write one finished chunk (atomically)."""
        one = Tally()
        one.add(r)
        obj = {"fingerprint": self.task.fingerprint, "index": r.index, "tally": one.to_json()}
        self._write(self.path(r.index), obj)

    def _write(self, path: Path, obj: dict[str, Any]) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(obj, f, allow_nan=False)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            _unlink_quietly(tmp)
            raise


def _unlink_quietly(path: str) -> None:
    """Remove a temporary file if it is still there."""
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
