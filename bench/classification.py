"""The sweep's classification share: how much of a sweep's wall time goes to
classifying its families (the reachability probe), and what batching saves.

    python bench/classification.py [--sizes 1000,100000,1000000] [--robots ur5,panda]

For each robot and size, one in-process ``run_sweep`` (after a warm-up sweep
that builds the kernel and loads numba where the size uses it): the wall time of
the evaluation, of the classification (``SweepResult.classification_s``) and of
the whole call, the classification's share of it, the points classified and
whether the budget (``SweepSettings.classify_max``) cut it short.  Then, on the
same family points, the batched classification
(:func:`singscan.classify.classification.classify_many`) against classifying them one at a
time (:func:`singscan.classify.classification.classify`), CPU seconds, with the verdicts
compared (they must be identical).  Load average before and after: on a shared
machine compare the ratios and CPU times, not the wall times.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from singscan import run_sweep  # noqa: E402
from singscan.classify.classification import classify, classify_many  # noqa: E402
from singscan.measures.metrics import numerical_rank  # noqa: E402
from singscan.model.loading import load_robot  # noqa: E402
from singscan.sampling.plan import make_plan  # noqa: E402
from singscan.singular_set.families import spread  # noqa: E402


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def family_points(res, per_family: int) -> list:
    """The first ``per_family`` picks of every family, as classify_families takes them."""
    robot, tol = res.robot, res.settings.tol
    points = []
    for f in res.families:
        Q = np.array([m.q for m in f.members])
        for i in spread(Q, per_family)[:per_family]:
            U, s, Vt = np.linalg.svd(robot.jacobian(Q[i]))
            points.append((Q[i], U, Vt, int(numerical_rank(s, tol))))
    return points


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1000,100000,1000000")
    ap.add_argument("--robots", default="ur5,panda")
    args = ap.parse_args()
    sizes = [int(float(x)) for x in args.sizes.split(",")]
    print(f"load average before: {load()}   cpus {os.cpu_count()}")
    print(
        f"{'robot':6} {'samples':>8} {'wall s':>7} {'CPU s':>6} {'eval s':>7} "
        f"{'classify s':>10} {'share':>6} {'points':>6} {'cut':>4}"
    )
    last = {}
    for name in args.robots.split(","):
        robot = load_robot(name)
        for n in sizes:
            plan = make_plan(robot.limits, None, n, None, 0)
            run_sweep(robot, make_plan(robot.limits, None, min(n, 2000), None, 1))  # warm-up
            if n >= 300_000:  # the size that uses numba: load it before timing
                run_sweep(robot, make_plan(robot.limits, None, n, None, 1))
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_sweep(robot, plan)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            cs = res.classification_s
            print(
                f"{name:6} {n:8.0e} {wall:7.2f} {cpu:6.2f} {res.elapsed:7.2f} {cs:10.3f} "
                f"{cs / wall:6.0%} {res.classified_points:6d} "
                f"{'yes' if res.classification_cut else 'no':>4}",
                flush=True,
            )
            last[name] = res
    print("\nbatched against one at a time (the same family points, CPU s):")
    for name, res in last.items():
        points = family_points(res, res.sweep.classify_per_family)
        rg = res.generic_rank
        c0 = time.process_time()
        together = classify_many(res.robot, points, rg, res.settings.probe)
        c1 = time.process_time()
        alone = [classify(res.robot, *p, rg, res.settings.probe) for p in points]
        c2 = time.process_time()
        same = all(
            (a.kind, a.certain, a.reason) == (b.kind, b.certain, b.reason)
            for a, b in zip(together, alone)
        )
        print(
            f"  {name}: {len(points)} points, batched {c1 - c0:.3f} s "
            f"({(c1 - c0) / max(len(points), 1) * 1e3:.1f} ms/point), one at a time "
            f"{c2 - c1:.3f} s ({(c2 - c1) / max(c1 - c0, 1e-9):.1f}x); "
            f"verdicts identical: {same}"
        )
    print(f"load average after:  {load()}")


if __name__ == "__main__":
    main()
