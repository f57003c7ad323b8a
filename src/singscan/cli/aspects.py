"""``singscan aspects``: how many singularity-free regions, and is the arm cuspidal."""

from __future__ import annotations

import typer

import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import ChainOptions, RobotSource, out
from singscan.exceptions import OptionError

SAMPLES_HELP = (
    "Random configurations joined by certified walks (default 4000). More samples find "
    "smaller aspects (one of volume share s is missed with probability about "
    "(1 - s)^samples), leave fewer fragments near the singular set unjoined, narrow the "
    "volume shares (± 1/√samples) and cost about linearly more time."
)


@bundled
def aspects_command(
    source: RobotSource = opt.SOURCE,
    samples: int = opt.integer(4000, "--samples", help=SAMPLES_HELP),
    poses: int = opt.integer(
        8,
        "--poses",
        help="Poses whose IK solutions are mapped to aspects (0: no cuspidality verdict).",
    ),
    starts: int = opt.integer(96, "--starts", help="Random IK starts per pose."),
    neighbours: int = opt.integer(
        10,
        "--neighbours",
        help="Candidate joins per sample (its nearest samples of the same proven label).",
    ),
    min_share: float = opt.number(
        0.001,
        "--min-share",
        help="A component with less than this share of the samples is a fragment, "
        "not an aspect (and the count is then not settled).",
    ),
    seed: int = opt.SeedOpt,
    chain: ChainOptions = opt.CHAIN,
    tol: float = opt.TolOpt,
    deg: bool = opt.DegOpt,
    json: bool = opt.JsonOpt,
    plot_file: str | None = typer.Option(
        None,
        "--plot",
        help="Also draw the aspects on the joint map (2- or 3-joint arms; .png or .svg).",
        metavar="FILE",
    ),
) -> None:
    """Count the aspects (singularity-free regions of joint space within the limits),
    map IK solutions to them and say whether the arm is cuspidal.

    Two samples count as one aspect only when a walk of certified singularity-free balls
    joins them; a proven lower bound comes from the sign of det J and the joint
    hyperplanes on which det J vanishes. Full-turn revolute joints are circles. A robot
    with several limbs has each limb counted in turn (without --frame/--limb/--joints).
    """
    from singscan.aspects import AspectSettings, find_aspects
    from singscan.aspects.render import render_aspects
    from singscan.report import dumps

    settings = AspectSettings(
        samples=samples,
        neighbours=neighbours,
        min_share=min_share,
        poses=poses,
        starts=starts,
        seed=seed,
        tol=tol,
    )
    robots = source.limbs(chain) if chain.joints is None else [source.load(chain)]
    if plot_file is not None:
        from singscan._util.outputs import check_writable
        from singscan.aspects.picture import map_joints
        from singscan.plot.draw import require_matplotlib
        from singscan.plot.plan import FORMATS

        require_matplotlib("singscan aspects --plot")
        if len(robots) != 1:
            raise OptionError("--plot draws one limb: choose it with --limb or --frame")
        map_joints(robots[0])
        check_writable(plot_file, "plot", FORMATS, ignore_case=True)
    results = [find_aspects(r, settings) for r in robots]
    if plot_file is not None:
        from singscan.aspects.picture import write_picture

        write_picture(robots[0], results[0], plot_file)
    if json:
        if len(results) == 1:
            print(dumps(results[0].to_json()))
        else:
            print(dumps({"schema": "singscan.aspects/1", "limbs": [r.to_json() for r in results]}))
        return
    for res in results:
        render_aspects(res, out, deg)
