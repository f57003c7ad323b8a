"""The path clearance's nearest search on a long planar chain: default budget vs none.

Prints the seconds of ``ClearanceScan.result`` with the default chain-scaled budget
(``singscan.clearance.distance.search_budget``) and, as the same-run baseline, with no budget
(the search before issue 24), and the points each evaluated.

    python bench/bench_path_search_budget.py [LINKS]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from singscan.classify.analysis import Settings
from singscan.model.builders import build_robot, planar_model
from singscan.path.clearance import ClearanceScan
from singscan.path.line import Line, checked_parameters


def main(n: int) -> None:
    robot = build_robot(planar_model([0.01] * n), name=f"planar-{n}")
    P = np.stack([np.full(n, 0.1), np.full(n, 0.12)])
    line = Line(P, robot.joint_scale)
    scan = ClearanceScan(robot, Settings(), None)
    scan.add(line, checked_parameters(line, 0.05))
    for label, budget in (("default budget", "auto"), ("no budget (baseline)", None)):
        points = [0]

        def tick(done: int, _budget: int, points: list[int] = points) -> None:
            points[0] = done

        t0 = time.perf_counter()
        c = scan.result(2, budget=budget, tick=tick)
        dt = time.perf_counter() - t0
        print(
            f"{n} links, {label}: {dt:.2f} s, {points[0]} points, cut={c.cut}, "
            f"nearest={'none' if c.nearest is None else f'{c.nearest.distance:.4g} rad'}"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 60)
