"""The per-sample file of a sweep: ``.npz`` arrays (schema ``singscan.sweep-samples/1``)
or ``.csv`` rows.

One module holds the format, its writer and its reader, so that drawing a map
from a saved sweep (:mod:`singscan.plot`) and writing one (``sweep --out``)
cannot drift apart.  The ``.npz`` holds, besides the per-sample arrays of a
sweep run with ``keep_samples``, what a drawing needs: robot metadata, the
swept joints (``axes``) and the refined points of every family (the singular
set itself).  Joint values are in rad (revolute) and the model's length unit
(prismatic); positions in the model's length unit.
"""

from __future__ import annotations

import csv
import math
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import OptionError

if TYPE_CHECKING:
    from .sweep import SweepResult

#: The ``schema`` entry of the ``.npz`` files written by ``sweep --out``.
SAMPLES_SCHEMA = "singscan.sweep-samples/1"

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


def sample_arrays(res: SweepResult) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` of ``--out``.

    Args:
        res: a sweep run with ``SweepSettings(keep_samples=True)``.

    Returns:
        Name → array: the metadata of :data:`REQUIRED` and more, ``family_*``
        arrays for the refined family points, and one entry per per-sample
        array (``q`` in rad / length unit, ``sigma_min`` unit-free, …).

    Raises:
        ValueError: the sweep kept no per-sample arrays.
    """
    if res.per_sample is None:
        raise ValueError(
            "the sweep kept no per-sample arrays: run it with SweepSettings(keep_samples=True)"
        )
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
        **res.per_sample,
    )


def write_samples(res: SweepResult, path: str) -> None:
    """Write the per-sample results for users' own plots.

    Args:
        res: a sweep; nothing is written when it kept no per-sample arrays.
        path: ``*.npz`` for the arrays of :func:`sample_arrays`, anything else
            for ``.csv`` rows (joint values, position, σ_min, κ, w, class, flags;
            κ empty where infinite).
    """
    data = res.per_sample
    if data is None:
        return
    if path.endswith(".npz"):
        arrays: dict[str, Any] = sample_arrays(res)
        np.savez_compressed(path, **arrays)
        return
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(res.robot.joints) + list(CSV_COLUMNS))
        for k in range(len(data["q"])):
            kappa = data["condition_number"][k]
            w.writerow(
                [f"{v:.10g}" for v in data["q"][k]]
                + [f"{v:.10g}" for v in data["position"][k]]
                + [
                    f"{data['sigma_min'][k]:.10g}",
                    f"{kappa:.10g}" if math.isfinite(kappa) else "",
                    f"{data['manipulability'][k]:.10g}",
                    data["classification"][k],
                    int(data["singular"][k]),
                    int(data["ill_conditioned"][k]),
                    int(data["gimbal_lock"][k]),
                ]
            )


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
    if str(data.get("schema", "")) != SAMPLES_SCHEMA:
        raise OptionError(
            f"{{path}}: {path} is not a singscan sweep file (schema {SAMPLES_SCHEMA} expected)",
            parameter="path",
        )
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise OptionError(f"{{path}}: {path} lacks {', '.join(missing)}", parameter="path")
    return data
