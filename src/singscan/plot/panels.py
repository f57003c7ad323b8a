"""Panels of the singularity maps: colour scales and the joint-plane and workspace axes.

Metrics (unit-free Jacobian, see :mod:`singscan.measures.metrics`), all coloured so that
the dark end of the ``viridis`` scale is the singular end:

* ``ratio``: log10(σ_min/σ_max) on [-3, 0] (clipped below: exactly singular
  samples have ratio 0, i.e. -∞ decades);
* ``condition``: log10 κ on [0, 3] (reversed scale; κ = ∞ is clipped above);
* ``manipulability``: w = Π σ_i on [0, max w] (linear, as Yoshikawa draws it).

Each panel function draws into one matplotlib ``Axes`` from the per-sample
arrays of a sweep (see :mod:`singscan.plot.draw`); matplotlib is imported inside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from singscan._util.units import degree_factor

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Colour floor of log10(σ_min/σ_max) and ceiling of log10 κ, in decades.  Three
#: decades: the default --kappa (100) sits two thirds down the scale, and
#: beyond κ = 1000 undamped pseudoinverse IK is long unusable anyway.
RATIO_DECADES = 3.0
#: Hollow markers drawn per singular family on the joint map, at most: enough
#: to trace a curve, few enough that the heatmap under it stays visible.
MARKERS_PER_FAMILY = 40
CMAP = "viridis"
CLASS_COLOURS = {
    "boundary": "#e41a1c",
    "interior": "#ff3df5",
    "unclassified": "#9a9a9a",
    "regular": "#9a9a9a",
}
GIMBAL_COLOUR = "#ff8c00"
#: Workspace background: where no sample lands (unreachable, for a grid sweep).
BACKGROUND = "#e6e6e6"
AXIS_NAMES = "xyz"


@dataclass(frozen=True)
class Scale:
    """Per-sample values in colour units, the range they are clipped to, and
    the colour map (``viridis`` or reversed: the dark end is the singular end)."""

    values: np.ndarray
    vmin: float
    vmax: float
    cmap: str
    label: str
    extend: str

    def singular_end(self) -> np.ndarray:
        """Position of each value on the scale: 0 at the singular end, 1 at the other."""
        t = (np.clip(self.values, self.vmin, self.vmax) - self.vmin) / (self.vmax - self.vmin)
        return 1.0 - t if self.cmap.endswith("_r") else t


def metric_scale(data: dict[str, np.ndarray], metric: str) -> Scale:
    """The colour scale of ``metric`` for the samples of ``data``.

    Args:
        data: the arrays of a sweep (``sigma_ratio``, ``condition_number``,
            ``manipulability`` per sample; unit-free).
        metric: ``ratio``, ``condition`` or ``manipulability``.

    Returns:
        The :class:`Scale`: log10(σ_min/σ_max) on [-3, 0], log10 κ on [0, 3]
        (reversed), or w = Π σ_i on [0, max w].
    """
    if metric == "ratio":
        with np.errstate(divide="ignore"):
            v = np.log10(np.maximum(data["sigma_ratio"].astype(float), 1e-300))
        return Scale(
            np.maximum(v, -RATIO_DECADES - 1),
            -RATIO_DECADES,
            0.0,
            CMAP,
            r"$\log_{10}(\sigma_{\min}/\sigma_{\max})$",
            "min",
        )
    if metric == "condition":
        kappa = data["condition_number"].astype(float)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.log10(np.where(np.isfinite(kappa), kappa, 1e300))
        return Scale(
            np.minimum(v, RATIO_DECADES + 1),
            0.0,
            RATIO_DECADES,
            CMAP + "_r",
            r"$\log_{10}\,\kappa$  (condition number $\sigma_{\max}/\sigma_{\min}$)",
            "max",
        )
    w = data["manipulability"].astype(float)
    top = float(np.max(w)) if w.size and np.max(w) > 0 else 1.0
    return Scale(w, 0.0, top, CMAP, r"manipulability $w = \Pi_i\,\sigma_i$  (unit-free)", "neither")


def as_text(a: np.ndarray) -> str:
    """A scalar array (as ``.npz`` files hold strings) or value as text."""
    return str(a.item() if isinstance(a, np.ndarray) and a.ndim == 0 else a)


def _units(data: dict[str, np.ndarray], deg: bool) -> tuple[np.ndarray, list[str]]:
    """Display factor (1 or 180/π) and unit name of each joint."""
    prismatic = data["prismatic"].astype(bool)
    factor = degree_factor(prismatic, deg)
    units = ["m" if p else ("deg" if deg else "rad") for p in prismatic]
    return factor, units


def _pi_ticks(axis: Any, lo: float, hi: float, deg: bool) -> None:
    """Ticks at multiples of π/2 (or 90°) on wide revolute ranges: the values
    singular sets take (θ = 0, ±π/2, ±π) then fall on ticks."""
    from matplotlib.ticker import FuncFormatter, MultipleLocator

    step = 90.0 if deg else math.pi / 2
    if not (2 <= (hi - lo) / step <= 8):
        return
    axis.set_major_locator(MultipleLocator(step))
    if deg:
        return
    names = {0: "0", 1: "π/2", 2: "π", 3: "3π/2", 4: "2π"}

    def fmt(x: float, _pos: int) -> str:
        k = int(round(x / step))
        return ("−" if k < 0 else "") + names.get(abs(k), f"{abs(k)}π/2")

    axis.set_major_formatter(FuncFormatter(fmt))


def _is_full_grid(data: dict[str, np.ndarray]) -> bool:
    grid = data["grid"].reshape(-1)
    return (
        as_text(data["method"]) == "grid"
        and grid.size == data["q"].shape[1]
        and int(np.prod(grid)) == len(data["q"])
    )


def joint_panel(
    fig: Figure, ax: Axes, data: dict[str, np.ndarray], scale: Scale, deg: bool
) -> tuple[Any, list]:
    """Draw the joint-plane panel: heatmap, family points, gimbal-lock set.

    Args:
        fig: the figure (its dpi sizes the markers of random/Sobol samples).
        ax: the axes to draw into.
        data: the arrays of a two-joint sweep.
        scale: the colour scale (:func:`metric_scale`).
        deg: revolute joint axes in degrees (else rad).

    Returns:
        The colour mappable (for the colour bar) and the legend handles.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    factor, units = _units(data, deg)
    joints = [str(j) for j in data["joints"]]
    lim = data["limits"].astype(float) * factor[:, None]
    Q = data["q"].astype(float) * factor
    handles: list = []
    if _is_full_grid(data):
        g0, g1 = (int(c) for c in data["grid"].reshape(-1))
        # Grid order is C order (joint 1 slowest): rows of the transposed image are joint 2.
        img = scale.values.reshape(g0, g1).T
        h0 = (lim[0, 1] - lim[0, 0]) / max(g0 - 1, 1)
        h1 = (lim[1, 1] - lim[1, 0]) / max(g1 - 1, 1)
        # Cells are centred on the samples; the axes show the joint range itself.
        mappable: Any = ax.imshow(
            img,
            origin="lower",
            aspect="auto",
            interpolation="nearest",
            cmap=scale.cmap,
            vmin=scale.vmin,
            vmax=scale.vmax,
            extent=(lim[0, 0] - h0 / 2, lim[0, 1] + h0 / 2, lim[1, 0] - h1 / 2, lim[1, 1] + h1 / 2),
        )
        locked = data["gimbal_lock"].astype(bool)
        if locked.any() and g0 > 1 and g1 > 1:
            X = Q[:, 0].reshape(g0, g1).T
            Y = Q[:, 1].reshape(g0, g1).T
            D = data["abs_det_T"].astype(float).reshape(g0, g1).T
            tol = float(data["gimbal_tol"])
            import matplotlib

            with matplotlib.rc_context({"hatch.color": GIMBAL_COLOUR, "hatch.linewidth": 1.0}):
                ax.contourf(X, Y, D, levels=[-1.0, tol], colors="none", hatches=["////"])
            ax.contour(X, Y, D, levels=[tol], colors=GIMBAL_COLOUR, linewidths=1.2)
    else:
        # Random and Sobol samples: one square marker per sample, about a cell wide.
        side = 72.0 * ax.get_window_extent().width / fig.dpi / max(math.sqrt(len(Q)), 1.0)
        order = np.argsort(-scale.singular_end(), kind="stable")
        mappable = ax.scatter(
            Q[order, 0],
            Q[order, 1],
            c=scale.values[order],
            s=side**2,
            marker="s",
            linewidths=0,
            cmap=scale.cmap,
            vmin=scale.vmin,
            vmax=scale.vmax,
            rasterized=True,
        )
        locked = data["gimbal_lock"].astype(bool)
        if locked.any():
            ax.scatter(
                Q[locked, 0],
                Q[locked, 1],
                s=6,
                marker="x",
                color=GIMBAL_COLOUR,
                linewidths=0.6,
                rasterized=True,
            )
    if data["gimbal_lock"].astype(bool).any():
        handles.append(
            Patch(
                facecolor="none",
                edgecolor=GIMBAL_COLOUR,
                hatch="////",
                label=f"gimbal lock ({as_text(data['euler'])} Euler angles, "
                f"|det T| < {float(data['gimbal_tol']):g})",
            )
        )
    families = _family_markers(ax, data, factor, lim)
    handles += families or [Line2D([], [], linestyle="none", label="no singular family found")]
    ax.set_xlim(lim[0, 0], lim[0, 1])
    ax.set_ylim(lim[1, 0], lim[1, 1])
    for k, axis in enumerate((ax.xaxis, ax.yaxis)):
        if not data["prismatic"][k]:
            _pi_ticks(axis, lim[k, 0], lim[k, 1], deg)
    ax.set_xlabel(f"{joints[0]} ({units[0]})")
    ax.set_ylabel(f"{joints[1]} ({units[1]})")
    ax.set_title("joint plane: singular families")
    return mappable, handles


