"""End-to-end sweep speed as users see it: the ``singscan sweep`` command in a
fresh process, against the naive baseline measured in the same run.

    python bench/end_to_end.py [--sizes 1000,1000000,10000000] [--repeat 3]

For the UR5 and the Panda (example-robot-data), at each size and with
``--workers 1``, ``2`` and ``auto``: the median wall time of ``--repeat`` runs
(after one warm-up run that fills the caches), the end-to-end rate and its
ratio to the baseline rate (a Python loop of ``pinocchio.computeFrameJacobian``
and one batched SVD, measured here), the kernel's share (the size divided by
``singscan.kernels.evaluate``'s numba rate, measured here) and the rest
(start-up, sampling, refinement, classification, report), and the median CPU
time of the command and its worker processes (user + system: on a loaded
machine less noisy than the wall).  The commands run without
PYTHONDONTWRITEBYTECODE (as a user's Python, which keeps compiled bytecode),
whatever this process's environment.  Then the Jacobi
check: the compiled screen's cost per configuration on generic UR5 Jacobians
and on batches where one lane of every 64-lane block needs the most sweeps (a
lane that kept rotating converged neighbours would push them into denormals
and cost several times more).  The machine's load is printed before and after:
on a shared machine compare the ratios, not the absolute figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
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

SINGSCAN = str(Path(sys.executable).with_name("singscan"))
TOL = 1e-6


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def baseline_rate(robot, rg: int, n: int = 20_000) -> float:
    """Configurations/s of a Pinocchio Jacobian loop + one batched SVD."""
    Q = robot.sample(np.random.default_rng(1), n)
    model, fid = robot.model, robot.frame_id
    data = model.createData()
    t0 = time.perf_counter()
    Qp = pinocchio_configurations(robot, Q)
    J6 = np.empty((n, 6, model.nv))
    for k in range(n):
        J6[k] = pin.computeFrameJacobian(model, data, Qp[k], fid, pin.LOCAL_WORLD_ALIGNED)
    J = J6[:, robot.rows][:, :, robot.idx_v] * robot.row_scale[:, None]
    kernels.measures(J, rg, TOL)
    return n / (time.perf_counter() - t0)


def kernel_rate(robot, rg: int, n: int = 200_000) -> float:
    Q = robot.sample(np.random.default_rng(2), n)
    kernels.evaluate(robot, Q[:1000], rg, TOL, backend="numba")
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        kernels.evaluate(robot, Q, rg, TOL, backend="numba")
        times.append(time.perf_counter() - t0)
    return n / min(times)


#: The commands run as a user's Python runs them: writing and reusing bytecode
#: (an environment that sets PYTHONDONTWRITEBYTECODE recompiles every source at
#: every start, ~0.1 s).
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def sweep_wall(name: str, samples: int, workers: str) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, its worker processes included) of one command."""
    cmd = [SINGSCAN, "sweep", name, "--samples", str(samples), "--workers", workers, "--json"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=CHILD_ENV)
    dt = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {out.stderr.strip()}")
    json.loads(out.stdout)  # a complete result
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return dt, cpu


