"""The same sweep on 1 local worker, 2 local workers and a 2-worker Dask LocalCluster.

    python bench/cluster_speed.py [--robot ur5] [--samples N] [--tasks M]

Prints, measured in the same run:

* the sweep rate (samples/s, whole sweep: evaluation, refinement,
  classification) of ``run_sweep`` with 1 worker — the baseline — and with 2
  local worker processes, and of ``sweep_on`` a ``LocalCluster(n_workers=2)``
  (cold: the workers' first sweep, which builds the robot and loads the
  compiled kernel in each worker; warm: the same sweep again), each with its
  ratio to the baseline, and a check that every run gave the same JSON
  (timing fields aside);
* the per-task overhead of the cluster: ``M`` tasks of one 64-sample chunk
  each (the robot recipe travels inside each task, as in a real sweep), minus
  the compute time of that chunk measured in this process, and what fraction
  of a task of ``engines.TASK_SAMPLES`` samples that overhead is;
* from the 1-worker per-core rate, what 10¹⁰ samples take on 64 cores.

The machine these run on is shared: compare ratios, not absolute figures.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

# The Dask workers start as a user's Python does: writing and reusing bytecode
# (an environment that sets PYTHONDONTWRITEBYTECODE recompiles every source at
# every start, ~0.1 s of the cold figures).
DONT_WRITE_BYTECODE = os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

REPO = Path(__file__).resolve().parents[1]
# This file is named like the `distributed` package: keep its folder off the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent]
sys.path.insert(0, str(REPO / "src"))

from singscan.classify.analysis import Settings, generic_rank  # noqa: E402
from singscan.engines.driver import (  # noqa: E402
    TASK_SAMPLES,
    DaskEngine,
    run_sweep,  # noqa: E402
    sweep_on,
)
from singscan.model.loading import load_robot  # noqa: E402
from singscan.sampling.plan import make_plan  # noqa: E402
from singscan.sweep.chunk import run_chunk  # noqa: E402
from singscan.sweep.result import SweepSettings  # noqa: E402
from singscan.sweep.tasks import make_task, run_task  # noqa: E402


def comparable(res) -> str:
    d = json.loads(json.dumps(res.to_json()))
    for key in ("elapsed_s", "configs_per_s"):
        d["summary"].pop(key)
    d["settings"].pop("workers")
    return json.dumps(d, sort_keys=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="ur5")
    ap.add_argument("--samples", type=int, default=4_000_000)
    ap.add_argument("--tasks", type=int, default=200, help="tasks for the overhead figure")
    args = ap.parse_args()

    robot = load_robot(args.robot)
    plan = make_plan(robot.limits, "sobol", args.samples, None, 0)
    print(f"{args.robot}: {plan.total:,} Sobol samples in {plan.chunks} chunks of {plan.chunk:,}")
    if DONT_WRITE_BYTECODE is not None:
        print("PYTHONDONTWRITEBYTECODE was set; the Dask workers start without it (as a user's)")
    rows = []

    def report(name: str, res, rate_of: float | None = None) -> float:
        rate = res.samples / res.elapsed
        base = rate_of or rate
        rows.append((name, res.samples, res.elapsed, rate, rate / base))
        print(f"  {name:<28} {res.elapsed:7.2f} s {rate:12,.0f} samples/s  ×{rate / base:.2f}")
        return rate

    run_sweep(robot, make_plan(robot.limits, "sobol", 2000, None, 0))  # load compiled code
    one = run_sweep(robot, plan, workers=1)
    base = report("1 local worker (baseline)", one)
    two = run_sweep(robot, plan, workers=2)
    report("2 local workers", two, base)
    t0 = time.perf_counter()
    engine = DaskEngine("local:2")
    start = time.perf_counter() - t0
    try:
        cold = sweep_on(engine, robot, plan)
        report("LocalCluster(2), cold", cold, base)
        warm = sweep_on(engine, robot, plan)
        report("LocalCluster(2), warm", warm, base)
        print(f"  LocalCluster(2) start: {start:.2f} s")
        same = {comparable(r) for r in (one, two, cold, warm)}
        print(f"  same JSON from all four runs (timing aside): {len(same) == 1}")

        # Per-task overhead: tiny tasks, each carrying the recipe like a real one.
        tiny = make_plan(robot.limits, "sobol", 64 * args.tasks, None, 1, chunk=64)
        settings, sweep = Settings(), SweepSettings()
        rg = generic_rank(robot, settings.tol)
        task = make_task(robot, tiny, settings, sweep, rg)
        t0 = time.perf_counter()
        for i in range(20):
            run_chunk(robot, tiny, i, settings, sweep, rg)
        compute = (time.perf_counter() - t0) / 20
        run_task_warm = engine.client.map(run_task, [task] * 2, [[0], [1]], pure=False)
        engine.client.gather(run_task_warm)  # build the robot in both workers first
        t0 = time.perf_counter()
        futures = [
            engine.client.submit(run_task, task, [i], pure=False) for i in range(tiny.chunks)
        ]
        engine.client.gather(futures)
        wall = time.perf_counter() - t0
        per_task = wall * engine.workers / tiny.chunks - compute
        task_seconds = TASK_SAMPLES / (base)
        print(
            f"  per-task overhead: {per_task * 1e3:.2f} ms (wall {wall:.2f} s for "
            f"{tiny.chunks} tasks on {engine.workers} workers, minus {compute * 1e3:.2f} ms "
            "compute each)"
        )
        print(
            f"  a task of {TASK_SAMPLES:,} samples ≈ {task_seconds:.2f} s at the baseline "
            f"per-core rate: overhead {100 * per_task / task_seconds:.2f} %"
        )
    finally:
        engine.close()
    hours = 1e10 / (64 * base) / 3600
    print(
        f"  10^10 samples on 64 cores at {base:,.0f} samples/s per core: {hours:.1f} h "
        f"({1e10 / base / 3600:.0f} core-hours)"
    )


if __name__ == "__main__":
    main()
