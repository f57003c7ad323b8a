"""Drawing: singularity maps as PNG or SVG files.

Two maps, both drawn from the per-sample arrays of a sweep — the very dict
:func:`singscan.samples_file.write_samples` stores in ``.npz`` files — so a live
sweep (:func:`sweep_arrays`) and a saved one (:func:`load_arrays`) take one
drawing path (:func:`render`):

* the **joint-plane map** over the two joints of a 2-joint sweep: a heatmap of
  the chosen metric on the sweep's grid (or one marker per sample for random
  and Sobol sweeps), the refined points of every singular family overlaid as
  hollow markers in the colour of their class, and the gimbal-lock set
  (|det T| < gimbal_tol) hatched and outlined;
* the **workspace map**: the end-effector position of every sample (xy, xz or
  yz projection, in metres), coloured by the metric, exactly singular samples
  drawn on top in the colour of their class.  The axes background is left
  where no sample lands: for a grid sweep it is the unreachable region.

Metrics (unit-free Jacobian, see :mod:`singscan.metrics`), all coloured so that
the dark end of the ``viridis`` scale is the singular end:

* ``ratio``: log10(σ_min/σ_max) on [-3, 0] (clipped below: exactly singular
  samples have ratio 0, i.e. -∞ decades);
* ``condition``: log10 κ on [0, 3] (reversed scale; κ = ∞ is clipped above);
* ``manipulability``: w = Π σ_i on [0, max w] (linear, as Yoshikawa draws it).

matplotlib is an optional extra (``pip install 'singscan[plot]'``), imported
only when a map is drawn.  Figures are built with ``matplotlib.figure.Figure``
and rendered by Agg (PNG) or the SVG writer directly: no pyplot, no global
backend switch, no display.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import MissingExtraError, OptionError
from .samples_file import load_arrays, sample_arrays  # noqa: F401 (load_arrays: plot API)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .sweep import SweepResult

METRICS = ("ratio", "manipulability", "condition")
KINDS = ("joint", "workspace", "both")
PROJECTIONS = ("xy", "xz", "yz", "all")
FORMATS = (".png", ".svg")
INSTALL_HINT = "pip install 'singscan[plot]'"

#: Grid points per joint of the joint-plane map: a 2R map (40 401 samples)
#: sweeps and renders in a few seconds, and its cells are about 3 px wide.
DEFAULT_GRID = 201
#: Sobol samples of a workspace map over more than two joints.
DEFAULT_SAMPLES = 20_000
DEFAULT_DPI = 100
#: Figure size (px at DEFAULT_DPI) of one panel, and the width each extra panel adds.
PANEL_SIZE = (700, 580)
EXTRA_PANEL_WIDTH = 520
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


# ---------------------------------------------------------------------------
# The optional dependency
# ---------------------------------------------------------------------------
def require_matplotlib() -> None:
    """Raise :class:`MissingExtraError` (exit code 2 in the CLI) without matplotlib."""
    try:
        import matplotlib  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except ImportError:
        raise MissingExtraError(
            f"drawing maps needs matplotlib, which is not installed: {INSTALL_HINT}"
        ) from None


# ---------------------------------------------------------------------------
# Sweep results as arrays
# ---------------------------------------------------------------------------
def sweep_arrays(res: SweepResult) -> dict[str, np.ndarray]:
    """The arrays ``write_samples`` stores in a ``.npz`` (one definition, in samples_file)."""
    return sample_arrays(res)


def swept(data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The sweep restricted to the joints it varied (a slice of a larger arm):
    q, joints, limits, prismatic and family points keep only those columns."""
    n = data["q"].shape[1]
    axes = data["axes"].astype(int).reshape(-1) if "axes" in data else np.arange(n)
    if len(axes) == n:
        return data
    out = dict(data)
    out["q"] = data["q"][:, axes]
    out["family_q"] = data["family_q"].reshape(-1, n)[:, axes]
    for key in ("joints", "limits", "prismatic"):
        out[key] = data[key][axes]
    return out


# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------
def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` in pixels (``800x600``; ``×`` or ``X`` also accepted)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*(px)?\s*", text)
    if not m:
        raise OptionError(f"--size takes WIDTHxHEIGHT in pixels, such as 800x600; got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (100 <= w <= 10_000 and 100 <= h <= 10_000):
        raise OptionError(f"--size: width and height must be within 100..10000 px, got {w}x{h}")
    return w, h


def check_options(
    out: str | Path | None = None,
    metric: str = "ratio",
    kind: str | None = None,
    projection: str | None = None,
    dpi: float = DEFAULT_DPI,
) -> None:
    """Validate the map file name and drawing options before any work is done."""
    if out is not None:
        if Path(out).suffix.lower() not in FORMATS:
            raise OptionError(f"the map file must end in .png or .svg, got {str(out)!r}")
        if not Path(out).parent.is_dir():
            raise OptionError(f"cannot write {out}: directory {Path(out).parent} does not exist")
    if metric not in METRICS:
        raise OptionError(f"unknown --metric {metric!r} (use {', '.join(METRICS)})")
    if kind is not None and kind not in KINDS:
        raise OptionError(f"unknown --kind {kind!r} (use {', '.join(KINDS)})")
    if projection is not None and projection not in PROJECTIONS:
        raise OptionError(f"unknown --projection {projection!r} (use {', '.join(PROJECTIONS)})")
    if not (isinstance(dpi, (int, float)) and math.isfinite(dpi) and 10 <= dpi <= 1200):
        raise OptionError(f"--dpi must be within 10..1200, got {dpi!r}")


def resolve_kind(kind: str | None, joints: Sequence[str], robot: str) -> list[str]:
    """The panels to draw.  ``None``: both maps when the sweep covers two joints,
    else the workspace alone; an explicit joint map needs exactly two joints."""
    n = len(joints)
    if kind is None:
        return ["joint", "workspace"] if n == 2 else ["workspace"]
    if kind in ("joint", "both") and n != 2:
        raise OptionError(
            f"the joint-plane map covers two joints, and {robot} moves {n} "
            f"({', '.join(joints)}): choose two with --joints A B "
            "(or draw --kind workspace)"
        )
    return {"joint": ["joint"], "workspace": ["workspace"], "both": ["joint", "workspace"]}[kind]


def resolve_projection(projection: str | None, position: np.ndarray) -> list[tuple[int, int]]:
    """Coordinate pairs of the workspace panels.  ``None``: the plane the samples
    lie in when they lie in one normal to an axis (xy for planar arms), else the
    three projections."""
    pairs = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
    if projection is None:
        span = np.ptp(position, axis=0) if len(position) else np.zeros(3)
        flat = np.flatnonzero(span <= 1e-9 * max(float(span.max()), 1e-300))
        if flat.size:
            # z first: a planar arm's positions are flat in z (and maybe more).
            keep = [a for a in range(3) if a != (2 if 2 in flat else int(flat[0]))]
            return [(keep[0], keep[1])]
        return list(pairs.values())
    return list(pairs.values()) if projection == "all" else [pairs[projection]]


# ---------------------------------------------------------------------------
# Colour scales
# ---------------------------------------------------------------------------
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
    """The colour scale of ``metric`` for the samples of ``data``."""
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


# ---------------------------------------------------------------------------
# Panels
# ---------------------------------------------------------------------------
def _text(a: np.ndarray) -> str:
    return str(a.item() if isinstance(a, np.ndarray) and a.ndim == 0 else a)


def _units(data: dict[str, np.ndarray], deg: bool) -> tuple[np.ndarray, list[str]]:
    """Display factor (1 or 180/π) and unit name of each joint."""
    prismatic = data["prismatic"].astype(bool)
    factor = np.where(prismatic, 1.0, 180.0 / math.pi if deg else 1.0)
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
        _text(data["method"]) == "grid"
        and grid.size == data["q"].shape[1]
        and int(np.prod(grid)) == len(data["q"])
    )


def _joint_panel(
    fig: Figure, ax: Axes, data: dict[str, np.ndarray], scale: Scale, deg: bool
) -> tuple[Any, list]:
    """Heatmap over two joints, family points, gimbal-lock set.  Returns the
    colour mappable and the legend handles."""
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
        mappable = ax.imshow(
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
                label=f"gimbal lock ({_text(data['euler'])} Euler angles, "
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

    from .families import spread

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


def _workspace_panel(
    ax: Axes, data: dict[str, np.ndarray], scale: Scale, pair: tuple[int, int], marker_area: float
) -> tuple[Any, list]:
    """End-effector positions coloured by the metric, singular samples on top.
    Returns the colour mappable and the legend handles."""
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


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------
def default_size(panels: int, dpi: float = DEFAULT_DPI) -> tuple[int, int]:
    """Figure size in pixels: one panel, widened by each further panel, scaled by dpi."""
    w = PANEL_SIZE[0] + EXTRA_PANEL_WIDTH * (panels - 1)
    return (int(round(w * dpi / DEFAULT_DPI)), int(round(PANEL_SIZE[1] * dpi / DEFAULT_DPI)))


def title(data: dict[str, np.ndarray]) -> str:
    """``robot · frame · task``, as in the text reports."""
    task = " ".join(str(t) for t in data["task"])
    return f"{_text(data['robot'])} · frame {_text(data['frame'])} · task {task}"


def render(
    data: dict[str, np.ndarray],
    *,
    kind: str | None = None,
    metric: str = "ratio",
    projection: str | None = None,
    deg: bool = False,
    size: tuple[int, int] | None = None,
    dpi: float = DEFAULT_DPI,
) -> Figure:
    """Draw the maps of one sweep (:func:`sweep_arrays` or :func:`load_arrays`).

    ``kind``: ``joint``, ``workspace``, ``both`` or ``None`` (both when the sweep
    covers two joints, else the workspace); ``projection``: ``xy``, ``xz``,
    ``yz``, ``all`` or ``None`` (xy for planar arms, else all); ``deg``: joint
    axes in degrees; ``size``: pixels ``(width, height)`` at ``dpi``.
    """
    require_matplotlib()
    from matplotlib.figure import Figure

    check_options(None, metric, kind, projection, dpi)
    data = swept(data)
    joints = [str(j) for j in data["joints"]]
    panels = resolve_kind(kind, joints, _text(data["robot"]))
    pairs = resolve_projection(projection, data["position"]) if "workspace" in panels else []
    count = (1 if "joint" in panels else 0) + len(pairs)
    width, height = size or default_size(count, dpi)
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, layout="constrained")
    # The joint map is not square like the workspace panels: it gets more width.
    ratios = ([1.3] if "joint" in panels else []) + [1.0] * len(pairs)
    axes = fig.subplots(1, count, squeeze=False, width_ratios=ratios)[0]
    scale = metric_scale(data, metric)
    handles: list = []
    mappable = None
    k = 0
    if "joint" in panels:
        axes[0].set_label("joint")
        mappable, h = _joint_panel(fig, axes[0], data, scale, deg)
        handles += h
        k = 1
    if pairs:
        # Marker area (pt²) from the axes width and the sample count: dense
        # sweeps get fine dots, sparse ones still show.
        box = axes[k].get_window_extent()
        per = 72.0 * box.width / dpi / max(math.sqrt(len(data["q"])), 1.0)
        area = float(np.clip(3.0 * per**2, 0.5, 40.0))
        seen: set[str] = set()
        for pair, ax in zip(pairs, axes[k:]):
            ax.set_label("workspace " + AXIS_NAMES[pair[0]] + AXIS_NAMES[pair[1]])
            m, h = _workspace_panel(ax, data, scale, pair, area)
            mappable = mappable or m
            handles += [x for x in h if x.get_label() not in seen]
            seen |= {x.get_label() for x in h}
    fig.colorbar(mappable, ax=list(axes), label=scale.label, extend=scale.extend, shrink=0.9)
    fig.suptitle(title(data))
    if handles:
        # Long labels (surfaces name their joints) need fewer columns to fit.
        longest = max(len(h.get_label()) for h in handles)
        cols = 1 if longest * 7 * 2 > width else (2 if longest * 7 * 3 > width else 3)
        fig.legend(
            handles=handles,
            loc="outside lower center",
            ncols=min(len(handles), cols),
            frameon=False,
            fontsize="small",
        )
    return fig


def save(fig: Figure, path: str | Path) -> None:
    """Write ``fig`` as PNG or SVG, by suffix, at its own size and dpi.

    An SVG's root ``width``/``height`` are set in px (matplotlib writes pt), so
    that it displays at the requested pixel size; the view box keeps it scalable.
    """
    check_options(path)
    p = Path(path)
    suffix = p.suffix.lower()
    width, height = (int(round(v)) for v in fig.get_size_inches() * fig.dpi)
    try:
        if suffix == ".png":
            fig.savefig(p, dpi=fig.dpi, format="png")
            return
        import io

        buf = io.StringIO()
        # No date in the metadata: the same sweep gives the same file.
        fig.savefig(buf, dpi=fig.dpi, format="svg", metadata={"Date": None})
        text = re.sub(
            r'(<svg[^>]*?)width="[^"]*" height="[^"]*"',
            rf'\1width="{width}px" height="{height}px"',
            buf.getvalue(),
            count=1,
        )
        p.write_text(text)
    except OSError as exc:
        raise OptionError(f"cannot write {path}: {exc.strerror or exc}") from None


def plot_maps(data: dict[str, np.ndarray], path: str | Path, **options: Any) -> Figure:
    """:func:`render` the maps of ``data`` and :func:`save` them to ``path``
    (``.png`` or ``.svg``).  Returns the figure (its axes give the pixel layout)."""
    fig = render(data, **options)
    save(fig, path)
    return fig


def describe(fig: Figure) -> str:
    """``800×620 px: joint, workspace xy`` — what was drawn, for the CLI's message."""
    width, height = (int(round(v)) for v in fig.get_size_inches() * fig.dpi)
    # Panels carry their name as label; the colour bar's is "<colorbar>".
    names = [ax.get_label() for ax in fig.axes if ax.get_label()[:1] not in ("", "<")]
    return f"{width}×{height} px: " + ", ".join(names)
