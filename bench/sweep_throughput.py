"""Throughput of ``singscan.kernels.evaluate`` against the naive baseline, and
the memory of a long chunked evaluation.

    python bench/sweep_throughput.py [--quick] [--samples N] [--big N] [--chunk N]

Prints, for the UR5 (task full, 6×6) and the Panda (6×7), configurations per
second of

* the baseline -- a Python loop of ``pinocchio.computeFrameJacobian`` (the
  configuration vectors built beforehand, selection and scaling vectorised
  afterwards) and one batched ``numpy.linalg.svd``;
* ``evaluate`` with each available backend (numba, numpy),

all measured in the same run, interleaved, best of ``--repeat`` rounds (these
machines are shared and noisy: compare the ratios, not the absolute figures),
with the accuracy of ``evaluate`` against the baseline's SVD on the same
configurations.  Then a ``--big`` (default 10⁷) sample evaluation done chunk
by chunk -- random configurations generated per chunk, only counters kept --
in a fresh child process per backend, whose peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) is reported; and, when
:mod:`singscan` provides ``run_sweep``, the end-to-end sweep rate with
1 and 2 workers.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

import singscan.kernels as kernels  # noqa: E402
from singscan.kernels.backend import numba_module  # noqa: E402
from singscan.kernels.reference import pinocchio_configurations  # noqa: E402
from singscan.model.loading import load_robot  # noqa: E402

ROBOTS = {"ur5": REPO / "robots" / "ur5.yaml", "panda": REPO / "robots" / "panda.yaml"}
TOL = 1e-6


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def baseline(robot, Q: np.ndarray, rg: int) -> tuple[np.ndarray, ...]:
    """The naive batched evaluation: Pinocchio loop + one batched SVD."""
    model, fid = robot.model, robot.frame_id
    data = model.createData()
    Qp = pinocchio_configurations(robot, Q)
    J6 = np.empty((len(Q), 6, model.nv))
    for k in range(len(Q)):
        J6[k] = pin.computeFrameJacobian(model, data, Qp[k], fid, pin.LOCAL_WORLD_ALIGNED)
    J = J6[:, robot.rows][:, :, robot.idx_v] * robot.row_scale[:, None]
    return kernels.measures(J, rg, TOL)


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def throughput(name: str, samples: int, repeat: int, backends: list[str]) -> dict:
    robot = load_robot(ROBOTS[name])
    rg = min(robot.m, robot.n)
    Q = robot.sample(np.random.default_rng(2024), samples)
    nbase = min(samples, 40_000)  # the baseline is slow: time it on fewer rows
    for b in backends:  # warm-up (numba: load or compile, kernel build)
        kernels.evaluate(robot, Q[:2000], rg, TOL, backend=b)
    best = {k: float("inf") for k in ["baseline"] + backends}
    results = {}
    for _ in range(repeat):  # interleaved rounds: noise hits everyone alike
        dt, ref = timed(lambda: baseline(robot, Q[:nbase], rg))
        best["baseline"] = min(best["baseline"], dt / nbase)
        for b in backends:
            dt, out = timed(lambda b=b: kernels.evaluate(robot, Q, rg, TOL, backend=b))
            best[b] = min(best[b], dt / samples)
            results[b] = out
    smax, smin, manip, rank = ref
    accuracy = {}
    for b, out in results.items():
        accuracy[b] = {
            "sigma_min_rel": float(np.max(np.abs(out.sigma_min[:nbase] / smin - 1.0))),
            "sigma_max_rel": float(np.max(np.abs(out.sigma_max[:nbase] / smax - 1.0))),
            "manip_rel": float(np.max(np.abs(out.manipulability[:nbase] / manip - 1.0))),
            "rank_mismatches": int(np.sum(out.rank[:nbase] != rank)),
            "singular": int(np.sum(out.rank < rg)),
        }
    return {
        "robot": name,
        "shape": f"{robot.m}x{robot.n}",
        "samples": samples,
        "baseline_samples": nbase,
        "rate": {k: 1.0 / v for k, v in best.items()},
        "accuracy": accuracy,
    }


def vm_hwm_mb() -> float:
    """Peak RSS of this process image (/proc VmHWM): unlike ru_maxrss, not
    inherited from the parent across fork + exec."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def big_child(name: str, total: int, chunk: int, backend: str) -> None:
    """Child process: evaluate ``total`` random samples chunk by chunk, counters only."""
    robot = load_robot(ROBOTS[name])
    rg = min(robot.m, robot.n)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    t_warm, _ = timed(
        lambda: kernels.evaluate(
            robot, robot.sample(np.random.default_rng(0), 256), rg, TOL, backend=backend
        )
    )  # numba: load the cached machine code
    rss0 = peak_rss_mb()
    seq = np.random.SeedSequence(7)
    count = singular = 0
    below = {1e-2: 0, 1e-4: 0, 1e-6: 0}
    t0 = time.perf_counter()
    for i in range(0, total, chunk):
        k = min(chunk, total - i)
        rng = np.random.default_rng(seq.spawn(1)[0])
        Q = lo + (hi - lo) * rng.random((k, robot.n))
        b = kernels.evaluate(robot, Q, rg, TOL, backend=backend)
        ratio = b.ratio
        count += k
        singular += int(np.count_nonzero(b.rank < rg))
        for edge in below:
            below[edge] += int(np.count_nonzero(ratio < edge))
    elapsed = time.perf_counter() - t0
    print(
        json.dumps(
            {
                "robot": name,
                "backend": backend,
                "samples": count,
                "chunk": chunk,
                "seconds": elapsed,
                "rate": count / elapsed,
                "warmup_seconds": t_warm,
                "singular": singular,
                "below": {f"{e:g}": v for e, v in below.items()},
                "rss_before_mb": rss0,
                "peak_rss_mb": peak_rss_mb(),
                "vm_hwm_mb": vm_hwm_mb(),
            }
        )
    )


