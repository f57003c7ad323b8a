"""Speed of ``singscan path`` on a long UR5 trajectory, with the baseline of the same run.

    python bench/path_speed.py [--waypoints 1000000] [--repeat 3] [--before REV]
                               [--many 500 --many-waypoints 1000 --many-repeat 3]

Writes the smooth UR5 trajectory of ``bench/path_memory.py`` (every joint a
sum of slow sines, ≤ 0.01 rad per waypoint, so the default ``--step`` checks
each waypoint once; the wrist crosses ``wrist_2 = 0`` now and then) and
measures, each a median of ``--repeat`` runs:

* the baseline: the same waypoints through a Python loop of
  ``pinocchio.computeFrameJacobian`` and one batched ``numpy.linalg.svd`` per
  block of 8192 (the loop of ``bench/sweep_throughput.py``), in this process;
* ``singscan path ur5 FILE --json --margin-deg 1`` end to end in a fresh
  process: wall time, CPU time (``os.wait4``), peak RSS, waypoints/s, and the
  ratio of its rate to the baseline's;
* with ``--before REV``, the same command on that git revision (exported
  with ``git archive``), once, for the before/after ratio, and its stage
  breakdown;
* where the time goes, in one more process that times each stage inside:
  start-up (interpreter and imports), model, CSV read, kernel (the checked
  points' Jacobians and measures), search (crossings, the Weyl and gimbal
  screens, dips), clearance (certified radii and the nearest singularity),
  classification (of the events) and report (the JSON);
* with ``--many N``, ``singscan path ur5 DIR`` on N files of
  ``--many-waypoints`` waypoints each, in one process (the many-trajectory
  form), a median of ``--many-repeat`` runs, beside the baseline on the same
  waypoints, the same with ``--workers auto`` (files shared among the cores), and
  where each file's time goes (the walk: reading, kernel,
  search and clearance; the classification of events and worst points; the
  nearest-singularity search), before (``--before``) and after.

The machine is shared and noisy: compare the ratios, and the CPU time with the
wall time (a wall far above the CPU means the process waited for a core).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

from path_memory import JOINTS, write_trajectory  # noqa: E402


def write_clear(path: Path, K: int) -> None:
    """A smooth K-waypoint UR5 trajectory that crosses no singularity (wrist_2
    stays in [0.9, 1.5], the elbow in [0.9, 1.9]): only the screens and the
    search next to each block's lowest point run."""
    rng = np.random.default_rng(1)
    freq = rng.uniform(0.2, 1.0, size=6) * 2 * np.pi / 2000.0
    amp = np.array([1.0, 0.3, 0.5, 0.5, 0.3, 1.5])
    base = np.array([0.3, -1.2, 1.4, -1.0, 1.2, 0.0])
    with path.open("w") as fh:
        fh.write(",".join(JOINTS) + "\n")
        for lo in range(0, K, 100_000):
            k = np.arange(lo, min(K, lo + 100_000))[:, None]
            np.savetxt(fh, base + amp * np.sin(freq * k), fmt="%.9f", delimiter=",")


def baseline_seconds(csv: Path) -> tuple[float, float]:
    """Wall and CPU seconds of the Pinocchio loop + batched SVD over every
    waypoint of ``csv`` (reading the CSV not timed)."""
    import pinocchio as pin

    from singscan import load_robot

    robot = load_robot("ur5")
    Q = np.loadtxt(csv, delimiter=",", skiprows=1)
    model, fid = robot.model, robot.frame_id
    data = model.createData()
    t0, c0 = time.perf_counter(), time.process_time()
    for lo in range(0, len(Q), 8192):
        part = Q[lo : lo + 8192]
        J6 = np.empty((len(part), 6, model.nv))
        for k in range(len(part)):
            J6[k] = pin.computeFrameJacobian(model, data, part[k], fid, pin.LOCAL_WORLD_ALIGNED)
        J = J6[:, robot.rows][:, :, robot.idx_v] * robot.row_scale[:, None]
        np.linalg.svd(J, compute_uv=False)
    return time.perf_counter() - t0, time.process_time() - c0


