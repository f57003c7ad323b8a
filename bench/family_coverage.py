"""Coverage that does not depend on the method: the default finds what Sobol' finds.

    nice python bench/family_coverage.py [--samples N] [--factor F] [--seed S]
                                  [--robots NAME ...] [--max-joints J] [--grid]

For every limb of every catalogue robot (the limbs ``bench/catalogue.py`` sweeps,
the same way), sweeps with singscan's default method at ``N`` samples, with
scrambled Sobol' at ``N`` and with Sobol' at ``F·N`` (default 10), and reports
every family the default missed.  A family of the ``F·N`` sweep with ``h`` hits
(distinct samples refined onto it) is expected to get ``h/F`` hits at ``N``: when
that is below ``singscan.singular_set.families.FEW_HITS``, missing it at ``N`` is the budget's
limit (a family found that thinly carries the ``coverage`` note), and the miss is
listed as *thin*; any other miss is a *failure*.  ``--grid`` also sweeps a grid of
about ``N`` points (the default for ≤ 3 joints before issue 23), measured in the
same run, to show what the grid missed.

Families match when they state the same thing: the same fixed joints at values
within ``VALUE_TOL`` and the same joints depended on, or the reference family's
example point satisfies the other family's fixed values (a fragment of it).  A
reference family with a refined point within ``NEAR`` of a default family's point
is reported as *described differently* (the default found that set and named it
otherwise: a different codimension or defining joints), not as a miss.
Exit status 1 when a failure is found.  CPU heavy: run it with ``nice``.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from catalogue import sweep_robot  # noqa: E402

#: A reference family with a point this close (max-norm, rad) to a point of a default
#: family was found by the default and described differently (not a miss).
NEAR = 0.05


def _fixed(f: dict) -> dict[str, float]:
    return {x["joint"]: float(x["value"]) for x in f["fixed"]}


def _close(a: float, b: float, tol: float) -> bool:
    d = abs(a - b)
    return d <= tol or abs(d - 2 * math.pi) <= tol


def matches(f: dict, g: dict, tol: float) -> bool:
    """Does family ``g`` (of another sweep) state the set ``f`` states?"""
    ff, gf = _fixed(f), _fixed(g)
    if set(ff) == set(gf) and all(_close(ff[k], gf[k], tol) for k in ff):
        if set(f["depends_on"]) == set(g["depends_on"]) or ff:
            return True
    if gf and all(k in f["joints_q"] for k in gf):
        # f's point lies on g's equations: f is a piece of g (or g of f's set).
        return all(_close(f["joints_q"][k], v, tol) for k, v in gf.items())
    return False


def _families(entry: dict) -> list[dict]:
    res = entry.get("result")
    if res is None:
        return []
    out = []
    for f, pts in zip(res["families"], entry.get("points", [[]] * len(res["families"]))):
        f = dict(f)
        f["joints_q"] = dict(zip(entry["joints"], f["example_q"]))
        f["points"] = np.array(pts or [f["example_q"]])
        out.append(f)
    return out


def nearest(f: dict, families: list[dict]) -> tuple[float, str]:
    """The smallest max-norm distance (joint units, angles wrapped) from a point of
    ``f`` to a point of any of ``families``, and that family's label."""
    best, label = math.inf, ""
    for g in families:
        d = f["points"][:, None, :] - g["points"][None, :, :]
        d = np.abs((d + math.pi) % (2 * math.pi) - math.pi).max(axis=2).min()
        if d < best:
            best, label = float(d), g["label"]
    return best, label


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime


def main() -> int:
    from singscan.model.loading import _example_robot_data_names
    from singscan.singular_set.families import FEW_HITS, VALUE_TOL

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2048)
    ap.add_argument("--factor", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robots", nargs="*")
    ap.add_argument("--max-joints", type=int, default=None, help="only limbs this small")
    ap.add_argument("--grid", action="store_true", help="also a grid of about N points")
    args = ap.parse_args()
    n, big = args.samples, args.samples * args.factor
    names = args.robots or _example_robot_data_names()
    print(f"load: {os.getloadavg()[0]:.2f} (1-min average) at start", flush=True)
    runs = {"default": (None, n), "sobol": ("sobol", n), f"sobol x{args.factor}": ("sobol", big)}
    if args.grid:
        runs["grid"] = ("grid", n)
    spent = {k: [0.0, 0.0] for k in runs}
    failures = thin = limbs = described = 0
    grid_missed = 0
    for name in names:
        swept = {}
        for key, (method, count) in runs.items():
            w0, c0 = time.perf_counter(), _cpu()
            swept[key] = sweep_robot(name, count, args.seed, method, args.max_joints, points=True)
            spent[key][0] += time.perf_counter() - w0
            spent[key][1] += _cpu() - c0
        if "error" in swept["default"]:
            print(f"{name}: not loadable: {swept['default']['error']}", flush=True)
            continue
        for i, entry in enumerate(swept["default"]["limbs"]):
            limbs += 1
            mine = _families(entry)
            line = [f"{name} · {entry['limb']} ({len(entry['joints'])}):"]
            line.append(f"default {len(mine)}")
            for key in runs:
                if key == "default":
                    continue
                other = swept[key]["limbs"][i]
                ref = _families(other)
                line.append(f"{key} {len(ref)}")
                if key == "grid":
                    # What the old default missed of the default's families.
                    lost = [f for f in mine if not any(matches(f, g, VALUE_TOL) for g in ref)]
                    grid_missed += len(lost)
                    for f in lost:
                        hits = f["coverage"]["hits"]
                        line.append(f"\n    grid misses {f['label']!r} ({hits} hits)")
                    for g in ref:
                        if not any(matches(g, f, VALUE_TOL) for f in mine):
                            hits = g["coverage"]["hits"]
                            line.append(f"\n    grid alone: {g['label']!r} ({hits} hits)")
                    continue
                scale = n / (n if key == "sobol" else big)
                for f in ref:
                    if any(matches(f, g, VALUE_TOL) for g in mine):
                        continue
                    expect = f["coverage"]["hits"] * scale
                    gap, label = nearest(f, mine)
                    if gap <= NEAR:
                        described += 1
                        line.append(
                            f"\n    described differently: {key}'s {f['label']!r} is the "
                            f"default's {label!r} (points {gap:.2g} apart)"
                        )
                        continue
                    why = "thin" if expect < FEW_HITS else "FAILURE"
                    thin += why == "thin"
                    failures += why == "FAILURE"
                    line.append(
                        f"\n    {why}: default misses {key}'s {f['label']!r} "
                        f"({f['coverage']['hits']} hits there, {expect:.1f} expected at {n}; "
                        f"nearest default point {gap:.2g} away)"
                    )
            print(" ".join(line), flush=True)
    print(
        f"{limbs} limbs; misses: {failures} failures, {thin} thin (below {FEW_HITS} hits); "
        f"{described} found but described differently"
    )
    if args.grid:
        print(f"the grid at about {n} points misses {grid_missed} of the default's families")
    for key, (wall, cpu) in spent.items():
        print(f"time {key}: wall {wall:.1f} s, CPU {cpu:.1f} s")
    print(f"load: {os.getloadavg()[0]:.2f} (1-min average) at end")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