def _family_markers(
    ax: Axes, data: dict[str, np.ndarray], factor: np.ndarray, lim: np.ndarray
) -> list:
    """Hollow markers on the refined points of each family, coloured by class
    and thinned to cover each family evenly (farthest-point order)."""
    from matplotlib.lines import Line2D

    from singscan.singular_set.families import spread

    FQ = data["family_q"].astype(float).reshape(-1, len(factor)) * factor
    fam_index = data["family_index"].astype(int)
    fam_class = data["family_class"].astype(str)
    span = np.maximum(lim[:, 1] - lim[:, 0], 1e-12)
    handles = []
    for k, label in enumerate(str(x) for x in data["family_label"]):
        members = np.flatnonzero(fam_index == k)
        if members.size == 0:
            continue
        # Thinned in axes proportions, so a family is covered as the eye sees it.
        picks = members[spread(FQ[members] / span, MARKERS_PER_FAMILY)]
        for kind in ("boundary", "interior", "unclassified", "regular"):
            sel = picks[fam_class[picks] == kind]
            if not sel.size:
                continue
            colour = CLASS_COLOURS[kind]
            # clip_on=False: families on the range ends (θ = ±π) stay visible.
            ax.scatter(
                FQ[sel, 0],
                FQ[sel, 1],
                s=30,
                facecolors="none",
                edgecolors=colour,
                linewidths=1.3,
                clip_on=False,
                zorder=3,
            )
            handles.append(
                Line2D(
                    [],
                    [],
                    linestyle="none",
                    marker="o",
                    markersize=6,
                    markerfacecolor="none",
                    markeredgecolor=colour,
                    markeredgewidth=1.3,
                    label=f"{label.replace('surface depending on', 'surface in')}: {kind}",
                )
            )
    return handles


