"""How far below the distance to the nearest singularity the certified radius is.

For random configurations of the test arms, the ratio ``d / r`` of the distance ``d``
to the nearest singular configuration found (``singscan.clearance.distance.nearest_singularity``,
an upper bound of the true distance) to the certified radius ``r``: before (the global
Lipschitz radius of ``singscan.clearance.radius``) and after
(``singscan.clearance.local_radius``), in the same run.  A ratio below 1 would be a
violation (a singular point inside the ball).

The adversarial check: SLSQP minimises the rank margin ``σ_{r_g} - tol·max(σ_1, 1)``
(Jacobians from Pinocchio) over each certified ball from three starts; a margin at or
below 0 inside the ball is a violation.  The same search inside the ball inflated 10x
must find a singular point wherever the distance found is below 10 r ("caught").

Timing: the radius per point, CPU time (``time.process_time``), before and after, next
to the baseline of the brief measured in the same run (a Pinocchio
``computeFrameJacobian`` loop and one batched ``np.linalg.svd``).

With ``--near``, the same for points within 0.15 rad of a singular set (``NEAR``).

Run: ``python bench/radius_ratio.py [--points N] [--near]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from singscan.classify.analysis import Settings, generic_rank
from singscan.clearance.distance import nearest_singularity
from singscan.clearance.local_radius import local_radii
from singscan.clearance.radius import radii
from singscan.model.loading import load_robot

ARMS = ("planar_2r", "planar_3r", "ur5", "panda", "puma560_dh")
#: Joint values on (or next to) each arm's singular set: the ``--near`` points put one of
#: them, plus up to ±0.15 rad, into a random configuration.
NEAR = {
    "planar_2r": ((1, 0.0), (1, np.pi)),
    "planar_3r": ((1, 0.0), (2, 0.0)),
    "ur5": ((4, 0.0), (2, 0.0), (2, np.pi)),
    "panda": ((3, -0.07), (5, 0.0)),
    "puma560_dh": ((4, 0.0), (2, -1.5237)),
}


def _margin(robot, q: np.ndarray, tol: float, rg: int) -> float:
    s = np.linalg.svd(robot.jacobian(q), compute_uv=False)
    return float(s[rg - 1] - tol * max(s[0], 1.0))


def least_margin(
    robot, q: np.ndarray, radius: float, tol: float, rg: int, rng, toward=None
) -> float:
    """The least rank margin SLSQP finds over the closed ball of ``radius`` around ``q``,
    from three random starts (and one towards ``toward``, a unit-free direction)."""
    cons = {"type": "ineq", "fun": lambda h: radius**2 - h @ h}
    best = _margin(robot, q, tol, rg)
    starts = [rng.normal(size=robot.n) for _ in range(3)]
    if toward is not None:
        starts.append(np.asarray(toward, dtype=float))
    for u in starts:
        u = u / np.linalg.norm(u)
        res = minimize(
            lambda h: _margin(robot, q + h, tol, rg),
            0.5 * radius * u,
            constraints=[cons],
            method="SLSQP",
            options={"maxiter": 60},
        )
        h = res.x * min(1.0, radius / max(float(np.linalg.norm(res.x)), 1e-300))
        best = min(best, _margin(robot, q + h, tol, rg))
    return best


def baseline_us(robot, Q: np.ndarray) -> float:
    """CPU µs per point of the brief's baseline: computeFrameJacobian loop + batched SVD."""
    model, data = robot.model, robot.model.createData()
    t = time.process_time()
    J = np.stack(
        [
            pin.computeFrameJacobian(
                model, data, robot.to_pinocchio(q), robot.frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            for q in Q
        ]
    )
    np.linalg.svd(J, compute_uv=False)
    return (time.process_time() - t) / len(Q) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=30)
    parser.add_argument(
        "--near", action="store_true", help="also points within 0.15 rad of a singular set"
    )
    args = parser.parse_args()
    settings = Settings()
    print(f"load: {os.getloadavg()[0]:.2f} (1-min average), CPU µs per point")
    print(
        f"{'arm':12s} {'points':>6s} {'median before':>14s} {'median after':>13s} "
        f"{'worst before':>13s} {'worst after':>12s} {'violations':>10s} {'caught 10x':>10s} "
        f"{'µs/pt base/b/a':>16s}"
    )
    for name in ARMS:
        robot = load_robot(name)
        rg = generic_rank(robot, settings.tol)
        Q = robot.sample(np.random.default_rng(7), args.points)
        local_radii(robot, Q[:1], settings.tol, rg)  # the per-robot bounds, once
        t0 = baseline_us(robot, Q)
        t = time.process_time()
        before = radii(robot, Q, settings.tol, rg)
        tb = (time.process_time() - t) / len(Q) * 1e6
        t = time.process_time()
        after = local_radii(robot, Q, settings.tol, rg)
        ta = (time.process_time() - t) / len(Q) * 1e6
        d, toward = [], []
        for q in Q:
            near = nearest_singularity(robot, q, settings)
            d.append(np.nan if near is None else near.distance)
            toward.append(None if near is None else (near.q - q) / robot.joint_scale)
        d = np.array(d)
        ok = np.isfinite(d) & (before > 0)
        rb, ra = d[ok] / before[ok], d[ok] / after[ok]
        rng = np.random.default_rng(3)
        inside = [least_margin(robot, q, r, settings.tol, rg, rng) for q, r in zip(Q, after)]
        bad = sum(m <= 0 for m, r in zip(inside, after) if r > 0)
        want = [i for i in np.nonzero(ok)[0] if d[i] < 10 * after[i]]
        caught = sum(
            least_margin(robot, Q[i], 10 * after[i], settings.tol, rg, rng, toward[i]) <= 0
            for i in want
        )
        print(
            f"{name:12s} {int(ok.sum()):6d} {np.median(rb):14.2f} {np.median(ra):13.2f} "
            f"{rb.max():13.2f} {ra.max():12.2f} {int(np.sum(ra < 1)) + bad:10d} "
            f"{caught:4d}/{len(want):<5d} {t0:5.0f}/{tb:.0f}/{ta:<5.0f}"
        )

    if args.near:
        print("near the singular set (d / r after; SLSQP inside every ball from 4 starts):")
        for name in ARMS:
            near_points(name, args.points, settings)


def near_points(name: str, points: int, settings: Settings) -> None:
    """The ratio and the violations for points next to ``name``'s singular set."""
    robot = load_robot(name)
    rg = generic_rank(robot, settings.tol)
    rng = np.random.default_rng(21)
    Q = robot.sample(rng, points)
    spots = NEAR[name]
    for i, q in enumerate(Q):
        k, v = spots[i % len(spots)]
        q[k] = v + rng.uniform(-0.15, 0.15)
    r = local_radii(robot, Q, settings.tol, rg)
    ratios, bad = [], 0
    for q, ri in zip(Q, r):
        if ri <= 0:
            continue
        found = nearest_singularity(robot, q, settings)
        toward = None if found is None else (found.q - q) / robot.joint_scale
        if found is not None:
            ratios.append(found.distance / ri)
        bad += least_margin(robot, q, ri, settings.tol, rg, rng, toward) <= 0
    print(
        f"{name:12s} {len(ratios):6d} median {np.median(ratios):6.2f} worst "
        f"{np.max(ratios):6.2f} least {np.min(ratios):6.3f} violations "
        f"{bad + int(np.sum(np.array(ratios) < 1))}"
    )


if __name__ == "__main__":
    main()
