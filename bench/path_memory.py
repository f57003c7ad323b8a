"""Peak memory and time of ``singscan path`` on long UR5 trajectories.

    python bench/path_memory.py [--waypoints 100000 1000000] [--before REV] [--modes json text]

Writes a smooth UR5 trajectory of each length (every joint a sum of slow
sines, ≤ 0.01 rad per waypoint, the wrist crossing its singularity
``wrist_2 = 0`` now and then) to a CSV file, then runs ``singscan path`` on it
in a fresh child process per run and reports its wall time, peak RSS
(``ru_maxrss`` of the child, from ``os.wait4``) and the size of what it
printed.  Runs of the tree this script belongs to are measured beside, in
the same session, the runs of ``--before REV`` (a git revision, exported
with ``git archive`` to a temporary directory), so the two can be compared on
the same machine at the same load.  ``--waypoints-flag`` adds ``--waypoints``
(every waypoint in the output) to the current tree's runs.

What to expect: the CSV file is read 4096 waypoints at a time and checked in
blocks, so this tree's peak RSS is the same at 10⁵ and 10⁶ waypoints (the
interpreter, numpy/scipy/pinocchio and a few MB of blocks); a tree that
parses the whole file into lists (before the streaming reader) grows by about
1 KB per waypoint.  The last line prints the growth of each tree's peak from
the smallest to the largest trajectory.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
UR5 = REPO / "robots" / "ur5.yaml"
JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]


def write_trajectory(path: Path, K: int) -> None:
    """A smooth K-waypoint UR5 trajectory, written in blocks (memory stays small)."""
    rng = np.random.default_rng(0)
    freq = rng.uniform(0.2, 1.0, size=6) * 2 * np.pi / 2000.0
    amp = np.array([1.0, 0.6, 1.2, 0.8, 0.9, 1.5])
    base = np.array([0.0, -1.2, 1.4, -1.0, 0.0, 0.0])
    with path.open("w") as fh:
        fh.write(",".join(JOINTS) + "\n")
        for lo in range(0, K, 100_000):
            k = np.arange(lo, min(K, lo + 100_000))[:, None]
            Q = base + amp * np.sin(freq * k)
            np.savetxt(fh, Q, fmt="%.9f", delimiter=",")


def run(src: Path, args: list[str]) -> tuple[float, float, int, int]:
    """(seconds, peak RSS MiB, stdout bytes, exit code) of one ``singscan`` run."""
    env = dict(os.environ, PYTHONPATH=str(src))
    code = (
        "import sys; from singscan.cli import main; sys.argv = ['singscan'] + sys.argv[1:]; main()"
    )
    with tempfile.TemporaryFile() as out:
        t0 = time.perf_counter()
        p = subprocess.Popen(
            [sys.executable, "-c", code, *args], stdout=out, stderr=subprocess.PIPE, env=env
        )
        assert p.stderr is not None
        err = p.stderr.read()
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        seconds = time.perf_counter() - t0
        size = out.tell()
    if p.returncode not in (0, 1):
        print(f"    (exit {p.returncode}: {err.decode(errors='replace').strip()[:200]})")
    return seconds, usage.ru_maxrss / 1024.0, size, p.returncode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--waypoints", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--before", help="git revision to measure beside this tree")
    ap.add_argument("--modes", nargs="+", default=["json", "text"], choices=["json", "text"])
    ap.add_argument("--waypoints-flag", action="store_true", help="also run with --waypoints")
    ap.add_argument("--before-max", type=int, default=100_000, help="largest K for --before")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("this tree", REPO / "src", [])]
        if a.waypoints_flag:
            trees.append(("this tree --waypoints", REPO / "src", ["--waypoints"]))
        if a.before:
            old = Path(tmp) / "before"
            old.mkdir()
            archive = subprocess.run(
                ["git", "-C", str(REPO), "archive", a.before, "src"],
                check=True,
                capture_output=True,
            ).stdout
            subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
            trees.append((f"before ({a.before})", old / "src", []))
        print(
            f"{'waypoints':>10} {'tree':<24} {'mode':<5} {'time s':>8} {'peak MiB':>9} "
            f"{'output MB':>9} exit"
        )
        peaks: dict[tuple[str, str], list[tuple[int, float]]] = {}
        for K in a.waypoints:
            traj = Path(tmp) / f"ur5_{K}.csv"
            write_trajectory(traj, K)
            for label, src, extra in trees:
                if label.startswith("before") and K > a.before_max:
                    continue
                for mode in a.modes:
                    args = ["path", str(UR5), str(traj), *extra]
                    args += ["--json"] if mode == "json" else []
                    sec, rss, size, code = run(src, args)
                    peaks.setdefault((label, mode), []).append((K, rss))
                    print(
                        f"{K:>10} {label:<24} {mode:<5} {sec:>8.1f} {rss:>9.0f} "
                        f"{size / 1e6:>9.2f} {code}",
                        flush=True,
                    )
            traj.unlink()
        for (label, mode), runs in peaks.items():
            if len(runs) > 1:
                (k0, r0), (k1, r1) = runs[0], runs[-1]
                print(
                    f"peak growth {label} {mode}: {r1 - r0:+.0f} MiB from {k0:,} to {k1:,} "
                    f"waypoints ({(r1 - r0) * 2**20 / (k1 - k0):.0f} B per waypoint)"
                )


if __name__ == "__main__":
    main()
