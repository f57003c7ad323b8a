"""Where each command's time goes, stage by stage, for one or two source trees,
against the naive baseline measured in the same run.

    python bench/where_time_goes.py [--before /work/main/src] [--repeat 3]
        [--commands sweep-1k,sweep-1m,structure,report,servo]

Each command runs in a fresh process (the tree's ``src`` on ``PYTHONPATH``,
bytecode kept as a user's Python keeps it), under a small harness that wraps
the functions of each stage and charges the CPU time
(:func:`time.process_time`) to the innermost stage running:

* start-up: the interpreter and the imports of the CLI before the command runs;
* model: loading the robot (``cli.common.robot_from_options`` / ``limbs_from_options``);
* kernel: evaluating the sweep's chunks (``sweep.run_chunk``, less what it refines);
* refinement: ``singular_set.refine_many`` (onto σ = 0) and ``normals`` (the
  refined points' normals; the normal spaces of the grouping count there too);
* grouping: ``grouping.group``;
* classification: ``classify.classify_many`` (the probes);
* structure: ``structure.family_structure`` / ``axis_structure`` (less their
  classifications and refinements);
* report: the pictures and the page (``html_report.family_views``,
  ``render_html``, ``plot.require_matplotlib``: importing matplotlib);
* other: the rest (imports made on the way, JSON, the command's own work).

The harness sees the command's own process: with ``--workers 2`` its stages
are the serial part, and the worker processes' CPU is one more row.  Printed
per command and tree: the median over ``--repeat`` runs of each stage's CPU
seconds, of the whole process's CPU and of its wall time (after one warm-up run
that fills the on-disk caches), and the baseline: a Python loop of
``pinocchio.computeFrameJacobian`` plus one batched ``numpy.linalg.svd``, timed
here on the same number of configurations as the sweep (CPU s).  The load
average is printed before and after: on a shared machine read the CPU columns
and the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: Stage name → "module:function" wrapped in the child.
STAGES = {
    "model": [
        "singscan.cli.common:robot_from_options",
        "singscan.cli.common:limbs_from_options",
        "singscan.model.loading:load_robot",
        "singscan.model.loading:load_limbs",
    ],
    "kernel": ["singscan.sweep.chunk:run_chunk"],
    "refinement": [
        "singscan.singular_set.refinement:refine_many",
        "singscan.singular_set.refinement:normals",
    ],
    "grouping": ["singscan.singular_set.grouping:group"],
    "classification": [
        "singscan.classify.classification:classify_many",
        "singscan.classify.classification:probe_many",
    ],
    "structure": [
        "singscan.singular_set.structure:family_structure",
        "singscan.singular_set.structure:axis_structure",
    ],
    "report": [
        "singscan.report.html:family_views",
        "singscan.report.html:render_html",
        "singscan.plot.draw:require_matplotlib",
    ],
}
ORDER = ["start-up", "model", "kernel", "refinement", "grouping", "classification"]
ORDER += ["structure", "report", "other"]

#: The harness run in the child: wraps the stage functions, runs the CLI,
#: writes the stage times to the file named by $WHERE_TIME_OUT.
CHILD = r"""
import importlib, json, os, sys, time, types
stages = json.loads(os.environ["WHERE_TIME_STAGES"])
t_start = time.process_time()
import singscan.cli as cli
acc = {k: 0.0 for k in stages}
stack = []
def wrap(name, fn):
    def inner(*a, **k):
        now = time.process_time()
        if stack:
            acc[stack[-1][0]] += now - stack[-1][1]
        stack.append([name, now])
        try:
            return fn(*a, **k)
        finally:
            end = time.process_time()
            top = stack.pop()
            acc[top[0]] += end - top[1]
            if stack:
                stack[-1][1] = end
    inner.__wrapped__ = fn
    return inner
originals = {}
for name, targets in stages.items():
    for t in targets:
        mod, fn = t.split(":")
        m = importlib.import_module(mod)
        if hasattr(m, fn):  # an older tree may lack it
            originals[getattr(m, fn)] = wrap(name, getattr(m, fn))
