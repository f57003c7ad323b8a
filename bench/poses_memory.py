"""Peak memory and time of ``singscan check --q-file`` on long pose files.

    python bench/poses_memory.py [--poses 10000 100000] [--before REV] [--before-max 20000]

Writes a file of K random planar-2R poses (uniform in [-π, π]², a few exactly
singular), then runs ``singscan check planar_2r --q-file F --json`` in a fresh
child process per run and reports its wall time, peak RSS (``ru_maxrss`` of the
child, from ``os.wait4``, as in ``bench/path_memory.py``) and output size.
``--before REV`` measures a git revision beside this tree in the same session
(exported with ``git archive``), up to ``--before-max`` poses.

What to expect: this tree reads the file in blocks and writes each pose's JSON
as it is analysed, so its peak RSS is the same at 10⁴ and 10⁵ poses; a tree
that keeps every pose's analysis (before the streaming writer) grows by about
20 KB per pose.  The last lines print each tree's growth per pose.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from path_memory import REPO, run


def write_poses(path: Path, K: int) -> None:
    rng = np.random.default_rng(0)
    with path.open("w") as fh:
        fh.write("joint1,joint2\n")
        for lo in range(0, K, 50_000):
            Q = rng.uniform(-np.pi, np.pi, size=(min(K, lo + 50_000) - lo, 2))
            Q[::997, 1] = 0.0  # a few singular poses (classified: the costly path)
            np.savetxt(fh, Q, fmt="%.9f", delimiter=",")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--poses", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--before", help="git revision to measure beside this tree")
    ap.add_argument("--before-max", type=int, default=20_000, help="largest K for --before")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("this tree", REPO / "src")]
        if a.before:
            old = Path(tmp) / "before"
            old.mkdir()
            archive = subprocess.run(
                ["git", "-C", str(REPO), "archive", a.before, "src"],
                check=True,
                capture_output=True,
            ).stdout
            subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
            trees.append((f"before ({a.before})", old / "src"))
        print(f"{'poses':>8} {'tree':<24} {'time s':>8} {'peak MiB':>9} {'output MB':>9} exit")
        peaks: dict[str, list[tuple[int, float]]] = {}
        for K in a.poses:
            f = Path(tmp) / f"poses_{K}.csv"
            write_poses(f, K)
            for label, src in trees:
                if label.startswith("before") and K > a.before_max:
                    continue
                sec, rss, size, code = run(
                    src, ["check", "planar_2r", "--q-file", str(f), "--json"]
                )
                peaks.setdefault(label, []).append((K, rss))
                print(
                    f"{K:>8} {label:<24} {sec:>8.1f} {rss:>9.0f} {size / 1e6:>9.2f} {code}",
                    flush=True,
                )
            f.unlink()
        for label, runs in peaks.items():
            if len(runs) > 1:
                (k0, r0), (k1, r1) = runs[0], runs[-1]
                print(
                    f"peak growth {label}: {r1 - r0:+.0f} MiB from {k0:,} to {k1:,} poses "
                    f"({(r1 - r0) * 2**20 / (k1 - k0):.0f} B per pose)"
                )


if __name__ == "__main__":
    main()
