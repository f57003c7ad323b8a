"""Cost of the family certificates (singscan.singular_set.certify) in an end-to-end sweep.

    python bench/certify_cost.py [--samples N ...] [--repeat K]

For the UR5, the Panda and the PUMA, times ``run_sweep`` (one worker) with the
certificates and, as the baseline in the same run, with ``grouping.certify``
replaced by the identity (grouping as before the certificates), interleaved,
best of ``--repeat``.  Prints both times, their ratio and the family counts.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import singscan
import singscan.singular_set.grouping as grouping
from singscan.engines.driver import run_sweep
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan


def _time(robot, samples: int) -> tuple[float, int]:
    t0 = time.perf_counter()
    res = run_sweep(robot, make_plan(robot.limits, "sobol", samples, None, 0), workers=1)
    return time.perf_counter() - t0, len(res.families)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, nargs="+", default=[4096, 20000])
    ap.add_argument("--repeat", type=int, default=2)
    shipped = Path(singscan.__file__).parent / "robots"
    ap.add_argument(
        "--robots",
        nargs="+",
        default=[str(shipped / f) for f in ("ur5.yaml", "panda.yaml", "puma560_dh.yaml")],
    )
    args = ap.parse_args()
    real = grouping.certify
    head = f"{'robot':10} {'samples':>8} {'baseline s':>11} {'certified s':>12} {'ratio':>6}"
    print(head + "  families")
    for name in args.robots:
        robot = load_robot(name)
        for n in args.samples:
            best = {"off": (float("inf"), 0), "on": (float("inf"), 0)}
            for _ in range(args.repeat):
                for mode in ("off", "on"):
                    grouping.certify = real if mode == "on" else (lambda r, f, *a, **k: f)
                    t, k = _time(robot, n)
                    best[mode] = min(best[mode], (t, k))
            grouping.certify = real
            (t0, k0), (t1, k1) = best["off"], best["on"]
            row = f"{Path(name).stem:10} {n:>8} {t0:>11.2f} {t1:>12.2f} {t1 / t0:>6.2f}"
            print(f"{row}  {k0} -> {k1}")


if __name__ == "__main__":
    main()