def run_big(name: str, total: int, chunk: int, backend: str) -> dict:
    cmd = [sys.executable, __file__, "--child", name, str(total), str(chunk), backend]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def sweep_child(samples: int, workers: int) -> None:
    """Child process: one end-to-end ``run_sweep`` of the UR5; rate and memory."""
    from singscan import run_sweep
    from singscan.sampling.plan import make_plan

    robot = load_robot(ROBOTS["ur5"])
    plan = make_plan(robot.limits, "sobol", samples, None, 1)
    dt, res = timed(lambda: run_sweep(robot, plan, workers=workers))
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(
        json.dumps(
            {
                "workers": workers,
                "samples": samples,
                "seconds": dt,
                "rate": samples / dt,
                "families": [f.label(robot) for f in res.families],
                "peak_rss_mb": vm_hwm_mb(),
                "worker_peak_rss_mb": children,
            }
        )
    )


def sweep_rates(samples: int) -> list[dict]:
    """End-to-end ``singscan.run_sweep`` (sampling, evaluate, refinement,
    families, classification) with 1 and 2 workers, each in a fresh process so
    that its peak RSS (and its workers') is its own."""
    rows = []
    for workers in (1, 2):
        cmd = [sys.executable, __file__, "--sweep-child", str(samples), str(workers)]
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    ap.add_argument("--samples", type=int, help="configurations per throughput measurement")
    ap.add_argument("--big", type=int, help="samples of the chunked memory run (default 1e7)")
    ap.add_argument("--chunk", type=int, default=65_536, help="chunk of the memory run")
    ap.add_argument("--repeat", type=int, help="interleaved timing rounds (best kept)")
    ap.add_argument("--no-sweep", action="store_true", help="skip the singscan.sweep.chunk figures")
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    ap.add_argument("--sweep-child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.sweep_child:
        sweep_child(int(args.sweep_child[0]), int(args.sweep_child[1]))
        return
    if args.child:
        name, total, chunk, backend = args.child
        big_child(name, int(total), int(chunk), backend)
        return
    samples = args.samples or (40_000 if args.quick else 200_000)
    repeat = args.repeat or (2 if args.quick else 3)
    big = args.big or (10**6 if args.quick else 10**7)
    have_numba = importlib.util.find_spec("numba") is not None
    backends = (["numba"] if have_numba else []) + ["numpy"]
    # The memory runs go first, while this process is small: a child's ru_maxrss
    # starts from its parent's peak (Linux carries it across fork + exec).
    bigs = [run_big("ur5", big, args.chunk, b) for b in backends]
    if have_numba and numba_module() is None:
        backends.remove("numba")
    print(
        f"singscan evaluate throughput  (python {sys.version.split()[0]}, numpy "
        f"{np.__version__}, pinocchio {pin.__version__}, "
        f"numba {'yes' if have_numba else 'not installed'}, cpus {os.cpu_count()}, "
        f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '-')})"
    )
    print("rates in configurations/s, best of interleaved rounds; ratio = evaluate / baseline\n")
    head = f"{'robot':6} {'J':4} {'baseline':>10}"
    for b in backends:
        head += f" {b:>10} {'ratio':>6}"
    print(head)
    reports = []
    for name in ROBOTS:
        r = throughput(name, samples, repeat, backends)
        reports.append(r)
        line = f"{name:6} {r['shape']:4} {r['rate']['baseline']:10,.0f}"
        for b in backends:
            line += f" {r['rate'][b]:10,.0f} {r['rate'][b] / r['rate']['baseline']:5.1f}x"
        print(line, flush=True)
    print(
        "\ntargets (single process): evaluate ≥ 3× the baseline of the same run, "
        "≥ 500,000 configs/s on the UR5:"
    )
    for r in reports:
        for b in backends:
            ratio = r["rate"][b] / r["rate"]["baseline"]
            verdict = "ok" if ratio >= 3 else "BELOW"
            extra = ""
            if r["robot"] == "ur5":
                extra = f", {r['rate'][b]:,.0f}/s " + ("ok" if r["rate"][b] >= 5e5 else "BELOW")
            print(f"  {r['robot']:6} {b:6} {ratio:5.1f}× {verdict}{extra}")
    print("\naccuracy of evaluate vs the baseline SVD (same configurations):")
    for r in reports:
        for b, a in r["accuracy"].items():
            print(
                f"  {r['robot']:6} {b:6} max rel err σ_min {a['sigma_min_rel']:.1e}  "
                f"σ_max {a['sigma_max_rel']:.1e}  manipulability {a['manip_rel']:.1e}  "
                f"rank mismatches {a['rank_mismatches']} / {r['baseline_samples']}"
            )
    print(
        f"\nchunked evaluation of {big:.0e} UR5 samples (chunks of {args.chunk}, "
        "random configurations generated per chunk, counters only), one child process "
        "per backend (ru_maxrss; VmHWM in brackets):"
    )
    for res in bigs:
        print(
            f"  {res['backend']:6} {res['rate']:10,.0f} configs/s  {res['seconds']:6.1f} s  "
            f"peak RSS {res['peak_rss_mb']:6.1f} MB [{res['vm_hwm_mb']:.1f}] "
            f"(before the loop {res['rss_before_mb']:.1f} MB)  singular {res['singular']}  "
            f"σ ratio < 1e-2 / 1e-4 / 1e-6: " + " / ".join(str(v) for v in res["below"].values()),
            flush=True,
        )
        if res["peak_rss_mb"] >= 500:
            print("  !! peak RSS above the 500 MB budget")
    if not args.no_sweep:
        n_sweep = 10**6 if args.quick else 10**7
        print(
            f"\nsingscan.run_sweep, UR5, {n_sweep:.0e} Sobol samples (end to end: "
            "sampling, evaluate, refinement, families, classification; default backend; "
            "one fresh process per run):"
        )
        for row in sweep_rates(n_sweep):
            print(
                f"  workers {row['workers']}: {row['rate']:10,.0f} samples/s "
                f"({row['seconds']:.1f} s)  peak RSS {row['peak_rss_mb']:.0f} MB"
                + (
                    f", each worker ≤ {row['worker_peak_rss_mb']:.0f} MB"
                    if row["workers"] > 1
                    else ""
                )
                + f"  families: {'; '.join(row['families'])}"
            )
            if row["peak_rss_mb"] >= 500 or row["worker_peak_rss_mb"] >= 500:
                print("  !! peak RSS above the 500 MB budget")


if __name__ == "__main__":
    main()
