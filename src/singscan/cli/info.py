"""``singscan info`` (the robot), ``singscan robots`` (the robots there are) and
``singscan schema`` (the JSON Schemas of the outputs)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer

import singscan.cli.declarations as opt
from singscan.cli.bundles import bundled
from singscan.cli.common import ChainOptions, RobotSource, out

if TYPE_CHECKING:
    from singscan.model.robot import Robot


@bundled
def info(
    source: RobotSource = opt.SOURCE,
    chain: ChainOptions = opt.CHAIN,
    tol: float = opt.TolOpt,
    json: bool = opt.JsonOpt,
) -> None:
    """Joints, limits, frames, end effectors, task, generic rank and length scale.

    Without --frame or --limb, a robot with several limbs gets one section (one JSON
    entry) per limb.
    """
    from singscan.classify.analysis import Settings, generic_rank
    from singscan.report import dumps, info_json, render_info

    Settings(tol=tol)
    limbs: list[Robot] = []
    if chain.joints is None:
        limbs = source.limbs(chain)
        if len(limbs) > 1:
            from singscan.report.limbs import info_limbs_json, render_info_limbs

            ranks = [generic_rank(r, tol) for r in limbs]
            if json:
                print(dumps(info_limbs_json(limbs, ranks)))
            else:
                render_info_limbs(limbs, ranks, out)
            return
    r = limbs[0] if limbs else source.load(chain)
    rg = generic_rank(r, tol)
    if json:
        print(dumps(info_json(r, rg)))
    else:
        render_info(r, rg, out)


def robots(json: bool = opt.JsonOpt) -> None:
    """The built-in robot specs and the example-robot-data names."""
    from singscan.model.loading import available_robots
    from singscan.report import dumps, render_robots

    builtin, erd = available_robots()
    if json:
        print(dumps({"schema": "singscan.robots/1", "builtin": builtin, "example_robot_data": erd}))
    else:
        render_robots(builtin, erd, out)


def schema_command(
    name: str | None = typer.Argument(
        None,
        metavar="NAME",
        show_default=False,
        help="check, path, info, robots, … (or singscan.check/1); omit to list them.",
    ),
) -> None:
    """Print the JSON Schema (draft 2020-12) of a --json output, or list the schemas."""
    from singscan.report.schema import available, schema_id, schema_text

    if name is None:
        for n in available():
            print(f"{n}\t{schema_id(n)}")
        return
    print(schema_text(name), end="")