def workspace_panel(
    ax: Axes, data: dict[str, np.ndarray], scale: Scale, pair: tuple[int, int], marker_area: float
) -> tuple[Any, list]:
    """Draw one workspace panel: end-effector positions coloured by the metric,
    singular samples on top.

    Args:
        ax: the axes to draw into.
        data: the arrays of a sweep (``position`` in m).
        scale: the colour scale (:func:`metric_scale`).
        pair: the two coordinates shown (0, 1, 2 for x, y, z).
        marker_area: marker area in pt².

    Returns:
        The colour mappable (for the colour bar) and the legend handles.
    """
    from matplotlib.lines import Line2D

    a, b = pair
    P = data["position"].astype(float)
    # Most singular last: where configurations overlap in the projection, the
    # picture shows the worst one, so no singular sample is hidden.
    order = np.argsort(-scale.singular_end(), kind="stable")
    # Not antialiased: tens of thousands of blended dot edges would triple the PNG.
    mappable = ax.scatter(
        P[order, a],
        P[order, b],
        c=scale.values[order],
        s=marker_area,
        marker="o",
        linewidths=0,
        cmap=scale.cmap,
        vmin=scale.vmin,
        vmax=scale.vmax,
        rasterized=True,
        antialiased=False,
    )
    handles = []
    cls = data["classification"].astype(str)
    for kind in ("boundary", "interior"):
        sel = cls == kind
        if sel.any():
            colour = CLASS_COLOURS[kind]
            ax.scatter(
                P[sel, a],
                P[sel, b],
                s=max(2.0 * marker_area, 6.0),
                marker="o",
                linewidths=0,
                color=colour,
                rasterized=True,
                zorder=3,
                antialiased=False,
            )
            handles.append(
                Line2D(
                    [],
                    [],
                    linestyle="none",
                    marker="o",
                    markersize=5,
                    color=colour,
                    label=f"{kind} singular samples",
                )
            )
    ax.set_facecolor(BACKGROUND)
    _square_limits(ax, P[:, [a, b]])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{AXIS_NAMES[a]} (m)")
    ax.set_ylabel(f"{AXIS_NAMES[b]} (m)")
    ax.set_title(f"workspace ({AXIS_NAMES[a]}{AXIS_NAMES[b]})")
    return mappable, handles


def _square_limits(ax: Axes, P: np.ndarray) -> None:
    """Equal, square limits around the samples with a 5 % margin."""
    if not len(P):
        return
    lo, hi = P.min(axis=0), P.max(axis=0)
    centre = (lo + hi) / 2
    half = 0.525 * max(float((hi - lo).max()), 1e-9)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
