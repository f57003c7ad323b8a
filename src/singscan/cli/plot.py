"""``singscan plot`` (singularity maps) and ``singscan report`` (the HTML report)."""

from __future__ import annotations

import sys

import typer

import singscan._util.signals as signals
import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import ChainOptions, RobotSource, SettingsOptions, say
from singscan.cli.options import parse_count, parse_grid, parse_q, split_names
from singscan.exceptions import OptionError


@bundled
def plot_command(
    source: RobotSource = opt.SOURCE,
    joints: str | None = opt.PlotJointsOpt,
    q: str | None = opt.HeldQOpt,
    grid: str | None = opt.PlotGridOpt,
    samples: str | None = opt.PlotSamplesOpt,
    metric: str = opt.MetricOpt,
    kind: str | None = opt.KindOpt,
    projection: str | None = opt.ProjectionOpt,
    deg: bool = opt.PlotDegOpt,
    out_file: str | None = opt.PlotOutOpt,
    size: str | None = opt.SizeOpt,
    dpi: float = opt.DpiOpt,
    from_file: str | None = opt.FromOpt,
    chain: ChainOptions = opt.chain(torso=False, joints=False),
    tolerances: SettingsOptions = opt.SETTINGS,
) -> None:
    """Draw singularity maps (PNG or SVG): joint plane and workspace, from a sweep."""
    import singscan.plot.draw as plot
    from singscan._util.outputs import partial_path

    plot.require_matplotlib("singscan plot")
    if kind == "posture":
        return _plot_posture(source, chain, q, deg, out_file)
    plot.validate_options(out_file, metric, kind, projection, dpi)
    pixels = plot.parse_size(size) if size is not None else None
    if from_file is not None:
        given = [
            name
            for name, value in (
                ("ROBOT", source.robot),
                ("--joints", joints),
                ("--q", q),
                ("--grid", grid),
                ("--samples", samples),
                ("--frame", chain.frame),
                ("--limb", chain.limb),
                ("--task", chain.task),
                ("--length-scale", chain.length_scale),
            )
            if value is not None
        ]
        if given:
            raise OptionError(
                f"--from draws a saved sweep, and {', '.join(given)} would "
                "choose a new one: give one or the other"
            )
        data = plot.load_arrays(from_file)
        partial = False
    else:
        from singscan.engines.driver import run_sweep
        from singscan.sweep.result import SweepSettings

        settings = tolerances.settings()
        r = source.load(chain)
        plan = plot.plan_maps(
            r,
            split_names(joints) if joints is not None else None,
            parse_q(q, r, deg) if q is not None else None,
            grid=parse_grid(grid),
            samples=parse_count(samples, "--samples") if samples is not None else None,
            kind=kind,
        )
        res = run_sweep(r, plan, settings, SweepSettings(keep_samples=True))
        if res.per_sample is None:  # interrupted before any chunk was done
            raise typer.Exit(signals.exit_code())
        data = plot.sweep_arrays(res)
        partial = res.partial
    asked = out_file or plot.default_path(data)
    # An interrupted sweep's maps go to NAME.partial.EXT: the name asked for
    # only ever holds the maps of a whole sweep.
    target = partial_path(asked) if partial else asked
    fig = plot.plot_maps(
        data, target, kind=kind, metric=metric, projection=projection, deg=deg, size=pixels, dpi=dpi
    )
    print(f"wrote {target} ({plot.describe(fig)})")
    if partial:
        say(
            f"note: interrupted: {target} draws {res.samples:,} of {res.plan.total:,} "
            f"samples; {asked} is not written"
        )
        raise typer.Exit(signals.exit_code())


def _plot_posture(
    source: RobotSource, chain: ChainOptions, q: str | None, deg: bool, out_file: str | None
) -> None:
    """``plot --kind posture``: the stick figure at --q (singscan.plot.posture)."""
    import singscan.plot.draw as plot
    from singscan._util.outputs import check_writable
    from singscan.plot.posture import write_posture

    if out_file is not None:
        check_writable(out_file, "out", plot.FORMATS, ignore_case=True)
    if q is None:
        raise OptionError("--kind posture draws the arm at one configuration: give --q")
    r = source.load(chain)
    target = out_file or f"{r.name}_posture.png"
    write_posture(r, parse_q(q, r, deg), target)
    print(f"wrote {target} (posture of {r.name})")


@bundled
def report_command(
    source: RobotSource = opt.SOURCE,
    out_file: str = typer.Option(..., "--out", help="The report: FILE.html (self-contained)."),
    samples: str | None = typer.Option(
        None, "--samples", help="Sweep samples (default as `singscan sweep`)."
    ),
    seed: int = opt.integer(0, "--seed", help="Same seed, same report (but its date)."),
    aspects: bool = typer.Option(
        False,
        "--aspects",
        help="Add an aspects section (a quick `singscan aspects`: 1000 samples, several "
        "seconds on a 6-joint arm).",
    ),
    chain: ChainOptions = opt.chain(torso=False),
    tolerances: SettingsOptions = opt.SETTINGS,
) -> None:
    """Write a self-contained HTML singularity report (families, pictures, statistics)."""
    import singscan.plot.draw as plot
    from singscan._util.outputs import atomic_path, check_writable, write_failed
    from singscan.report.html import build_report

    target = check_writable(out_file, "out", (".html", ".htm"), ignore_case=True)
    # Looked for, not imported: the report's drawing helpers import it while it sweeps.
    plot.require_matplotlib("singscan report (its pictures)", load=False)
    settings = tolerances.settings()
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    r = source.load(chain)
    try:
        # An interrupted sweep makes no report (build_report raises), and an
        # interrupt while the page is drawn or written leaves no file either:
        # a page of part of a sweep would look complete.
        rep = build_report(
            r, settings, n_samples, seed, "singscan " + " ".join(sys.argv[1:]), aspects
        )
        with atomic_path(target) as tmp:
            tmp.write_text(rep.html, encoding="utf-8")
            if signals.received() is not None:  # one that arrived but was not raised
                raise signals.Interrupted(signals.received() or 2)
    except OSError as exc:
        raise write_failed(target, exc) from None
    except KeyboardInterrupt:
        say(f"note: interrupted: {out_file} is not written (a report covers a whole sweep)")
        raise
    print(f"wrote {out_file} ({rep.families} families, {rep.samples:,} samples)")
