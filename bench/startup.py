"""Fixed costs users feel: wall time of short ``singscan`` commands, each in a
fresh process (the installed console script next to this interpreter).

    python bench/startup.py [--repeat 5]

Every child runs with ``PYTHONDONTWRITEBYTECODE`` removed from its environment,
as a user's Python runs (it writes and reuses bytecode; with the variable set,
each start recompiles singscan's sources, ~0.1 s).

Prints the machine's load (``os.getloadavg``) before and after, and for each
command the median and min wall time and the median CPU time of ``--repeat``
runs (after one untimed warm-up run that fills the on-disk cache and numba's
cache, as any second use would):

* ``singscan --help``                        (target ≤ 0.3 s)
* ``singscan check ur5`` regular / singular  (targets ≤ 0.4 s / ≤ 1 s)
* ``singscan sweep ur5 --samples 1000``      (target ≤ 0.4 s)
* the same sweep with ``SINGSCAN_CACHE=0``   (what the cache saves)
* in-process figures: importing numba and loading the compiled kernels, and
  starting a forked pool of 2 workers (the inputs of ``--workers auto``);
* the floor of the 1e3-sample sweep: the interpreter, numpy, pinocchio,
  singscan and the model load, the sweep's own work and its classification,
  each timed inside a fresh process, and the heavy modules it imported (none of
  numba, scipy.stats, scipy.optimize, matplotlib, dask is expected).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SINGSCAN = str(Path(sys.executable).with_name("singscan"))
REGULAR = "0.3 -1.2 1.4 -0.6 1.1 0.4"
SINGULAR = "0.3 -1.2 1.4 -0.6 0 0.4"  # θ5 = 0: the UR5 wrist singularity

COMMANDS = [
    ("singscan --help", [SINGSCAN, "--help"], {}, 0.3),
    ("check ur5 (regular)", [SINGSCAN, "check", "ur5", "--q", REGULAR], {}, 0.4),
    ("check ur5 (singular)", [SINGSCAN, "check", "ur5", "--q", SINGULAR], {}, 1.0),
    ("sweep ur5 --samples 1000", [SINGSCAN, "sweep", "ur5", "--samples", "1000"], {}, 0.4),
    (
        "  same, SINGSCAN_CACHE=0",
        [SINGSCAN, "sweep", "ur5", "--samples", "1000"],
        {"SINGSCAN_CACHE": "0"},
        None,
    ),
]


#: The children's environment: this one without PYTHONDONTWRITEBYTECODE.
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall seconds, CPU seconds user + system) of one run of ``cmd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env={**CHILD_ENV, **env}, capture_output=True, check=False)
    dt = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dt, cpu


def in_process(repeat: int) -> list[tuple[str, float]]:
    code = r"""
import time, numpy as np
t0 = time.perf_counter()
from singscan.kernels.backend import require_numba
nb = require_numba()
t1 = time.perf_counter()
from singscan.model.loading import load_robot
from singscan import kernels
r = load_robot("ur5")
kernels.evaluate(r, r.sample(np.random.default_rng(0), 64), 6, 1e-6, backend="numba")
t2 = time.perf_counter()
import multiprocessing as mp
t3 = time.perf_counter()
with mp.get_context("fork").Pool(2) as pool:
    pool.map(abs, [1, 2])
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t4 - t3)
"""
    rows: list[list[float]] = []
    for _ in range(repeat):
        out = subprocess.run(
            [sys.executable, "-c", code], env=CHILD_ENV, capture_output=True, text=True
        )
        if out.returncode != 0:
            return []
        rows.append([float(x) for x in out.stdout.split()])
    names = ["import numba", "first numba call (cached code)", "fork pool of 2 + 1 task"]
    return [(n, statistics.median(col)) for n, col in zip(names, zip(*rows))]


FLOOR = r"""
import time
t0 = time.perf_counter()
import numpy
t1 = time.perf_counter()
import pinocchio
t2 = time.perf_counter()
from singscan.model.loading import load_robot
t3 = time.perf_counter()
robot = load_robot("ur5")
t4 = time.perf_counter()
from singscan.sampling.plan import make_plan
from singscan.engines.driver import run_sweep
t5 = time.perf_counter()
res = run_sweep(robot, make_plan(robot.limits, None, 1000, None, 0))
t6 = time.perf_counter()
import sys
heavy = sorted(m for m in ("numba", "scipy.stats", "scipy.optimize", "matplotlib", "dask")
               if m in sys.modules)
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5 - res.classification_s,
      res.classification_s, ",".join(heavy) or "-")
"""


def floor(repeat: int) -> list[tuple[str, float]]:
    """Where a 10³-sample UR5 sweep's time goes, in a fresh process (medians)."""
    base: list[float] = []
    rows: list[list[float]] = []
    heavy = set()
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], env=CHILD_ENV, check=True)
        base.append(time.perf_counter() - t0)
        out = subprocess.run(
            [sys.executable, "-c", FLOOR], env=CHILD_ENV, capture_output=True, text=True
        )
        if out.returncode != 0:
            return []
        *nums, mods = out.stdout.split()
        rows.append([float(x) for x in nums])
        heavy.add(mods)
    names = [
        "  import numpy",
        "  import pinocchio",
        "  import singscan (loading)",
        "  load ur5 (example-robot-data)",
        "  import the sweep modules",
        "  sweep 1e3: evaluate+refine+group",
        "  sweep 1e3: classification",
    ]
    meds = [statistics.median(col) for col in zip(*rows)]
    out = [("python -c pass (interpreter)", statistics.median(base))]
    out += list(zip(names, meds))
    print(f"  heavy modules imported by a 1e3 sweep: {', '.join(sorted(heavy))}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    unset = "PYTHONDONTWRITEBYTECODE" in os.environ
    print(
        "children run with PYTHONDONTWRITEBYTECODE "
        + ("removed from their environment" if unset else "unset (as here)")
        + " (bytecode written and reused, as a user's Python does)"
    )
    # CPU time (user + system) is what a loaded machine inflates least: on an
    # idle machine wall ≈ CPU for these single-threaded commands.
    print(f"{'command':28} {'wall med':>9} {'min':>7} {'CPU med':>8} {'target':>7}")
    for name, cmd, env, target in COMMANDS:
        wall(cmd, env)  # warm-up: caches filled, files in the page cache
        runs = [wall(cmd, env) for _ in range(args.repeat)]
        med = statistics.median(t for t, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        verdict = "" if target is None else ("ok" if med <= target else "ABOVE")
        tgt = "" if target is None else f"≤{target:g}"
        low = min(t for t, _ in runs)
        print(f"{name:28} {med:9.3f} {low:7.3f} {cpu:8.3f} {tgt:>7} {verdict}", flush=True)
    for name, value in in_process(args.repeat):
        print(f"{name:28} {value:9.3f}")
    print("the floor of a 1e3-sample UR5 sweep, in-process parts (median s):")
    for name, value in floor(args.repeat):
        print(f"{name:36} {value:9.3f}")
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
