"""A singularity report a person can share: one self-contained HTML file.

Built from the ``singscan.sweep/1`` object of a sweep (the JSON contract, so
the page shows exactly what ``sweep --json`` says) and a few pictures drawn
here.  Every image is a PNG embedded as a ``data:`` URI, the style sheet is
inline and there is no script: the file opens offline, from a mail
attachment or a CI artefact, and shows the same thing everywhere.

Contents: robot summary (joints, limits, frame, task, generic rank, length
scale, Lipschitz bound of :mod:`singscan.clearance.distance`), the singular-family
catalogue (equation, class, dependencies, share of samples near it, example
configurations, a joint-plane picture and a workspace picture per family),
conditioning statistics, and the exact command and versions that made it.

Pictures.  Joint plane: ``log10(σ_{r_g}/σ_1)`` on a grid over two joints of
the family (its fixed joint, or the first two it depends on; the next joint
for one-joint families), the others held at the family's example; the
family shows as the dark valley.  Workspace: the end-effector positions of
uniform samples (grey) and of configurations on the family (projected onto
the singular set from perturbations of the example, coloured by class).
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import io
import math
import signal
from dataclasses import dataclass
from typing import Any

import numpy as np

from singscan._util.signals import Interrupted, received
from singscan.classify.analysis import Settings, generic_rank
from singscan.clearance.distance import family_label
from singscan.clearance.radius import lipschitz_bound
from singscan.engines.workers import cores
from singscan.kernels import backend_for, evaluate, jacobians, prepare
from singscan.model.robot import Robot
from singscan.plot.draw import require_matplotlib
from singscan.plot.posture import posture_png
from singscan.report.drawers import Drawers
from singscan.singular_set.projection import SingularSearch, run_steps

#: Grid points per axis of the joint-plane pictures.
PLANE_GRID = 61
#: Perturbed starts projected onto each family for its workspace picture.
FAMILY_POINTS = 60
#: Uniform samples drawn grey in the workspace pictures.
CLOUD = 1500
CLASS_COLOUR = {"boundary": "#c0392b", "interior": "#8e44ad", "unclassified": "#7f8c8d"}


@dataclass(frozen=True)
class FamilyView:
    """One family of the catalogue: its sweep entry, examples and pictures (PNG bytes;
    ``posture`` empty: drawn by :func:`render_html`)."""

    entry: dict[str, Any]
    examples: tuple[np.ndarray, ...]
    plane: bytes
    workspace: bytes
    posture: bytes = b""


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _ratio(robot: Robot, Q: np.ndarray, rg: int, tol: float) -> np.ndarray:
    # The batched kernels (σ within 5e-8 relative, plenty for a colour map), the
    # numpy one named: a picture must not depend on what its process has loaded.
    b = evaluate(robot, Q, rg, tol, backend="numpy")
    s1, s = b.sigma_max, b.sigma_min
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s1 > 0, s / np.where(s1 > 0, s1, 1.0), 0.0)


def _layout(fig: Any, right: float) -> None:
    # Fixed margins for the small fixed-size figures: tight_layout measured
    # every tick label again for each picture (about half of their cost).
    fig.subplots_adjust(left=0.2, right=right, bottom=0.16, top=0.96)


def _plane_axes(robot: Robot, entry: dict[str, Any]) -> tuple[int, int]:
    if entry["fixed"]:
        a = int(entry["fixed"][0]["index"])
    else:
        deps = [robot.joints.index(j) for j in entry["depends_on"] if j in robot.joints]
        if len(deps) >= 2:
            return deps[0], deps[1]
        a = deps[0] if deps else 0
    return a, (a + 1) % robot.n if a + 1 < robot.n else a - 1


def _plane_picture(robot: Robot, entry: dict[str, Any], rg: int, tol: float) -> bytes:
    from matplotlib.figure import Figure

    base = np.asarray(entry["example_q"], dtype=float)
    a, b = _plane_axes(robot, entry)
    ga = np.linspace(float(robot.limits[a, 0]), float(robot.limits[a, 1]), PLANE_GRID)
    gb = np.linspace(float(robot.limits[b, 0]), float(robot.limits[b, 1]), PLANE_GRID)
    A, B = np.meshgrid(ga, gb)
    Q = np.repeat(base[None], A.size, axis=0)
    Q[:, a], Q[:, b] = A.ravel(), B.ravel()
    value = np.log10(np.maximum(_ratio(robot, Q, rg, tol), 1e-3)).reshape(A.shape)
    unit = [("" if robot.prismatic[k] else "°") for k in (a, b)]
    f = [1.0 if robot.prismatic[k] else 180 / math.pi for k in (a, b)]
    fig = Figure(figsize=(3.6, 3.0), dpi=90)
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(ga * f[0], gb * f[1], value, cmap="viridis", vmin=-3, vmax=0)
    ax.plot(base[a] * f[0], base[b] * f[1], "w*", ms=11, mec="k")
    ax.set_xlabel(f"{robot.joints[a]} ({unit[0] or 'm'})", fontsize=8)
    ax.set_ylabel(f"{robot.joints[b]} ({unit[1] or 'm'})", fontsize=8)
    ax.tick_params(labelsize=7)
    fig.colorbar(mesh, ax=ax).set_label("log10 σ_min/σ_max", fontsize=7)
    _layout(fig, 0.84)
    return _png(fig)


def _workspace_picture(
    robot: Robot, cloud: np.ndarray, points: np.ndarray, kind: str, plane: tuple[int, int]
) -> bytes:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2, 3.0), dpi=90)
    ax = fig.add_subplot()
    ax.scatter(cloud[:, plane[0]], cloud[:, plane[1]], s=2, c="0.8", lw=0)
    if len(points):
        ax.scatter(points[:, plane[0]], points[:, plane[1]], s=9, c=CLASS_COLOUR.get(kind, "k"))
    ax.set_aspect("equal", adjustable="datalim")
    names = "xyz"
    ax.set_xlabel(f"{names[plane[0]]} (m)", fontsize=8)
    ax.set_ylabel(f"{names[plane[1]]} (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    _layout(fig, 0.96)
    return _png(fig)


def _projections(robot: Robot, starts: list[np.ndarray], rg: int, tol: float) -> list[Any]:
    """:func:`singscan.clearance.distance.project_to_singular` of every start, the
    searches run in step (:func:`singscan.singular_set.projection.run_steps`: one
    batched round of Jacobians and SVDs per Newton iteration).  Each search follows
    the path it follows alone, so the points are those of one call per start."""
    search = SingularSearch(robot, rg, tol)
    steps = [search.project_steps(robot.check_q(q) / robot.joint_scale) for q in starts]
    xs = run_steps(search, steps)
    return [None if x is None else x * robot.joint_scale for x in xs]


@dataclass(frozen=True)
class _Drawing:
    """What the pictures of a report are drawn from, besides the robot (sent to
    the helpers with each job)."""

    families: list[dict[str, Any]]
    landed: list[Any]  # FAMILY_POINTS projections per family, in family order
    cloud: np.ndarray
    plane: tuple[int, int]
    rg: int
    tol: float


#: A piece of a report's drawing: (what, family index).
_Job = tuple[str, int]
#: The pieces of each family: its points (examples, workspace picture), joint plane, posture.
_KINDS = ("points", "plane", "posture")


def _run_job(robot: Robot, task: tuple[_Drawing, _Job]) -> Any:
    """One piece: ``points`` gives ``(examples, workspace PNG)``, the others a PNG."""
    d, (kind, k) = task
    entry = d.families[k]
    if kind == "plane":
        return _plane_picture(robot, entry, d.rg, d.tol)
    if kind == "posture":
        return _posture(robot, entry)
    base = np.asarray(entry["example_q"], dtype=float)
    examples = [base]
    on_family = [robot.placement(base).translation]
    for qs in d.landed[k * FAMILY_POINTS : (k + 1) * FAMILY_POINTS]:
        if qs is None or np.any(qs != robot.clip(qs)):
            continue
        if family_label(robot, qs, d.rg, d.tol) != entry["label"]:
            continue
        on_family.append(robot.placement(qs).translation)
        if len(examples) < 3 and np.min([np.abs(qs - e).max() for e in examples]) > 0.2:
            examples.append(qs)
    picture = _workspace_picture(
        robot, d.cloud, np.array(on_family), entry["classification"], d.plane
    )
    return tuple(examples), picture


def _draw(robot: Robot, d: _Drawing, jobs: list[_Job], helpers: Drawers | None) -> list[Any]:
    """:func:`_run_job` of every job, in order, shared out among ``helpers``
    (:class:`~singscan.report.drawers.Drawers`; ``None``: helpers started here).

    The pictures and the label tests are most of a report's time, and each
    piece is a function of its job alone, so any process gives the same bytes
    and points.
    """
    own = helpers is None
    drawers = Drawers(robot, min(cores(), len(jobs))).start() if own else helpers
    assert drawers is not None
    try:
        out = drawers.map(_run_job, [(d, job) for job in jobs])
    except ImportError:
        require_matplotlib("singscan report (its pictures)")
        raise
    finally:
        if own:
            drawers.close()
    if drawers.interrupted or received() is not None:
        # An interrupt while the helpers stopped: no page of a stopped drawing.
        raise Interrupted(received() or signal.SIGINT)
    return out


def family_views(
    robot: Robot,
    sweep: dict[str, Any],
    settings: Settings | None = None,
    seed: int = 0,
    helpers: Drawers | None = None,
) -> list[FamilyView]:
    """Examples and pictures of every family of a ``singscan.sweep/1`` object.

    Args:
        robot: the robot the sweep ran on.
        sweep: the sweep's JSON object (``SweepResult.to_json()``).
        settings: tolerances of the projections onto the singular set.
        seed: seed of the perturbations and of the grey sample cloud.
        helpers: drawing helpers started earlier (:class:`~singscan.report.drawers.Drawers`,
            not stopped here); default: helpers started for this call.

    Returns:
        One :class:`FamilyView` per family, in the sweep's order, its posture
        picture drawn.
    """
    if helpers is not None and helpers.robot is not robot:
        raise ValueError("helpers: started for another robot (they draw the one they forked with)")
    settings = settings or Settings()
    rg = generic_rank(robot, settings.tol)
    rng = np.random.default_rng(seed)
    cloud = jacobians(robot, robot.sample(rng, CLOUD))[2]  # positions, batched
    spread = np.ptp(cloud, axis=0)
    plane = (0, 1) if "z" not in robot.task or spread[2] < 1e-9 else (0, 2)
    families = sweep["families"]
    # Every family's perturbed starts, drawn in the order of a loop over the
    # families (nothing else draws from rng meanwhile), projected together.
    starts = [
        robot.clip(
            np.asarray(entry["example_q"], dtype=float)
            + rng.uniform(-0.6, 0.6, robot.n) * robot.joint_scale
        )
        for entry in families
        for _ in range(FAMILY_POINTS)
    ]
    landed = _projections(robot, starts, rg, settings.tol)
    drawing = _Drawing(families, landed, cloud, plane, rg, settings.tol)
    jobs = [(kind, k) for k in range(len(families)) for kind in _KINDS]
    done = iter(_draw(robot, drawing, jobs, helpers))
    views = []
    for entry in families:
        (examples, workspace), plane_png, posture = next(done), next(done), next(done)
        views.append(FamilyView(entry, examples, plane_png, workspace, posture))
    return views


STYLE = """
body{font:14px/1.45 system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:24px auto;
max-width:1180px;color:#222;padding:0 16px}
h1{font-size:22px;margin:0 0 4px} h2{font-size:17px;margin:26px 0 8px;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:6px 0 12px} td,th{border:1px solid #ddd;padding:4px 8px;
text-align:left;vertical-align:top} th{background:#f4f4f4} code{font-size:12px}
.meta{color:#555;font-size:12px} .boundary{color:#c0392b;font-weight:600}
.interior{color:#8e44ad;font-weight:600} .unclassified{color:#7f8c8d}
.fam{display:flex;gap:12px;align-items:flex-start;flex-wrap:wrap} img{border:1px solid #eee}
td.num{text-align:right;font-variant-numeric:tabular-nums}
"""


def _q_text(robot: Robot, q: np.ndarray) -> str:
    return ", ".join(
        f"{v:.3f}" if robot.prismatic[k] else f"{round(math.degrees(v), 1) + 0.0:.1f}°"
        for k, v in enumerate(q)
    )


def _num(x: float | None, digits: int = 4) -> str:
    return "–" if x is None else f"{x:.{digits}g}"


def render_html(
    robot: Robot,
    sweep: dict[str, Any],
    views: list[FamilyView],
    command: str,
    version: str,
    settings: Settings | None = None,
    aspects_section: str = "",
) -> str:
    """The report page (one string, no external resources).

    Args:
        robot: the robot.
        sweep: its ``singscan.sweep/1`` object.
        views: :func:`family_views` of that sweep.
        command: the command line that made the report (shown verbatim).
        version: singscan's version.
        settings: the thresholds used (for the text).
        aspects_section: the aspects section's HTML (:func:`_aspects_section`), or
            ``""`` for none.

    Returns:
        A complete HTML5 document.
    """
    import pinocchio as pin

    settings = settings or Settings()
    e = html.escape
    s = sweep["summary"]
    rg = s["generic_rank"]
    now = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>singscan report: {e(robot.name)}</title>",
        f"<style>{STYLE}</style></head><body>",
        f"<h1>Singularities of {e(robot.name)}</h1>",
        f'<p class="meta">made by <code>{e(command)}</code> · singscan {e(version)} · '
        f"Pinocchio {e(pin.__version__)} · {now}</p>",
        "<h2>Robot</h2><table>",
        f"<tr><th>source</th><td>{e(str(robot.source))}</td></tr>",
        f"<tr><th>frame · task</th><td>{e(robot.frame)} · {e(' '.join(robot.task))}</td></tr>",
        f"<tr><th>moving joints</th><td>{robot.n}</td></tr>",
        f"<tr><th>generic rank</th><td>{rg}</td></tr>",
        f"<tr><th>length scale ℓ</th><td>{robot.length_scale:.4g} "
        "length units per radian</td></tr>",
        f"<tr><th>Lipschitz bound L</th><td>{lipschitz_bound(robot):.4g} "
        "(|Δσ_i| ≤ L‖Δq̃‖: certified radius σ_min/L)</td></tr>",
        "</table>",
    ]
    n_fam = len(views)
    out.append(
        f'<h2 id="families">Singular families ({n_fam})</h2>'
        + (
            "<p>No singular configuration found by the sweep.</p>"
            if not n_fam
            else '<table id="family-table"><tr><th>#</th><th>family (equation)</th>'
            "<th>class</th><th>depends on</th><th>near it</th><th>examples (q)</th></tr>"
        )
    )
    for k, v in enumerate(views, 1):
        f = v.entry
        cls = f["classification"] + (" (mixed)" if f.get("mixed") else "")
        out.append(
            f'<tr><td class="num">{k}</td><td><a href="#family-{k}">{e(f["label"])}</a></td>'
            f'<td class="{e(f["classification"])}">{e(cls)}</td>'
            f"<td>{e(', '.join(f['depends_on']))}</td>"
            f'<td class="num">{100 * f["band_fraction"]:.1f}%</td>'
            f"<td>{'<br>'.join(e(_q_text(robot, q)) for q in v.examples)}</td></tr>"
        )
    if n_fam:
        out.append("</table>")
        out.append(
            "<p class=meta>“near it”: share of sweep samples with σ_min/σ_max below the "
            f"refinement band ({sweep['settings'].get('band', '')}) that refined onto "
            "the family.</p>"
        )
    out.append("<h2>Conditioning statistics</h2><table><tr><th></th>")
    names = ("min", "p1", "p5", "p50", "p95", "p99", "max")
    out.append("".join(f"<th>{n}</th>" for n in names) + "</tr>")
    for key, title in (
        ("sigma_ratio_quantiles", "σ_min/σ_max"),
        ("sigma_min_quantiles", "σ_min"),
        ("condition_number_quantiles", "κ"),
    ):
        q = s.get(key, {})
        out.append(
            f"<tr><th>{title}</th>"
            + "".join(f'<td class="num">{_num(q.get(n))}</td>' for n in names)
            + "</tr>"
        )
    counts = s["counts"]
    out.append("</table><table>")
    for label, value in (
        ("samples", f"{s['samples']:,} ({sweep['settings']['method']})"),
        ("singular samples", f"{s['singular']:,}"),
        ("ill-conditioned (κ > " + f"{settings.kappa:g})", f"{s['ill_conditioned']:,}"),
        ("gimbal lock", f"{s['gimbal_lock']:,}"),
        ("classified", ", ".join(f"{k} {v:,}" for k, v in counts.items())),
    ):
        out.append(f"<tr><th>{e(label)}</th><td>{e(value)}</td></tr>")
    out.append("</table>")
    for k, v in enumerate(views, 1):
        f = v.entry
        out.append(
            f'<h2 id="family-{k}">{k}. {e(f["label"])} '
            f'<span class="{e(f["classification"])}">{e(f["classification"])}</span></h2>'
            '<div class="fam">'
            f'<img src="{_uri(v.plane)}" alt="joint-plane map of family {k}">'
            f'<img src="{_uri(v.workspace)}" alt="workspace picture of family {k}">'
            f'<img src="{_uri(v.posture or _posture(robot, f))}" '
            f'alt="posture of family {k}"></div>'
        )
    out.append(aspects_section)
    out.append(
        "<h2>Method</h2><p>Rank, σ and κ of the unit-free task Jacobian (linear rows "
        "divided by ℓ). Families are groups of sweep samples refined onto σ_min = 0; "
        "boundary/interior by a second-order test and a reachability probe. Pictures: "
        "joint plane through the family's first example (others held), workspace "
        "positions of uniform samples (grey) and of configurations on the family.</p>"
        "</body></html>"
    )
    return "\n".join(out) + "\n"


def _posture(robot: Robot, entry: dict[str, Any]) -> bytes:
    # The arm at the family's example: singscan.plot.posture.
    return posture_png(robot, entry["example_q"], "posture: " + entry["label"])


def _aspects_section(robot: Robot) -> str:
    """The aspects section (:mod:`singscan.aspects.report_section`)."""
    from singscan.aspects.report_section import aspects_html

    return aspects_html(robot)


@dataclass(frozen=True)
class Report:
    """A rendered report: the HTML, its family and sample counts, whether it is partial."""

    html: str
    families: int
    samples: int
    partial: bool


def build_report(
    robot: Robot,
    settings: Settings | None = None,
    samples: int | None = None,
    seed: int = 0,
    command: str = "",
    aspects: bool = False,
) -> Report:
    """Sweep ``robot`` and render its report (what ``singscan report`` writes).

    Args:
        robot: the robot.
        settings: per-configuration thresholds.
        samples: sweep samples (default as ``singscan sweep``: a grid up to 3 joints).
        seed: seed of the sweep and of the pictures.
        command: the command line to show (default: a Python call).
        aspects: add the aspects section (a quick :func:`singscan.aspects.find_aspects`
            of 1000 samples: several seconds on a 6R arm, so off by default).

    Returns:
        The :class:`Report` (never of an interrupted sweep: ``partial`` is false).

    Raises:
        KeyboardInterrupt: Ctrl-C (or SIGTERM under the CLI) stopped the sweep
            or the drawing; no report is made of what was covered.
    """
    from singscan.engines.driver import run_sweep
    from singscan.sampling.plan import make_plan
    from singscan.sweep.result import SweepSettings
    from singscan.version import __version__

    settings = settings or Settings()
    plan = make_plan(robot.limits, None, samples, None, seed)
    # The family classification shared among the cores (the result does not
    # depend on it: singscan.engines.pools.ClassifyPool).
    # The drawing helpers are forked first: they import matplotlib while this
    # process sweeps (singscan.report.drawers).  Whatever the sweep will load
    # (the numba kernels at 3·10⁵ samples) is loaded before they fork, so that a
    # picture's numbers come from the same code in a helper as here.
    prepare(robot, backend_for(settings.backend, plan.total))
    with Drawers(robot) as helpers:
        res = run_sweep(robot, plan, settings, SweepSettings(), classify_workers=cores())
        if res.partial or received() is not None:
            # A report is one artefact: a catalogue and pictures of part of a sweep
            # would look complete (and drawing them would delay the exit).
            raise Interrupted(received() or signal.SIGINT)
        data = res.to_json()
        views = family_views(robot, data, settings, seed, helpers)
    if helpers.interrupted or received() is not None:
        raise Interrupted(received() or signal.SIGINT)
    text = render_html(
        robot,
        data,
        views,
        command or "singscan.report.html.build_report",
        __version__,
        settings,
        _aspects_section(robot) if aspects else "",
    )
    return Report(text, len(views), int(data["summary"]["samples"]), res.partial)