for m in list(sys.modules.values()):
    if isinstance(m, types.ModuleType) and m.__name__.startswith("singscan"):
        for k, v in list(vars(m).items()):
            try:
                hit = v in originals
            except TypeError:
                continue
            if hit:
                setattr(m, k, originals[v])
startup = time.process_time()
sys.argv = ["singscan"] + sys.argv[1:]
code = 0
try:
    cli.main()
except SystemExit as e:
    code = e.code or 0
acc["start-up"] = startup
acc["total"] = time.process_time()
import resource
ru = resource.getrusage(resource.RUSAGE_CHILDREN)
acc["workers"] = ru.ru_utime + ru.ru_stime
acc["other"] = acc["total"] - sum(
    v for k, v in acc.items() if k not in ("total", "other", "workers")
)
with open(os.environ["WHERE_TIME_OUT"], "w") as fh:
    json.dump({"stages": acc, "code": code}, fh)
"""

COMMANDS = {
    "sweep-1k": (["sweep", "ur5", "--samples", "1000", "--workers", "1", "--json"], 1000),
    "sweep-1m": (["sweep", "ur5", "--samples", "1000000", "--workers", "1", "--json"], 10**6),
    "sweep-1m-w2": (["sweep", "ur5", "--samples", "1000000", "--workers", "2", "--json"], 10**6),
    "sweep-10m": (["sweep", "ur5", "--samples", "10000000", "--workers", "1", "--json"], 10**7),
    "sweep-10m-w2": (
        ["sweep", "ur5", "--samples", "10000000", "--workers", "2", "--json"],
        10**7,
    ),
    "panda-1m": (["sweep", "panda", "--samples", "1000000", "--workers", "1", "--json"], 10**6),
    "panda-10m": (["sweep", "panda", "--samples", "10000000", "--workers", "1", "--json"], 10**7),
    "plain-200k": (["sweep", "ur5", "--samples", "200000", "--workers", "1", "--json"], 200_000),
    "structure": (
        ["sweep", "ur5", "--samples", "200000", "--workers", "1", "--structure", "--json"],
        200_000,
    ),
    "report": (["report", "ur5", "--out", "where_time_report.html"], 100_000),
    "servo": (["servo-thresholds", "ur5"], 0),
}


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def baseline_cpu(name: str, n: int) -> float:
    """CPU s of a Pinocchio frame-Jacobian loop + one batched SVD over ``n`` configurations."""
    import numpy as np
    import pinocchio as pin

    sys.path.insert(0, str(REPO / "src"))
    from singscan.kernels.reference import pinocchio_configurations
    from singscan.model.loading import load_robot

    robot = load_robot(name)
    model, fid = robot.model, robot.frame_id
    data = model.createData()
    total = 0.0
    for lo in range(0, n, 100_000):
        k = min(100_000, n - lo)
        Q = robot.sample(np.random.default_rng(lo), k)
        t0 = time.process_time()
        Qp = pinocchio_configurations(robot, Q)
        J6 = np.empty((k, 6, model.nv))
        for i in range(k):
            J6[i] = pin.computeFrameJacobian(model, data, Qp[i], fid, pin.LOCAL_WORLD_ALIGNED)
        J = J6[:, robot.rows][:, :, robot.idx_v] * robot.row_scale[:, None]
        np.linalg.svd(J, compute_uv=False)
        total += time.process_time() - t0
    return total


def run_once(src: str, args: list[str], where: Path, cache: Path) -> dict:
    out = where / "stages.json"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(
        PYTHONPATH=src,
        WHERE_TIME_OUT=str(out),
        WHERE_TIME_STAGES=json.dumps(STAGES),
        SINGSCAN_CACHE_DIR=str(cache),
    )
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-c", CHILD, *args],
        cwd=where,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(args)} failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    data = json.loads(out.read_text())
    data["stages"]["wall"] = wall
    return data["stages"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", default="/work/main/src", help="reference tree's src ('' for none)")
    ap.add_argument("--after", default=str(REPO / "src"))
    ap.add_argument("--commands", default="sweep-1k,structure,plain-200k,report,servo")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="no warm-up run (empty caches)")
    args = ap.parse_args()
    import tempfile

    print(f"load average before: {load()}   cpus {os.cpu_count()}")
    trees = [("before", args.before)] if args.before else []
    trees.append(("after", args.after))
    base_cache: dict[tuple[str, int], float] = {}
    done: dict[str, dict[str, dict[str, float]]] = {}
    print("caches: " + ("cold (each run its own empty cache: model, ranks, verdicts)" if args.cold
                        else "warm (after one warm-up run of the same command)"))  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for cname in args.commands.split(","):
            cmd, n = COMMANDS[cname]
            robot = cmd[1]
            if n and (robot, n) not in base_cache:
                base_cache[(robot, n)] = baseline_cpu(robot, n)
            print(f"\n== {cname}: singscan {' '.join(cmd)}")
            if n:
                print(f"   baseline (Pinocchio loop + SVD, {n:,} configs, same run): "
                      f"{base_cache[(robot, n)]:.3f} s CPU")  # fmt: skip
            rows = {}
            caches: dict[str, list[Path]] = {}
            for tree, src in trees:
                where = Path(tmp) / f"{cname}-{tree}"
                where.mkdir()
                if args.cold:  # every run with a cache of its own, empty
                    caches[tree] = [where / f"cache{i}" for i in range(args.repeat)]
                else:  # one warm-up run fills the cache the others read
                    caches[tree] = [where / "cache"] * args.repeat
                    run_once(src, cmd, where, caches[tree][0])
            runs: dict[str, list[dict]] = {tree: [] for tree, _ in trees}
            for i in range(args.repeat):  # the trees in turn: a change of load hits both
                for tree, src in trees:
                    where = Path(tmp) / f"{cname}-{tree}"
                    runs[tree].append(run_once(src, cmd, where, caches[tree][i]))
            for tree, _ in trees:
                rows[tree] = {k: statistics.median(r[k] for r in runs[tree]) for k in runs[tree][0]}
                rows[tree]["all"] = statistics.median(r["total"] + r["workers"] for r in runs[tree])
            done[cname] = rows
            keys = ORDER + ["total", "workers", "wall"]
            print("   " + f"{'stage (CPU s, median)':24}" + "".join(f"{t:>10}" for t in rows))
            for k in keys:
                names = {"total": "this process (CPU)", "workers": "its worker processes"}
                label = names.get(k, k)
                print("   " + f"{label:24}" + "".join(f"{rows[t][k]:10.3f}" for t in rows))
            if n:
                b = base_cache[(robot, n)]
                print("   " + f"{'baseline / all CPU':24}"
                      + "".join(f"{b / rows[t]['all']:10.2f}" for t in rows))  # fmt: skip
    ratios(done)
    print(f"\nload average after: {load()}")


#: Issue 21's ratios: (label, numerator command, denominator command, key).
RATIOS = [
    ("structure / plain sweep (all CPU)", "structure", "plain-200k", "all"),
    ("Panda / UR5 at 10^6 (all CPU)", "panda-1m", "sweep-1m", "all"),
    ("Panda / UR5 at 10^7 (all CPU)", "panda-10m", "sweep-10m", "all"),
    ("1 / 2 workers at 10^7 (wall)", "sweep-10m", "sweep-10m-w2", "wall"),
]


def ratios(done: dict[str, dict[str, dict[str, float]]]) -> None:
    """The ratios the targets name, where both commands ran (medians' ratio)."""
    lines = [r for r in RATIOS if r[1] in done and r[2] in done]
    if lines:
        print("\n== ratios")
    for label, a, b, key in lines:
        cells = [f"{t:>8} {done[a][t][key] / done[b][t][key]:5.2f}" for t in done[a]]
        print("   " + f"{label:36}" + "".join(cells))


if __name__ == "__main__":
    main()
