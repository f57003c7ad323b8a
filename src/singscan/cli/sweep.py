"""``singscan sweep`` (one chain, each limb in turn, or on an engine) and
``singscan merge`` (the shards of one sweep)."""

from __future__ import annotations

import json as json_module
import sys
from typing import TYPE_CHECKING

import typer

import singscan._util.signals as signals
import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import (
    ChainOptions,
    RobotSource,
    SettingsOptions,
    err,
    out,
    say,
)
from singscan.cli.options import parse_count, parse_fail_on, parse_grid, parse_q
from singscan.exceptions import OptionError

if TYPE_CHECKING:
    from collections.abc import Callable

    from singscan.classify.analysis import Settings
    from singscan.engines.multilimb import LimbSweeps
    from singscan.model.robot import Robot
    from singscan.sweep.result import SweepResult, SweepSettings


@bundled
def sweep(
    source: RobotSource = opt.SOURCE,
    method: str | None = opt.MethodOpt,
    samples: str | None = opt.SweepSamplesOpt,
    grid: str | None = opt.SweepGridOpt,
    seed: int = opt.SeedOpt,
    band: float = opt.BandOpt,
    structure: bool = opt.StructureOpt,
    tilt: bool = opt.TiltOpt,
    classify_max: int = opt.ClassifyMaxOpt,
    workers: str = opt.WorkersOpt,
    q: str | None = opt.HeldQOpt,
    deg: bool = opt.DegOpt,
    chain: ChainOptions = opt.CHAIN,
    tolerances: SettingsOptions = opt.SETTINGS,
    json: bool = opt.JsonOpt,
    out_file: str | None = opt.SweepOutOpt,
    plot_file: str | None = opt.PlotFileOpt,
    quiet: bool = opt.QuietOpt,
    fail_on: str | None = opt.FailOpt,
    scheduler: str | None = opt.SchedulerOpt,
    shard: str | None = opt.ShardOpt,
    checkpoint: str | None = opt.CheckpointOpt,
) -> None:
    """Cover joint space; find, describe and classify every singular family.

    Without --frame or --limb, a robot with several limbs (legs, arms) has each limb
    swept in turn: one report section (one JSON entry) per limb.
    """
    from singscan._util.outputs import atomic_path, check_writable, partial_path, write_failed
    from singscan._util.progress import progress_bar
    from singscan.engines.driver import run_sweep
    from singscan.engines.shards import parse_shard
    from singscan.engines.workers import resolve_workers
    from singscan.report import write_samples
    from singscan.sampling.plan import make_plan
    from singscan.sweep.result import SweepSettings
    from singscan.sweep.samples_file import SampleWriter

    settings = tolerances.settings()
    conditions = parse_fail_on(fail_on)
    n_samples = parse_count(samples, "--samples") if samples is not None else None
    counts = parse_grid(grid)
    resolve_workers(workers)  # a bad value is refused before anything is loaded
    part_of = parse_shard(shard) if shard is not None else None
    if part_of is not None and plot_file is not None:
        raise OptionError("--shard writes a partial result: --plot needs the whole sweep")
    if out_file is not None:
        check_writable(out_file, "out", (".json",) if part_of else (".npz", ".csv"))
    if plot_file is not None:
        import singscan.plot.draw as plot

        plot.require_matplotlib("sweep --plot")
        check_writable(plot_file, "plot", plot.FORMATS, ignore_case=True)
    engine_run = bool(scheduler) or part_of is not None or checkpoint is not None
    # A local --out streams the samples to disk as chunks finish; only --plot
    # (or an engine run's --out) keeps them in memory.
    sink = SampleWriter(out_file) if out_file is not None and not engine_run else None
    sweep_settings = SweepSettings(
        band=band,
        keep_samples=part_of is None
        and (plot_file is not None or (out_file is not None and engine_run)),
        structure=structure,
        tilt=tilt,
        classify_max=classify_max,
    )
    limbs: list[Robot] = []
    one_chain = (chain.joints, q, out_file, plot_file, scheduler, shard, checkpoint)
    if all(v is None for v in one_chain):
        # Options about one chain's joints, samples or engine need one limb; the rest fit all.
        limbs = source.limbs(chain)
        if len(limbs) > 1:
            coverage = dict(method=method, samples=n_samples, grid=counts, seed=seed)
            res_limbs = _sweep_each_limb(limbs, coverage, settings, sweep_settings, workers, quiet)
            return _finish_limbs(res_limbs, json, deg, conditions)
    r = limbs[0] if limbs else source.load(chain)
    if q is not None:
        held = source.load(chain.without_joints())
        r = r.holding(dict(zip(held.joints, parse_q(q, held, deg))))
    plan = make_plan(r.limits, method, n_samples, counts, seed)
    if n_samples is not None and plan.total != n_samples:
        say(
            f"note: --samples {n_samples} on a grid of {len(plan.grid)} joints is "
            f"{'×'.join(map(str, plan.grid))} = {plan.total} points "
            "(use --method sobol or random for exactly that many)"
        )
    show = not quiet and err.is_terminal and plan.chunks > 1
    with progress_bar(show, plan.chunk, err) as progress:
        if part_of is not None:  # a partial result, not a sweep result
            from singscan.engines.driver import open_engine
            from singscan.engines.shards import sweep_shard

            n_workers = resolve_workers(workers, plan.total, settings.backend, plan.chunk)
            engine = open_engine(scheduler, n_workers)
            try:
                part = sweep_shard(
                    engine, r, plan, part_of, settings, sweep_settings, checkpoint, progress
                )
            finally:
                engine.close()
        else:
            res = run_sweep(
                r,
                plan,
                settings,
                sweep_settings,
                workers,
                progress=progress,
                sink=sink,
                scheduler=scheduler,
                checkpoint_dir=checkpoint,
            )
    if part_of is not None:
        text = json_module.dumps(part, allow_nan=False)
        if out_file is not None:
            with atomic_path(out_file) as tmp:
                tmp.write_text(text + "\n")
        else:
            print(text)
        if part["partial"]:
            raise typer.Exit(signals.exit_code())
        return

    # The report first: a file that fails to be written at the end (a full
    # disk) must not take the finished sweep with it.  An interrupt while it is
    # printed waits for its end (a report is never cut off); the files are then
    # still written and the exit code is the interrupt's.
    def table() -> None:
        from singscan.report import render_sweep  # rich's tables: not for --json

        render_sweep(res, out, deg)

    interrupted = not _print_whole(res, json, table)
    if out_file is not None:
        # The streamed file is assembled under a temporary name and renamed;
        # an interrupted sweep's goes to NAME.partial.EXT (see write_samples).
        try:
            written = write_samples(res, out_file)
        except OSError as exc:
            raise write_failed(partial_path(out_file) if res.partial else out_file, exc) from None
        _say_partial(res, out_file, written)
    if plot_file is not None and res.per_sample is not None:
        drawn = partial_path(plot_file) if res.partial else plot_file
        plot.plot_maps(plot.sweep_arrays(res), drawn, deg=deg)
        _say_partial(res, plot_file, drawn)
    if conditions & res.flags():
        raise typer.Exit(1)
    if res.partial or interrupted:
        raise typer.Exit(signals.exit_code())


