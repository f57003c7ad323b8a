"""The per-sample file of a sweep: ``.npz`` arrays (schema ``singscan.sweep-samples/2``)
or ``.csv`` rows.

One module holds the format, its writer and its reader, so that drawing a map
from a saved sweep (:mod:`singscan.plot.draw`) and writing one (``sweep --out``)
cannot drift apart.  The ``.npz`` holds, besides the per-sample arrays of a
sweep run with ``keep_samples``, what a drawing needs: robot metadata, the
swept joints (``axes``) and the refined points of every family (the singular
set itself).  Joint values are in rad (revolute) and the model's length unit
(prismatic); positions in the model's length unit.

Streaming.  ``sweep --out`` hands a :class:`SampleWriter` to the sweep: each
chunk's arrays are appended, as the chunk finishes, to one raw spool file per
array in a private directory next to the target, so memory does not grow with
the sweep.  At the end the class column is filled in (a ``uint8`` code per
sample, ``classification_legend`` naming the codes: classes are known only
once the families are classified), and the ``.npz`` is assembled: a zip whose
members are ``.npy`` files, each written as its header followed by a byte copy
of its spool, uncompressed (``ZIP_STORED``: deflating gigabytes of floats
costs more than the sweep and saves little), ZIP64 where a member needs it.
It is written under a temporary name and renamed into place, so a failed or
interrupted write never leaves a truncated file under the target's name.
``np.load`` reads the result like any ``.npz``; :func:`load_arrays` decodes
the class column back to names.  Version 1 files (classes as strings) still load.
"""

from __future__ import annotations

import csv
import math
import os
import shutil
import tempfile
import weakref
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, TYPE_CHECKING

import numpy as np

from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from singscan.sweep.result import SweepResult

#: The ``schema`` entry of the ``.npz`` files written by ``sweep --out``.
SAMPLES_SCHEMA = "singscan.sweep-samples/2"
#: Older files :func:`load_arrays` still reads (classes stored as strings).
READABLE_SCHEMAS = ("singscan.sweep-samples/1", SAMPLES_SCHEMA)
#: Names of the ``classification`` codes (``classification_legend`` in the file).
CLASS_LEGEND = ("regular", "boundary", "interior", "unclassified")
#: Bytes copied at a time when assembling a file from its spools.
COPY_BLOCK = 1 << 22
#: Samples formatted at a time when writing ``.csv`` rows.
CSV_BLOCK = 65536

#: Arrays a sweep file must hold for drawing (the writer stores more).
REQUIRED = (
    "robot",
    "frame",
    "task",
    "joints",
    "limits",
    "prismatic",
    "method",
    "grid",
    "gimbal_tol",
    "euler",
    "family_q",
    "family_index",
    "family_class",
    "family_label",
    "q",
    "sigma_ratio",
    "condition_number",
    "manipulability",
    "classification",
    "gimbal_lock",
    "abs_det_T",
    "position",
)

#: Columns of the ``.csv`` after the joint values.
CSV_COLUMNS = (
    "x",
    "y",
    "z",
    "sigma_min",
    "condition_number",
    "manipulability",
    "classification",
    "singular",
    "ill_conditioned",
    "gimbal_lock",
)


def _metadata(res: SweepResult) -> dict[str, np.ndarray]:
    """Everything in the file but the per-sample arrays."""
    r = res.robot
    return dict(
        schema=np.array(SAMPLES_SCHEMA),
        robot=np.array(r.name),
        frame=np.array(r.frame),
        task=np.array(list(r.task)),
        joints=np.array(r.joints),
        limits=r.limits,
        prismatic=r.prismatic,
        generic_rank=np.array(res.generic_rank),
        method=np.array(res.plan.method),
        grid=np.array(res.plan.grid, dtype=int),
        axes=np.array(res.plan.axes or range(r.n), dtype=int),
        kappa=np.array(res.settings.kappa),
        gimbal_tol=np.array(res.settings.gimbal_tol),
        euler=np.array(res.settings.euler),
        family_q=np.array([m.q for f in res.families for m in f.members]).reshape(-1, r.n),
        family_index=np.array(
            [k for k, f in enumerate(res.families) for _ in f.members], dtype=int
        ),
        family_class=np.array([c for f in res.families for c in f.classes], dtype=str),
        family_label=np.array([f.label(r) for f in res.families], dtype=str),
        classification_legend=np.array(CLASS_LEGEND),
        # An interrupted sweep's file says so, and how much of the plan it covers.
        partial=np.array(bool(res.partial)),
        samples_planned=np.array(res.plan.total),
    )


def sample_arrays(res: SweepResult) -> dict[str, np.ndarray]:
    """The arrays of a sweep file, from a sweep that kept them in memory.

    Args:
        res: a sweep run with ``SweepSettings(keep_samples=True)``.

    Returns:
        Name → array: the metadata of :data:`REQUIRED` and more, ``family_*``
        arrays for the refined family points, and one entry per per-sample
        array (``q`` in rad / length unit, ``sigma_min`` unit-free,
        ``classification`` as class names, …).

    Raises:
        ValueError: the sweep kept no per-sample arrays.
    """
    if res.per_sample is None:
        raise ValueError(
            "the sweep kept no per-sample arrays: run it with SweepSettings(keep_samples=True)"
        )
    return {**_metadata(res), **res.per_sample}


