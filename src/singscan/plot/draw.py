"""Drawing: singularity maps as PNG or SVG files.

Two maps, both drawn from the per-sample arrays of a sweep — the very dict
:func:`singscan.report.write_samples` stores in ``.npz`` files — so a live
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

The metrics and the panels are drawn by :mod:`singscan.plot.panels`; which panels,
and which sweep to run for them, is planned by :mod:`singscan.plot.plan`
(:func:`plan_maps`, re-exported here).

matplotlib is an optional extra (``pip install 'singscan[plot]'``), imported
only when a map is drawn.  Figures are built with ``matplotlib.figure.Figure``
and rendered by Agg (PNG) or the SVG writer directly: no pyplot, no global
backend switch, no display.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from singscan._util.outputs import atomic_path, check_writable
from singscan.exceptions import MissingExtraError
from singscan.plot.panels import (
    AXIS_NAMES,
    CLASS_COLOURS,
    GIMBAL_COLOUR,
    as_text,
    joint_panel,
    metric_scale,
    workspace_panel,
)
from singscan.plot.plan import (
    DEFAULT_DPI,
    DEFAULT_GRID,
    DEFAULT_SAMPLES,
    EXTRA_PANEL_WIDTH,
    FORMATS,
    METRICS,
    PANEL_SIZE,
    PANELS,
    PROJECTIONS,
    parse_size,
    plan_maps,
    resolve_kind,
    resolve_projection,
    validate_options,
)
from singscan.sweep.samples_file import load_arrays, sample_arrays  # noqa: F401 (load_arrays: plot API)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from singscan.sweep.result import SweepResult

INSTALL_HINT = "pip install 'singscan[plot]'"


# ---------------------------------------------------------------------------
# The optional dependency
# ---------------------------------------------------------------------------
def require_matplotlib(feature: str = "drawing maps", load: bool = True) -> None:
    """Check that the ``plot`` extra is installed, before any work is done.

    Args:
        feature: what needs it, as the error names it (``"singscan report"``).
        load: import it now; ``False`` only looks for the package (for a
            command whose drawing happens in helper processes, which import it
            meanwhile: an install that is found but broken is said when the
            drawing imports it).

    Raises:
        MissingExtraError: matplotlib cannot be imported (exit code 2 in the CLI).
    """
    try:
        if load:
            import matplotlib  # noqa: F401
            import matplotlib.figure  # noqa: F401
        else:
            import importlib.util

            if importlib.util.find_spec("matplotlib") is None:
                raise ImportError("matplotlib")
    except (ImportError, ValueError):  # ValueError: find_spec of a half-imported module
        raise MissingExtraError(
            f"{feature} needs matplotlib (the 'plot' extra), which is not installed: {INSTALL_HINT}"
        ) from None


# ---------------------------------------------------------------------------
# Sweep results as arrays
# ---------------------------------------------------------------------------
def sweep_arrays(res: SweepResult) -> dict[str, np.ndarray]:
    """The per-sample arrays of a sweep, as ``write_samples`` stores them in a ``.npz``.

    Args:
        res: a sweep run with ``SweepSettings(keep_samples=True)``.

    Returns:
        Arrays by name (see :data:`REQUIRED`): joint values ``q`` (rad / length
        unit), ``sigma_ratio``, ``condition_number``, ``manipulability``,
        ``classification``, ``position`` (m), the families' refined points...
    """
    return sample_arrays(res)


def swept(data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The sweep restricted to the joints it varied (a slice of a larger arm).

    Args:
        data: the arrays of a sweep (:func:`sweep_arrays` or :func:`load_arrays`).

    Returns:
        ``data`` with ``q``, ``joints``, ``limits``, ``prismatic`` and the family
        points keeping only the columns of the varied joints.
    """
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
# Figures
# ---------------------------------------------------------------------------
def default_size(panels: int, dpi: float = DEFAULT_DPI) -> tuple[int, int]:
    """The figure size of a map with ``panels`` panels.

    Args:
        panels: the number of panels side by side.
        dpi: pixels per inch; sizes scale with ``dpi / DEFAULT_DPI``.

    Returns:
        ``(width, height)`` in pixels: :data:`PANEL_SIZE`, each further panel
        adding :data:`EXTRA_PANEL_WIDTH`.
    """
    w = PANEL_SIZE[0] + EXTRA_PANEL_WIDTH * (panels - 1)
    return (int(round(w * dpi / DEFAULT_DPI)), int(round(PANEL_SIZE[1] * dpi / DEFAULT_DPI)))