def jacobi_check(robot, rg: int) -> tuple[float, float]:
    """Seconds per configuration of the compiled screen on generic Jacobians and
    on the same with one slowly converging lane in every block of 64."""
    nb = numba_module()
    J, _, _ = kernels.jacobians(robot, robot.sample(np.random.default_rng(3), 65_536), "numba")
    N = len(J)
    out = [np.empty(N) for _ in range(3)] + [np.empty(N, dtype=np.int64), np.empty(N, bool)]
    # The slow lanes: close to singular with clustered large singular values
    # (near-degenerate pairs rotate slowly in the last sweeps).
    U, s, Vt = np.linalg.svd(J[:64])
    s[:, :] = np.array([1.0, 1.0 - 1e-9, 1.0 - 2e-9, 0.5, 0.5 - 1e-9, 1e-6])[: s.shape[1]]
    slow = U[:, :, : s.shape[1]] @ (s[:, :, None] * Vt[:, : s.shape[1]])
    mixed = J.copy()
    mixed[::64] = slow[np.arange(N // 64) % 64]

    def per_config(stack: np.ndarray) -> float:
        stack = np.ascontiguousarray(stack)
        nb.gram_measures(stack[:128], rg, TOL, *(o[:128] for o in out))
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            nb.gram_measures(stack, rg, TOL, *out)
            times.append(time.perf_counter() - t0)
        return min(times) / N

    return per_config(J), per_config(mixed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1000,1000000,10000000")
    ap.add_argument("--robots", default="ur5,panda")
    ap.add_argument("--workers", default="1,2,auto")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sizes = [int(float(x)) for x in args.sizes.split(",")]
    print(f"load average before: {load()}   cpus {os.cpu_count()}")
    if "PYTHONDONTWRITEBYTECODE" in os.environ:
        print("PYTHONDONTWRITEBYTECODE is set here; the commands run without it (as a user's)")
    if numba_module() is None:
        raise SystemExit("numba is not importable: pip install 'singscan[fast]'")
    rates = {}
    for name in args.robots.split(","):
        robot = load_robot(name)
        rg = min(robot.m, robot.n)
        rates[name] = (baseline_rate(robot, rg), kernel_rate(robot, rg))
        print(
            f"{name}: baseline {rates[name][0]:,.0f}/s, numba kernel {rates[name][1]:,.0f}/s "
            f"({rates[name][1] / rates[name][0]:.1f}x)"
        )
    print(
        f"\n{'robot':6} {'samples':>9} {'workers':>7} {'wall med':>9} {'rate/s':>11} "
        f"{'x base':>7} {'kernel s':>9} {'other s':>8} {'cpu med':>8}"
    )
    table: dict[tuple[str, int, str], float] = {}
    for samples in sizes:
        for name in args.robots.split(","):
            base, kern = rates[name]
            for w in args.workers.split(","):
                sweep_wall(name, min(samples, 2000), w)  # warm-up: caches
                runs = [sweep_wall(name, samples, w) for _ in range(args.repeat)]
                wall = statistics.median(r[0] for r in runs)
                cpu = statistics.median(r[1] for r in runs)
                table[name, samples, w] = wall
                ks = samples / kern
                print(
                    f"{name:6} {samples:9.0e} {w:>7} {wall:9.2f} {samples / wall:11,.0f} "
                    f"{samples / wall / base:6.2f}x {ks:9.2f} {wall - ks:8.2f} {cpu:8.2f}",
                    flush=True,
                )
    print("\nratios (same run):")
    for samples in sizes:
        if ("ur5", samples, "1") in table and ("ur5", samples, "2") in table:
            print(
                f"  ur5 {samples:.0e}: 2 workers / 1 worker speed-up "
                f"{table['ur5', samples, '1'] / table['ur5', samples, '2']:.2f}x, auto "
                f"{table['ur5', samples, '1'] / table['ur5', samples, 'auto']:.2f}x"
                if ("ur5", samples, "auto") in table
                else ""
            )
        if ("panda", samples, "1") in table and ("ur5", samples, "1") in table:
            print(
                f"  panda / ur5 wall at {samples:.0e}, 1 worker: "
                f"{table['panda', samples, '1'] / table['ur5', samples, '1']:.2f}"
            )
    print("\ntargets of issue 21 (this run; idle machine, medians):")
    if ("ur5", 1000, "1") in table:
        got = table["ur5", 1000, "1"]
        verdict = "ok" if got <= 0.5 else "ABOVE"
        print(f"  ur5 1e+03, 1 worker: {got:.2f} s (target <= 0.5 s) {verdict}")
    for samples, want in ((1_000_000, 3.0),):
        if ("ur5", samples, "1") in table:
            got = samples / table["ur5", samples, "1"] / rates["ur5"][0]
            verdict = "ok" if got >= want else "BELOW"
            print(
                f"  ur5 {samples:.0e}, 1 worker: {got:.2f}x baseline "
                f"(target >= {want:g}x) {verdict}"
            )
    if ("ur5", 10_000_000, "1") in table and ("ur5", 10_000_000, "2") in table:
        got = table["ur5", 10_000_000, "1"] / table["ur5", 10_000_000, "2"]
        verdict = "ok" if got >= 1.8 else "BELOW"
        print(f"  ur5 1e+07, 2 workers / 1 worker: {got:.2f}x (target >= 1.8x, idle) {verdict}")
    for (name, samples, w), wall in sorted(table.items()):
        if w == "auto" and (name, samples, "1") in table:
            best = min(table[name, samples, "1"], table.get((name, samples, "2"), math.inf))
            verdict = "ok" if wall <= 1.1 * best else "SLOWER"
            print(
                f"  {name} {samples:.0e}, --workers auto: {wall:.2f} s, best fixed count "
                f"{best:.2f} s (target: never slower; 10 % noise allowed) {verdict}"
            )
    for samples in sizes:
        if ("panda", samples, "1") in table and ("ur5", samples, "1") in table:
            got = table["panda", samples, "1"] / table["ur5", samples, "1"]
            verdict = "ok" if got <= 1.2 or samples < 1_000_000 else "ABOVE"
            print(
                f"  panda / ur5 at {samples:.0e}: {got:.2f} (target <= 1.2 at 1e6, 1e7) {verdict}"
            )
    robot = load_robot("ur5")
    generic, mixed = jacobi_check(robot, 6)
    print(
        f"\nJacobi screen, UR5: {generic * 1e9:.0f} ns/config generic, {mixed * 1e9:.0f} "
        f"ns/config with one slow lane per 64-lane block ({mixed / generic:.2f}x)"
    )
    print(f"load average after:  {load()}")


if __name__ == "__main__":
    main()
