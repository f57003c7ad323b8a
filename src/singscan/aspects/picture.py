"""The picture of the aspects of a 2- or 3-joint arm: the joint map coloured by aspect,
the singular curves between them.

Two joints span the map (the last two that change a singular value, so a 3R
positioning arm's base joint drops out); a third is held at the representative of
aspect 0.  Each grid point takes the colour of the nearest sample (torus metric)
with the same proven label; that colouring is a picture, not a certificate (the
count rests on the certified joins).  The singular curves are the zero contour of
σ_{r_g} (det J where square), from the batched kernels.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from singscan.aspects.domain import joint_domain
from singscan.aspects.graph import query, tree
from singscan.aspects.result import AspectsResult
from singscan.classify.analysis import generic_rank
from singscan.clearance.radius import invariant_joint
from singscan.exceptions import OptionError
from singscan.kernels import jacobians
from singscan.model.robot import Robot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Grid points per axis.
GRID = 241


def map_joints(robot: Robot) -> tuple[int, int]:
    """The two joints the picture spans."""
    if robot.n not in (2, 3):
        raise OptionError(
            f"{{plot}}: the aspect picture is for arms of 2 or 3 joints "
            f"({robot.name} has {robot.n})",
            parameter="plot",
        )
    keep = [k for k in range(robot.n) if k != invariant_joint(robot)]
    if len(keep) < 2:
        keep = list(range(robot.n))
    return keep[-2], keep[-1]


def aspect_figure(robot: Robot, res: AspectsResult) -> Figure:
    """The figure (matplotlib, the ``plot`` extra) of ``res`` for ``robot``.

    Args:
        robot: the robot the result is of (2 or 3 moving joints).
        res: its :class:`~singscan.aspects.result.AspectsResult` (with its samples).

    Returns:
        The figure.
    """
    from matplotlib.figure import Figure

    i, j = map_joints(robot)
    domain = joint_domain(robot)
    lo, hi = domain.lower * domain.scale, domain.upper * domain.scale
    a = np.linspace(lo[i], hi[i], GRID)
    b = np.linspace(lo[j], hi[j], GRID)
    A, B = np.meshgrid(a, b, indexing="ij")
    base = res.aspects[0].representative if res.aspects else (lo + hi) / 2
    Q = np.repeat(np.asarray(base, dtype=float)[None, :], A.size, axis=0)
    Q[:, i], Q[:, j] = A.ravel(), B.ravel()
    J, _, _ = jacobians(robot, Q)
    rg = generic_rank(robot, res.settings.get("tol", 1e-6))
    if res.square:
        field_ = np.linalg.det(J)
    else:
        field_ = np.linalg.svd(J, compute_uv=False)[:, rg - 1]
    colour = np.full(A.size, np.nan)
    # Colour by the nearest sample of the same det sign (square J), else of any.
    sign_of = {a.index: a.det_sign for a in res.aspects}
    samp_sign = np.array([sign_of.get(int(c), 0) or 0 for c in res.sample_aspect])
    grid_sign = np.sign(field_) if res.square else np.zeros(A.size)
    for sgn in np.unique(grid_sign):
        rows = grid_sign == sgn
        ok = (res.sample_aspect >= 0) & ((samp_sign == sgn) | (not res.square))
        if not ok.any():
            continue
        _, nn = query(
            domain, tree(domain, res.samples[ok] / domain.scale), Q[rows] / domain.scale, 1
        )
        colour[rows] = res.sample_aspect[ok][nn[:, 0]]
    fig = Figure(figsize=(6.4, 5.2), dpi=100)
    ax = fig.add_subplot()
    ax.pcolormesh(a, b, colour.reshape(A.shape).T, cmap="tab10", vmin=0, vmax=9, shading="auto")
    level = 0.0 if res.square else float(np.quantile(field_, 0.01))
    ax.contour(a, b, field_.reshape(A.shape).T, levels=[level], colors="k", linewidths=1.2)
    for asp in res.aspects:
        q = asp.representative
        ax.annotate(
            str(asp.index),
            (q[i], q[j]),
            ha="center",
            va="center",
            fontsize=11,
            bbox={"boxstyle": "circle", "fc": "white", "alpha": 0.8},
        )
    ax.set_xlabel(f"{robot.joints[i]} (rad)")
    ax.set_ylabel(f"{robot.joints[j]} (rad)")
    held = [k for k in range(robot.n) if k not in (i, j)]
    note = "; ".join(f"{robot.joints[k]} = {base[k]:.3g}" for k in held)
    ax.set_title(f"{robot.name}: {res.count} aspects" + (f" ({note})" if note else ""), fontsize=10)
    fig.tight_layout()
    return fig


def write_picture(robot: Robot, res: AspectsResult, path: str | Path) -> None:
    """Draw the aspects of ``res`` to ``path`` (``.png`` or ``.svg``)."""
    from singscan.plot.draw import require_matplotlib, save

    require_matplotlib("singscan aspects --plot")
    save(aspect_figure(robot, res), path)