def run(src: Path, args: list[str]) -> dict:
    """Wall, CPU, peak RSS and exit code of one ``singscan`` run of the tree ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src))
    code = "import sys; from singscan.cli import main; main(sys.argv[1:])"
    with tempfile.TemporaryFile() as out:
        t0 = time.perf_counter()
        p = subprocess.Popen(
            [sys.executable, "-c", code, *args], stdout=out, stderr=subprocess.PIPE, env=env
        )
        assert p.stderr is not None
        err = p.stderr.read()
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
    rc = os.waitstatus_to_exitcode(status)
    if rc not in (0, 1):
        print(f"    (exit {rc}: {err.decode(errors='replace').strip()[-300:]})")
    return {
        "wall": wall,
        "cpu": usage.ru_utime + usage.ru_stime,
        "rss_mb": usage.ru_maxrss / 1024.0,
        "rc": rc,
    }


STAGES_CHILD = r"""
import sys, time, json
time.perf_counter = time.process_time  # CPU seconds: the machine may be shared
t_start = time.perf_counter()
import singscan.cli, singscan.path.check, singscan.report, singscan.trajectory.waypoints
import singscan.path.walk as pw, singscan.path.clearance as pc, singscan.trajectory.csv_rows as tc
from singscan import load_robot
t_import = time.perf_counter()
spent = {}
def timed(name, fn):
    def inner(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
    return inner
def timed_iter(name, fn):
    def inner(*a, **k):
        it = fn(*a, **k)
        while True:
            t = time.perf_counter()
            try:
                x = next(it)
            except StopIteration:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
                return
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
            yield x
    return inner
pw.measure_checked = timed("kernel", pw.measure_checked)
pw.search_ratio = timed("search", pw.search_ratio)
pw.search_gimbal = timed("search", pw.search_gimbal)
pw.Dips.step = timed("search", pw.Dips.step)
if hasattr(pw.Walk, "settle_worst"):  # the worst-point searches left to the end
    pw.Walk.settle_worst = timed("search", pw.Walk.settle_worst)
pw.Walk.classify_events = timed("classification", pw.Walk.classify_events)
pc.ClearanceScan.advance = timed("clearance", pc.ClearanceScan.advance)
pc.nearest_within = timed("nearest", pc.nearest_within)
if hasattr(pc, "nearest_searches"):
    pc.nearest_searches = timed("nearest", pc.nearest_searches)
tc.TrajectoryFile.blocks = timed_iter("CSV read", tc.TrajectoryFile.blocks)
t0 = time.perf_counter()
robot = load_robot("ur5")
t_model = time.perf_counter()
traj = singscan.trajectory.waypoints.open_trajectory(sys.argv[1], robot, False)
res = singscan.path.check.check_path(robot, traj, clearance=True, clearance_margin=0.0174533)
t_check = time.perf_counter()
import io
singscan.report.write_path_json(res, io.StringIO(), False)
t_report = time.perf_counter()
out = {"start": t_start, "imports": t_import - t_start, "model": t_model - t0, **spent,
       "check (all)": t_check - t_model, "report": t_report - t_check}
print(json.dumps(out))
"""


def stages(csv: Path, src: Path = REPO / "src") -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    p = subprocess.run(
        [sys.executable, "-c", STAGES_CHILD, str(csv)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["interpreter"] = out.pop("start")
    return out


MANY_CHILD = r"""
import sys, time, json
from pathlib import Path
time.perf_counter = time.process_time
t_start = time.perf_counter()
import singscan.cli, singscan.path, singscan.path.many as pm, singscan.path.walk as pw
import singscan.path.clearance as pc
from singscan import load_robot
t_import = time.perf_counter()
spent = {}
def timed(name, fn):
    def inner(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
    return inner
pw.Walk.run = timed("walk (read, kernel, search, clearance)", pw.Walk.run)
pw.Walk.classify_events = timed("classification", pw.Walk.classify_events)
pw.Walk.analyse = timed("classification", pw.Walk.analyse)
if hasattr(pm, "_analyse_events"):
    pm._analyse_events = timed("classification", pm._analyse_events)
    pm._search_nearest = timed("nearest", pm._search_nearest)
pc.nearest_within = timed("nearest", pc.nearest_within)
robot = load_robot("ur5")
files = pm.expand_sources([sys.argv[1]])
t0 = time.perf_counter()
many = pm.check_paths(robot, files)
t1 = time.perf_counter()
n = len(files)
out = {"imports": t_import - t_start, "per file: all": (t1 - t0) / n}
out.update({f"per file: {k}": v / n for k, v in spent.items()})
print(json.dumps(out))
"""


def many_stages(folder: Path, src: Path = REPO / "src") -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    p = subprocess.run(
        [sys.executable, "-c", MANY_CHILD, str(folder)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(p.stdout.strip().splitlines()[-1])


def export_tree(rev: str, into: Path) -> Path:
    """The ``src`` of git revision ``rev``, exported under ``into``."""
    into.mkdir(exist_ok=True)
    arch = subprocess.run(
        ["git", "-C", str(REPO), "archive", rev, "src"], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(into)], input=arch.stdout, check=True)
    return into / "src"


def baseline_many(files: list[Path]) -> tuple[float, float]:
    """:func:`baseline_seconds` over every waypoint of ``files`` (one block each)."""
    wall = cpu = 0.0
    for f in files:
        w, c = baseline_seconds(f)
        wall, cpu = wall + w, cpu + c
    return wall, cpu


def show(label: str, st: dict) -> None:
    print(f"  {label} (one run, CPU s): " + ", ".join(f"{k} {v:.3f}" for k, v in st.items()))


def write_many(folder: Path, count: int, waypoints: int) -> list[Path]:
    """``count`` short UR5 trajectories (slices of the smooth generator, shifted)."""
    rng = np.random.default_rng(1)
    freq = rng.uniform(0.2, 1.0, size=6) * 2 * np.pi / 2000.0
    amp = np.array([1.0, 0.6, 1.2, 0.8, 0.9, 1.5])
    base = np.array([0.0, -1.2, 1.4, -1.0, 0.0, 0.0])
    paths = []
    for i in range(count):
        k = np.arange(i * 997, i * 997 + waypoints)[:, None]
        Q = base + amp * np.sin(freq * k)
        path = folder / f"motion_{i:04d}.csv"
        with path.open("w") as fh:
            fh.write(",".join(JOINTS) + "\n")
            np.savetxt(fh, Q, fmt="%.9f", delimiter=",")
        paths.append(path)
    return paths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--waypoints", type=int, default=1_000_000)
    ap.add_argument(
        "--trajectory",
        choices=["clear", "crossing"],
        default="clear",
        help="clear: no singularity crossed; crossing: bench/path_memory.py's (the wrist "
        "crosses wrist_2 = 0 about every 1200 waypoints, each event classified)",
    )
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--before", help="a git revision to time once beside this tree")
    ap.add_argument("--many", type=int, default=0, help="files for the many-trajectory run")
    ap.add_argument("--many-waypoints", type=int, default=1000)
    ap.add_argument("--many-repeat", type=int, default=3)
    ap.add_argument("--skip-single", action="store_true", help="only the many-file run")
    args = ap.parse_args()
    K = args.waypoints
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} (1 min)")
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "ur5.csv"
        if not args.skip_single:
            (write_clear if args.trajectory == "clear" else write_trajectory)(csv, K)
            run(REPO / "src", ["path", "ur5", str(csv), "--json"])  # warm caches
            base, e2e = [], []
            for _ in range(args.repeat):
                base.append(baseline_seconds(csv))
                e2e.append(
                    run(REPO / "src", ["path", "ur5", str(csv), "--json", "--margin-deg", "1"])
                )
            b = statistics.median(x[0] for x in base)
            bc = statistics.median(x[1] for x in base)
            wall = statistics.median(r["wall"] for r in e2e)
            cpu = statistics.median(r["cpu"] for r in e2e)
            rss = max(r["rss_mb"] for r in e2e)
            print(f"{K} waypoints ({args.trajectory}), median of {args.repeat}:")
            print(
                f"  baseline (Pinocchio loop + batched SVD): {b:.2f} s wall ({bc:.2f} s CPU) = "
                f"{K / b / 1e3:.0f} k/s wall, {K / bc / 1e3:.0f} k/s CPU"
            )
            print(
                f"  singscan path end to end: {wall:.2f} s wall ({cpu:.2f} s CPU) = "
                f"{K / wall / 1e3:.0f} k/s wall = {b / wall:.2f}x the baseline; "
                f"{K / cpu / 1e3:.0f} k/s CPU = {bc / cpu:.2f}x the baseline's CPU; "
                f"peak RSS {rss:.0f} MB"
            )
            if args.before:
                old = export_tree(args.before, Path(tmp) / "before")
                # Once to warm its caches: an exported tree has no numba cache,
                # and its first run compiles every kernel (~10 s).
                run(old, ["path", "ur5", str(csv), "--json"])
                r = run(old, ["path", "ur5", str(csv), "--json", "--margin-deg", "1"])
                print(
                    f"  {args.before}: {r['wall']:.2f} s wall ({r['cpu']:.2f} s CPU) = "
                    f"{K / r['wall'] / 1e3:.0f} k/s; this tree is {r['wall'] / wall:.1f}x faster "
                    f"({r['cpu'] / cpu:.1f}x in CPU)"
                )
                show(f"where the time goes at {args.before}", stages(csv, old))
            show("where the time goes", stages(csv))
        if args.many:
            folder = Path(tmp) / "many"
            folder.mkdir()
            files = write_many(folder, args.many, args.many_waypoints)
            total = args.many * args.many_waypoints
            run(REPO / "src", ["path", "ur5", str(files[0]), "--json"])  # warm caches
            base, runs = [], []
            for _ in range(args.many_repeat):
                base.append(baseline_many(files))
                runs.append(run(REPO / "src", ["path", "ur5", str(folder), "--json"]))
            b = statistics.median(x[0] for x in base)
            bc = statistics.median(x[1] for x in base)
            w = statistics.median(r["wall"] for r in runs)
            c = statistics.median(r["cpu"] for r in runs)
            print(
                f"{args.many} files of {args.many_waypoints} waypoints, "
                f"median of {args.many_repeat}:"
            )
            print(
                f"  baseline (Pinocchio loop + batched SVD, {total} waypoints): "
                f"{b:.2f} s wall ({bc:.2f} s CPU)"
            )
            print(
                f"  singscan path ur5 DIR in one process: {w:.2f} s wall ({c:.2f} s CPU) = "
                f"{c / args.many * 1e3:.1f} ms CPU per file, exit {runs[0]['rc']}; "
                f"{c / bc:.1f}x the baseline's CPU"
            )
            shared = [
                run(REPO / "src", ["path", "ur5", str(folder), "--json", "--workers", "auto"])
                for _ in range(args.many_repeat)
            ]
            ws = statistics.median(r["wall"] for r in shared)
            print(
                f"  the same with --workers auto ({os.cpu_count()} cores): {ws:.2f} s wall "
                f"= {w / ws:.2f}x faster than one process"
            )
            if args.before:
                old = export_tree(args.before, Path(tmp) / "before")
                run(old, ["path", "ur5", str(files[0]), "--json"])  # warm its caches
                # As many runs as this tree's: one run of either can be an outlier.
                olds = [
                    run(old, ["path", "ur5", str(folder), "--json"])
                    for _ in range(args.many_repeat)
                ]
                ow = statistics.median(r["wall"] for r in olds)
                oc = statistics.median(r["cpu"] for r in olds)
                print(
                    f"  {args.before}, median of {args.many_repeat}: {ow:.2f} s wall "
                    f"({oc:.2f} s CPU) = {oc / args.many * 1e3:.1f} ms CPU per file; "
                    f"this tree {oc / c:.1f}x less CPU"
                )
                show(f"where the time goes at {args.before}", many_stages(folder, old))
            show("where the time goes", many_stages(folder))
    print(f"load after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
