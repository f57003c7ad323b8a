"""How far below the distance to the nearest singularity the certified radius is.

For random configurations of the test arms, the ratio ``d / r`` of the distance ``d``
to the nearest singular configuration found (``singscan.clearance.distance.nearest_singularity``,
an upper bound of the true distance) to the certified radius ``r``: before (the global
Lipschitz radius of ``singscan.clearance.radius``) and after
(``singscan.clearance.local_radius``), in the same run.  A ratio below 1 would be a
violation (a singular point inside the ball).

Run: ``python bench/radius_ratio.py [--points N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from singscan.classify.analysis import Settings, generic_rank
from singscan.clearance.distance import nearest_singularity
from singscan.clearance.local_radius import local_radii
from singscan.clearance.radius import radii
from singscan.model.loading import load_robot

ARMS = ("planar_2r", "planar_3r", "ur5", "panda", "puma560_dh")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=30)
    args = parser.parse_args()
    settings = Settings()
    print(
        f"{'arm':12s} {'points':>6s} {'median before':>14s} {'median after':>13s} "
        f"{'worst before':>13s} {'worst after':>12s} {'violations':>10s} {'µs/pt b/a':>12s}"
    )
    for name in ARMS:
        robot = load_robot(name)
        rg = generic_rank(robot, settings.tol)
        Q = robot.sample(np.random.default_rng(7), args.points)
        t = time.perf_counter()
        before = radii(robot, Q, settings.tol, rg)
        tb = (time.perf_counter() - t) / len(Q) * 1e6
        t = time.perf_counter()
        after = local_radii(robot, Q, settings.tol, rg)
        ta = (time.perf_counter() - t) / len(Q) * 1e6
        d = []
        for q in Q:
            near = nearest_singularity(robot, q, settings)
            d.append(np.nan if near is None else near.distance)
        d = np.array(d)
        ok = np.isfinite(d) & (before > 0)
        rb, ra = d[ok] / before[ok], d[ok] / after[ok]
        print(
            f"{name:12s} {int(ok.sum()):6d} {np.median(rb):14.2f} {np.median(ra):13.2f} "
            f"{rb.max():13.2f} {ra.max():12.2f} {int(np.sum(ra < 1)):10d} "
            f"{tb:6.0f}/{ta:<5.0f}"
        )


if __name__ == "__main__":
    main()