def _say_partial(res: SweepResult, asked: str, written: object) -> None:
    """The note that an interrupted sweep's file is not under the name asked for."""
    if res.partial:
        what = f"wrote {written}" if written is not None else "no sample was covered"
        say(
            f"note: interrupted: {what} ({res.samples:,} of {res.plan.total:,} samples); "
            f"{asked} is not written"
        )


def _sweep_each_limb(
    limbs: list[Robot],
    coverage: dict,
    settings: Settings,
    sweep_settings: SweepSettings,
    workers: str,
    quiet: bool,
) -> LimbSweeps:
    """:func:`singscan.engines.multilimb.sweep_limbs`, with the progress bar of each limb."""
    from singscan._util.progress import progress_bar
    from singscan.engines.multilimb import sweep_limbs

    # 16384: the samples per chunk of make_plan, for the rate the bar shows.
    with progress_bar(not quiet and err.is_terminal, 16_384, err) as progress:
        return sweep_limbs(
            limbs,
            **coverage,
            settings=settings,
            sweep=sweep_settings,
            workers=workers,
            progress=None
            if progress is None
            else (lambda limb, done, total: progress(done, total)),
        )


def _print_whole(res: SweepResult | LimbSweeps, json: bool, render: Callable[[], None]) -> bool:
    """Print the report (``res.to_json()``, or ``render()``) whole: an interrupt while
    it is printed waits for its end.  False when one came (the caller then exits
    with its code, after writing what it still has to)."""
    from singscan.report import dumps

    try:
        with signals.held():
            if json:
                print(dumps(res.to_json()))
            else:
                render()
            sys.stdout.flush()
    except KeyboardInterrupt:
        return False
    return True


def _finish_limbs(res: LimbSweeps, json: bool, deg: bool, conditions: set[str]) -> None:
    from singscan.report.limbs import render_limb_sweeps

    interrupted = not _print_whole(res, json, lambda: render_limb_sweeps(res, out, deg))
    if conditions & res.flags():
        raise typer.Exit(1)
    if res.partial or interrupted:
        raise typer.Exit(signals.exit_code())


def merge_command(
    parts: list[str] = opt.PartsArg,
    deg: bool = opt.DegOpt,
    json: bool = opt.JsonOpt,
    fail_on: str | None = opt.FailOpt,
) -> None:
    """Merge the shards of one sweep into the result a single run gives."""
    from singscan.engines.shards import merge_parts
    from singscan.report import dumps, render_sweep

    conditions = parse_fail_on(fail_on)
    res = merge_parts(parts)
    if json:
        print(dumps(res.to_json()))
    else:
        render_sweep(res, out, deg)
    if conditions & res.flags():
        raise typer.Exit(1)
