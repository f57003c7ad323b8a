"""Checkpoints: a directory of finished chunks, so that a re-run resumes.

Layout of ``DIR``:

* ``checkpoint.json`` — the sweep's fingerprint (robot, plan, settings) and a
  readable description; a directory written for another sweep is refused.
* ``chunk-<index>.json`` — one finished chunk: its fingerprint, index and
  tally (see :mod:`singscan.sweep.tally`), and ``digest``, the SHA-256 of the
  canonical JSON of those three (:func:`singscan.model.recipe.digest`); written to a
  temporary file and renamed, so a file is either whole or absent.  A file
  that does not parse, does not match the sweep's fingerprint or its index, or
  whose contents no longer match its digest (edited, or bit rot on a shared
  file system — even into other valid JSON) is recomputed, never trusted.  A
  chunk name taken by something that is not a file (a directory) is refused
  before the sweep starts, since the chunk could not be saved there.  A chunk
  that cannot be saved (disk full) is reported in :attr:`Checkpoint.unsaved`
  and left for the next run to recompute: the sweep itself goes on.

Per-sample arrays (``--out``, ``--plot``) are not kept in checkpoints.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from singscan.exceptions import OptionError
from singscan.model.recipe import digest
from singscan.sweep.result import ChunkResult
from singscan.sweep.tally import Tally
from singscan.sweep.tasks import SweepTask

_log = logging.getLogger(__name__)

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
        #: Chunk files that could not be written, with the reason.
        self.unsaved: list[tuple[Path, str]] = []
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
                self._write(header, self._header())
            except OSError as exc:
                raise OptionError(
                    f"{{checkpoint_dir}} {self.dir}: {exc.strerror}", parameter="checkpoint_dir"
                ) from None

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
        """The finished chunks among ``indices``; unreadable ones are left to recompute.

        Raises:
            OptionError: a chunk's name is taken by a directory (or anything
                but a file): the chunk could be neither read nor saved.
        """
        tally = Tally()
        fp = self.task.fingerprint
        for i in indices:
            p = self.path(i)
            if not p.exists():
                continue
            if not p.is_file():
                raise OptionError(
                    f"{{checkpoint_dir}} {p} is a {'directory' if p.is_dir() else 'special file'}"
                    ", not a chunk file: remove it (the chunk is then recomputed)",
                    parameter="checkpoint_dir",
                )
            try:
                obj = json.loads(p.read_text())
                if obj["fingerprint"] != fp or obj["index"] != i:
                    raise ValueError("another chunk")
                if obj["digest"] != _payload_digest(obj):
                    raise ValueError("edited")
                one = Tally.from_json(obj["tally"])
                if one.chunks != {i}:
                    raise ValueError("another chunk")
            except (OSError, ValueError, KeyError, TypeError):
                self.recomputed += 1
                continue
            tally.merge(one)
        return tally

    def save(self, r: ChunkResult) -> None:
        """Write one finished chunk (atomically).

        A chunk that cannot be written (disk full, permissions changed) is
        added to :attr:`unsaved`, not raised: the sweep's result does not
        depend on it, and a resumed run recomputes the chunk.
        """
        one = Tally()
        one.add(r)
        obj: dict[str, Any] = {
            "fingerprint": self.task.fingerprint,
            "index": r.index,
            "tally": one.to_json(),
        }
        obj["digest"] = _payload_digest(obj)
        path = self.path(r.index)
        try:
            self._write(path, obj)
        except OSError as exc:
            self.unsaved.append((path, exc.strerror or str(exc)))
            if len(self.unsaved) == 1:  # once: a full disk would say it for every chunk
                _log.warning(
                    "warning: checkpoint: cannot save %s (%s); the sweep goes on, and a "
                    "resumed run recomputes the chunks not saved",
                    path,
                    self.unsaved[0][1],
                )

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


def _payload_digest(obj: dict[str, Any]) -> str:
    """SHA-256 of a chunk file's contents but its ``digest`` (canonical JSON)."""
    return digest({k: v for k, v in obj.items() if k != "digest"})


def _unlink_quietly(path: str) -> None:
    """Remove a temporary file if it is still there."""
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
