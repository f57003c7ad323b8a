"""What the user-facing answers cost: wall time of the installed `singscan` commands.

Baseline: one `singscan check` of a UR5 pose (nearest-singularity search included),
measured in the same run.  Then: 100 poses in one `check --q-file` (with and without
the nearest search), a `path` (certified clearance included), `servo-thresholds`
and `report`.  Each command runs `--repeat` times; the best time is printed.

    python bench/answers_costs.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SINGSCAN = str(Path(sys.executable).with_name("singscan"))
UR5 = str(Path(__file__).resolve().parents[1] / "robots" / "ur5.yaml")


def best(args: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run([SINGSCAN, *args], check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    repeat = parser.parse_args().repeat
    tmp = Path(tempfile.mkdtemp())
    rng = np.random.default_rng(0)
    poses = tmp / "poses.csv"
    np.savetxt(poses, rng.uniform(-3, 3, (100, 6)), delimiter=",")
    traj = tmp / "traj.csv"
    np.savetxt(traj, rng.uniform(-2, 2, (5, 6)), delimiter=",")
    q = ["0.1", "-1.2", "1.5", "-0.5", "0.3", "0.2"]
    rows = [
        ("check, one pose (baseline)", ["check", UR5, "--q", *q]),
        ("check, one pose, --no-nearest", ["check", UR5, "--q", *q, "--no-nearest"]),
        ("check --q-file, 100 poses", ["check", UR5, "--q-file", str(poses), "--json"]),
        (
            "check --q-file, 100 poses, --nearest",
            ["check", UR5, "--q-file", str(poses), "--nearest", "--json"],
        ),
        ("path, 5 waypoints", ["path", UR5, str(traj), "--json"]),
        ("servo-thresholds (defaults)", ["servo-thresholds", UR5]),
        (
            "report, ur5 (2000 samples)",
            ["report", UR5, "--out", str(tmp / "r.html"), "--samples", "2000"],
        ),
        ("report, planar 2R (grid)", ["report", "--out", str(tmp / "r2.html")]),
    ]
    base = None
    print(f"{'command':40s} {'best of ' + str(repeat):>10s} {'× baseline':>11s}")
    for name, args in rows:
        t = best(args, repeat)
        base = base or t
        print(f"{name:40s} {t:9.2f} s {t / base:10.2f}")


if __name__ == "__main__":
    main()