def class_assignments(res: SweepResult) -> Iterator[tuple[np.ndarray, str]]:
    """``(sample indices, class)`` of the singular samples each classified family
    member represents (every other sample is regular)."""
    for f in res.families:
        for m, kind in zip(f.members, f.classes):
            if m.singular_sample and m.represents is not None:
                yield np.asarray(m.represents), kind


class SampleWriter:
    """A sweep file written as the sweep runs: chunks spooled to disk, the file
    assembled at the end (see the module docstring).

    Args:
        path: the target, ``*.npz`` (arrays) or anything else (``.csv`` rows).

    Raises:
        OptionError: ``path`` is a directory, or no spool directory can be
            made next to it.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise OptionError(f"{{out}}: {path} is a directory, not a file name", parameter="out")
        try:
            self.dir = Path(
                tempfile.mkdtemp(
                    prefix=f".{self.path.name}.", suffix=".spool", dir=self.path.parent
                )
            )
        except OSError as exc:
            raise OptionError(
                f"{{out}}: cannot write {path}: {exc.strerror}", parameter="out"
            ) from None
        # Removed however the run ends (an interrupt, an error, exit).
        self._cleanup = weakref.finalize(self, shutil.rmtree, self.dir, True)
        self.count = 0
        self.layout: dict[str, tuple[np.dtype, tuple[int, ...]]] = {}
        self._files: dict[str, IO[bytes]] = {}

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        """Append one chunk's per-sample arrays (equal lengths, the same names,
        dtypes and trailing shapes every time)."""
        if not self.layout:
            for name, a in arrays.items():
                self.layout[name] = (np.asarray(a).dtype, np.asarray(a).shape[1:])
                self._files[name] = open(self.dir / f"{name}.raw", "wb")
        rows = {len(a) for a in arrays.values()}
        if set(arrays) != set(self.layout) or len(rows) != 1:
            raise ValueError("every chunk must hold the same arrays, of one length")
        for name, a in arrays.items():
            dtype, tail = self.layout[name]
            a = np.ascontiguousarray(a, dtype=dtype)
            if a.shape[1:] != tail:
                raise ValueError(f"{name}: shape {a.shape[1:]} after the first, not {tail}")
            self._files[name].write(a.data.cast("B"))
        # Counted last: rows of a chunk cut short by an interrupt are ignored.
        self.count += rows.pop()

    def close(self) -> None:
        """Drop the spools (the target, if written, stays)."""
        for fh in self._files.values():
            fh.close()
        self._files.clear()
        self._cleanup()

    def finish(self, res: SweepResult, path: str | Path | None = None) -> None:
        """Write the file: the spools, the class of every sample, the metadata.

        Args:
            res: the aggregated sweep the chunks came from (its families give
                the classes).  Nothing is written when no chunk was added.
            path: where to write it (default: the target given at creation).

        Raises:
            OSError: the file cannot be written (disk full, permissions).
        """
        try:
            if not self.layout:
                return
            for fh in self._files.values():
                fh.flush()
            codes = self.dir / "classification.raw"
            with open(codes, "wb") as fh:
                fh.truncate(self.count)  # zeros: regular
            if self.count:
                cls = np.memmap(codes, dtype=np.uint8, mode="r+", shape=(self.count,))
                for index, kind in class_assignments(res):
                    cls[index[index < self.count]] = CLASS_LEGEND.index(kind)
                cls.flush()
                del cls
            members = [
                (name, dtype, (self.count, *tail), self.dir / f"{name}.raw")
                for name, (dtype, tail) in self.layout.items()
            ]
            members.append(("classification", np.dtype(np.uint8), (self.count,), codes))
            tmp = self.dir / "out.tmp"
            if self.path.suffix == ".npz":
                _write_npz(tmp, _metadata(res), members)
            else:
                _write_csv(
                    tmp, list(res.robot.joints), self.count, dict((m[0], m) for m in members)
                )
            os.replace(tmp, self.path if path is None else path)
        finally:
            self.close()


def _write_npz(
    path: Path,
    meta: dict[str, np.ndarray],
    members: list[tuple[str, np.dtype, tuple[int, ...], Path]],
) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name, value in meta.items():
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
        for name, dtype, shape, src in members:
            nbytes = math.prod(shape) * dtype.itemsize
            header = {
                "descr": np.lib.format.dtype_to_descr(dtype),
                "fortran_order": False,
                "shape": shape,
            }
            big = nbytes + 65536 > zipfile.ZIP64_LIMIT
            with zf.open(f"{name}.npy", "w", force_zip64=big) as fh, open(src, "rb") as raw:
                np.lib.format.write_array_header_1_0(fh, header)
                left = nbytes
                while left:
                    block = raw.read(min(COPY_BLOCK, left))
                    if not block:
                        raise OSError(f"spool of {name} ends early")
                    fh.write(block)
                    left -= len(block)


def _blocks(
    members: dict[str, tuple[str, np.dtype, tuple[int, ...], Path]], count: int
) -> Iterator[dict[str, np.ndarray]]:
    """The spooled arrays, :data:`CSV_BLOCK` samples at a time."""
    files = {name: open(m[3], "rb") for name, m in members.items()}
    try:
        for lo in range(0, count, CSV_BLOCK):
            rows = min(CSV_BLOCK, count - lo)
            out = {}
            for name, (_, dtype, shape, _) in members.items():
                width = math.prod(shape[1:])
                a = np.fromfile(files[name], dtype=dtype, count=rows * width)
                out[name] = a.reshape((rows, *shape[1:]))
            yield out
    finally:
        for fh in files.values():
            fh.close()


def _write_csv(
    path: Path,
    joints: list[str],
    count: int,
    members: dict[str, tuple[str, np.dtype, tuple[int, ...], Path]],
) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(joints + list(CSV_COLUMNS))
        for data in _blocks(members, count):
            for k in range(len(data["q"])):
                kappa = data["condition_number"][k]
                w.writerow(
                    [f"{v:.10g}" for v in data["q"][k]]
                    + [f"{v:.10g}" for v in data["position"][k]]
                    + [
                        f"{data['sigma_min'][k]:.10g}",
                        f"{kappa:.10g}" if math.isfinite(kappa) else "",
                        f"{data['manipulability'][k]:.10g}",
                        CLASS_LEGEND[data["classification"][k]],
                        int(data["singular"][k]),
                        int(data["ill_conditioned"][k]),
                        int(data["gimbal_lock"][k]),
                    ]
                )


def write_samples(res: SweepResult, path: str) -> Path | None:
    """Write the per-sample results for users' own plots.

    An interrupted sweep (``res.partial``) is written to ``NAME.partial.EXT``
    (``singscan._util.outputs.partial_path``), never under ``path``: a ``.csv``
    has no room to say it is partial; a ``.npz`` also says so inside
    (``partial``, and ``samples_planned`` beside the samples it holds).

    Args:
        res: a sweep that streamed its samples to a :class:`SampleWriter`
            (``run_sweep(..., sink=SampleWriter(path))``: finished here), or one
            that kept them in memory; nothing is written when it has neither.
        path: ``*.npz`` for the arrays of :func:`sample_arrays` (classes as
            ``uint8`` codes named by ``classification_legend``), anything else
            for ``.csv`` rows (joint values, position, σ_min, κ, w, class, flags;
            κ empty where infinite).

    Returns:
        The file written, or None when there was nothing to write.

    Raises:
        OSError: the file cannot be written.
    """
    from singscan._util.outputs import partial_path

    target = partial_path(path) if res.partial else Path(path)
    sink = res.sample_sink
    if isinstance(sink, SampleWriter) and sink.path == Path(path):
        if not sink.layout:
            sink.close()
            return None
        sink.finish(res, target)
        return target
    if res.per_sample is None:
        return None
    writer = SampleWriter(target)
    writer.add({k: v for k, v in res.per_sample.items() if k != "classification"})
    writer.finish(res)
    return target


def load_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """Read a sweep file written by ``singscan sweep --out FILE.npz`` (``write_samples``).

    Args:
        path: the ``.npz`` file.

    Returns:
        Its arrays by name, as :func:`sweep_arrays` gives them.

    Raises:
        OptionError: ``path`` is not a readable singscan sweep file.
    """
    p = Path(path)
    if p.suffix.lower() != ".npz":
        raise OptionError(
            f"{{path}} takes a sweep file written by `singscan sweep --out "
            f"FILE.npz`, got {str(path)!r}",
            parameter="path",
        )
    if not p.is_file():
        raise OptionError(f"{{path}}: file not found: {path}", parameter="path")
    try:
        with np.load(p, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        # numpy's own message for a non-zip file talks about pickles: not helpful.
        raise OptionError(
            f"{{path}}: {path} is not a readable .npz file", parameter="path"
        ) from None
    if str(data.get("schema", "")) not in READABLE_SCHEMAS:
        raise OptionError(
            f"{{path}}: {path} is not a singscan sweep file (schema {SAMPLES_SCHEMA} expected)",
            parameter="path",
        )
    legend = data.get("classification_legend")
    cls = data.get("classification")
    if legend is not None and cls is not None and cls.dtype.kind in "iu":
        if cls.size and int(cls.max()) >= legend.size:
            raise OptionError(
                f"{{path}}: {path} has class codes outside its legend", parameter="path"
            )
        data["classification"] = legend.astype(str)[cls]
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise OptionError(f"{{path}}: {path} lacks {', '.join(missing)}", parameter="path")
    return data
