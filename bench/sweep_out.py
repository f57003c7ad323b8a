"""Peak memory and time of ``singscan sweep --out`` against the same sweep without it.

    python bench/sweep_out.py [--samples 1000000 10000000] [--before REV] [--workers 1]

For each sample count, runs ``singscan sweep ur5 --samples N --json`` in a
fresh child process without ``--out`` (the baseline: the sweep itself), then
with ``--out FILE.npz``, and with ``--before REV`` the same with the tree of
that git revision (exported with ``git archive``), all in the same session.
Reports wall time, peak RSS (``ru_maxrss`` of the child, from ``os.wait4``) and
the size of the file written; the cost of writing is the difference with the
baseline.  Files are written to ``--dir`` (default: a temporary directory).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run(src: Path, args: list[str]) -> tuple[float, float, int]:
    """(seconds, peak RSS MiB, exit code) of one ``singscan`` run."""
    env = dict(os.environ, PYTHONPATH=str(src))
    code = (
        "import sys; from singscan.cli import main; sys.argv = ['singscan'] + sys.argv[1:]; main()"
    )
    t0 = time.perf_counter()
    p = subprocess.Popen(
        [sys.executable, "-c", code, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )
    assert p.stderr is not None
    err = p.stderr.read()
    _, status, usage = os.wait4(p.pid, 0)
    rc = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - t0
    if rc not in (0, 1):
        print(f"    (exit {rc}: {err.decode(errors='replace').strip()[-300:]})")
    return seconds, usage.ru_maxrss / 1024.0, rc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[1_000_000, 10_000_000])
    ap.add_argument("--before", help="git revision to measure beside this tree")
    ap.add_argument("--workers", default="1")
    ap.add_argument("--dir", help="where to write the files (default: a temporary directory)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=a.dir) as tmp:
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
        print(
            f"{'samples':>10} {'tree':<24} {'run':<10} {'time s':>8} {'peak MiB':>9} "
            f"{'file MB':>8} exit"
        )
        for n in a.samples:
            base = ["sweep", "ur5", "--samples", str(n), "--json", "--workers", a.workers]
            for label, src in trees:
                for what in ("no --out", "--out npz"):
                    out = Path(tmp) / f"s{n}.npz"
                    args = base + (["--out", str(out)] if what != "no --out" else [])
                    sec, rss, rc = run(src, args)
                    size = out.stat().st_size / 1e6 if out.exists() else 0.0
                    print(
                        f"{n:>10} {label:<24} {what:<10} {sec:>8.1f} {rss:>9.0f} {size:>8.0f} {rc}",
                        flush=True,
                    )
                    out.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
