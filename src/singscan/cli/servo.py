"""``singscan servo-thresholds``: MoveIt Servo's singularity thresholds for an arm."""

from __future__ import annotations

import sys

import typer

import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import ChainOptions, RobotSource, err, say
from singscan.cli.options import parse_count


@bundled
def servo_thresholds_command(
    source: RobotSource = opt.SOURCE,
    chain: ChainOptions = opt.chain(
        typer.Option(
            None,
            "--frame",
            help="The move group's tip link (default: the spec's, or the last frame).",
        ),
        torso=False,
        task=False,
        scale=False,
    ),
    stop_deg: float = opt.number(
        2.0, "--stop-deg", help="Halt within this joint-space distance (°) of a singularity."
    ),
    slow_deg: float = opt.number(
        10.0, "--slow-deg", help="Start slowing within this distance (°); above --stop-deg."
    ),
    quantile: float = opt.number(
        0.05,
        "--quantile",
        help="Share of the sampled approaches allowed to react later than asked.",
    ),
    starts: str = typer.Option(
        "48", "--starts", help="Random configurations projected onto the singular set."
    ),
    samples: str = typer.Option(
        "20000", "--samples", help="Uniform samples for the share of joint space slowed/stopped."
    ),
    seed: int = opt.integer(0, "--seed", help="Same seed, same thresholds."),
    plot_file: str | None = typer.Option(
        None, "--plot", help="Draw the κ distributions and thresholds to FILE.png or FILE.svg."
    ),
    output_format: str = typer.Option(
        "yaml",
        "--format",
        help="yaml: the two thresholds, flat; moveit: a ROS 2 parameter file fragment "
        "with Servo's own nesting (servo_node, ros__parameters, moveit_servo) and all "
        "three singularity parameters.",
    ),
    json: bool = opt.JsonOpt,
) -> None:
    """MoveIt Servo singularity thresholds (lower / hard stop) for this arm, as a YAML snippet.

    κ = σ_1/σ_6 of the unscaled 6 × n Jacobian of --frame (m, rad), as moveit_servo
    2.15.0 computes it (src/utils/common.cpp, velocityScalingFactorForSingularity),
    sampled at --stop-deg and --slow-deg on both sides of each singular family.
    """
    from singscan._util.outputs import atomic_path, check_writable, write_failed
    from singscan._util.progress import busy
    from singscan.clearance.servo import plot_servo, servo_thresholds
    from singscan.exceptions import OptionError
    from singscan.report import dumps

    if output_format not in ("yaml", "moveit"):
        raise OptionError(f"--format must be yaml or moveit, got {output_format!r}")
    if plot_file is not None:
        import singscan.plot.draw as plot

        plot.require_matplotlib("servo-thresholds --plot")
        check_writable(plot_file, "plot", plot.FORMATS, ignore_case=True)
    r = source.load(chain.with_task("full"))
    n_starts, n_samples = parse_count(starts, "--starts"), parse_count(samples, "--samples")
    with busy(err.is_terminal, "computing the thresholds", err):
        res = servo_thresholds(r, stop_deg, slow_deg, quantile, n_starts, n_samples, seed)
    if plot_file is not None:
        try:
            with atomic_path(plot_file) as tmp:
                plot_servo(res, str(tmp))
        except OSError as exc:
            raise write_failed(plot_file, exc) from None
    for warning in res.warnings:
        say(f"warning: {warning}")
    if json:
        print(dumps(res.to_json()))
    else:
        command = "singscan " + " ".join(sys.argv[1:]) if sys.argv[1:] else ""
        print(res.to_moveit(command) if output_format == "moveit" else res.to_yaml(command), end="")
        if plot_file is not None:
            print(f"# wrote {plot_file}")