def default_path(data: dict[str, np.ndarray]) -> str:
    """The map file drawn when none is named: ``ROBOTNAME_map.png``.

    Args:
        data: the sweep's arrays (:func:`sweep_arrays` or :func:`load_arrays`).

    Returns:
        The robot's name, characters other than letters, digits, ``.`` and ``-``
        replaced by ``_``, followed by ``_map.png``.
    """
    return re.sub(r"[^\w.-]+", "_", as_text(data["robot"])) + "_map.png"


def title(data: dict[str, np.ndarray]) -> str:
    """The figure title, ``robot · frame · task`` as in the text reports.

    Args:
        data: the arrays of a sweep.

    Returns:
        The title.
    """
    task = " ".join(str(t) for t in data["task"])
    return f"{as_text(data['robot'])} · frame {as_text(data['frame'])} · task {task}"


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

    Args:
        data: the arrays of a sweep.
        kind: ``joint``, ``workspace``, ``both`` or None (both when the sweep
            covers two joints, else the workspace).
        metric: ``ratio`` (log10 σ_min/σ_max), ``manipulability`` (Π σ_i) or
            ``condition`` (log10 κ).
        projection: ``xy``, ``xz``, ``yz``, ``all`` or None (the plane of a
            planar arm, else all three).
        deg: revolute joint axes in degrees (else rad; prismatic in the length unit).
        size: ``(width, height)`` in pixels, or None for :func:`default_size`.
        dpi: pixels per inch (scales the text; the default size too).

    Returns:
        The matplotlib figure (not yet saved: see :func:`save`).

    Raises:
        MissingExtraError: matplotlib is not installed.
        OptionError: an option out of its domain, or a joint map of a sweep
            over other than two joints.
    """
    require_matplotlib()
    from matplotlib.figure import Figure

    validate_options(None, metric, kind, projection, dpi)
    data = swept(data)
    joints = [str(j) for j in data["joints"]]
    panels = resolve_kind(kind, joints, as_text(data["robot"]))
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
        mappable, h = joint_panel(fig, axes[0], data, scale, deg)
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
            m, h = workspace_panel(ax, data, scale, pair, area)
            mappable = mappable or m
            handles += [x for x in h if x.get_label() not in seen]
            seen |= {x.get_label() for x in h}
    assert mappable is not None  # every figure has at least one panel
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

    Args:
        fig: a figure from :func:`render`.
        path: ``.png`` or ``.svg`` file, in an existing directory.

    Raises:
        OptionError: the suffix is neither, or the file cannot be created.
        OutputError: writing it failed (a full disk).
    """
    check_writable(path, "path", FORMATS, ignore_case=True)
    p = Path(path)
    suffix = p.suffix.lower()
    width, height = (int(round(v)) for v in fig.get_size_inches() * fig.dpi)
    # Written under a temporary name and renamed: an interrupted or failed
    # write leaves no image that looks complete.
    with atomic_path(p) as tmp:
        if suffix == ".png":
            fig.savefig(tmp, dpi=fig.dpi, format="png")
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
        tmp.write_text(text)


def plot_maps(data: dict[str, np.ndarray], path: str | Path, **options: Any) -> Figure:
    """:func:`render` the maps of ``data`` and :func:`save` them to ``path``.

    Args:
        data: the arrays of a sweep (:func:`sweep_arrays` or :func:`load_arrays`).
        path: ``.png`` or ``.svg`` file.
        **options: ``kind``, ``metric``, ``projection``, ``deg``, ``size``,
            ``dpi``, as :func:`render` takes them.

    Returns:
        The figure (its axes give the pixel layout).

    Raises:
        MissingExtraError: matplotlib is not installed.
        OptionError: as :func:`render` and :func:`save`.
    """
    fig = render(data, **options)
    save(fig, path)
    return fig


__all__ = [
    "CLASS_COLOURS",
    "DEFAULT_DPI",
    "DEFAULT_GRID",
    "DEFAULT_SAMPLES",
    "default_path",
    "GIMBAL_COLOUR",
    "METRICS",
    "PANELS",
    "PROJECTIONS",
    "describe",
    "load_arrays",
    "parse_size",
    "plan_maps",
    "plot_maps",
    "render",
    "require_matplotlib",
    "resolve_kind",
    "resolve_projection",
    "save",
    "sweep_arrays",
    "validate_options",
]


def describe(fig: Figure) -> str:
    """What was drawn, for the CLI's message.

    Args:
        fig: a figure from :func:`render`.

    Returns:
        Such as ``800×620 px: joint, workspace xy``.
    """
    width, height = (int(round(v)) for v in fig.get_size_inches() * fig.dpi)
    # Panels carry their name as label; the colour bar's is "<colorbar>".
    labels = [str(ax.get_label()) for ax in fig.axes]
    names = [label for label in labels if label[:1] not in ("", "<")]
    return f"{width}×{height} px: " + ", ".join(names)
