"""Run a fixed set of CLI commands against two source trees and diff their outputs.

    python bench/compare_outputs.py BEFORE_SRC AFTER_SRC [--only NAME ...] [--keep DIR]

Each command runs in a fresh directory per tree, with ``PYTHONPATH`` set to the
tree's ``src`` (the ``singscan`` entry point), and its exit code, stdout and the
files it writes are compared.  Timing fields are left out of the comparison:
JSON keys ``elapsed_s``, ``configs_per_s``, ``classification_s`` and any key
ending in ``_s``/``_ms`` whose value is a number, and the ``digest`` of a shard's
partial result (``singscan.partial/1``), which signs those timings; in text and HTML, the
generation date and numbers followed by ``s``/``ms``/``configs/s``.  ``.npz``
files are compared array by array.  Everything else must be byte-identical.

Exit 0 when every command gives the same outputs on both trees, 1 otherwise
(the differing lines are printed).
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

PY = sys.executable
#: The ``singscan`` console script (``[project.scripts]``), run from the tree on PYTHONPATH.
ENTRY = "import sys; from singscan.cli import main; sys.argv[0] = 'singscan'; sys.exit(main())"
REPO = Path(__file__).resolve().parents[1]
UR5_PATH = str(REPO / "examples" / "ci" / "ur5_wrist_crossing.csv")

#: (name, argument lists run in turn in one directory, files compared afterwards).
COMMANDS: list[tuple[str, list[list[str]], list[str]]] = [
    ("check-2r", [["check", "planar_2r", "--q", "0.3,0", "--json"]], []),
    ("check-ur5", [["check", "ur5", "--q", "0,-1.2,1.0,0.3,0,0.4", "--json"]], []),
    ("check-panda", [["check", "panda", "--q", "0,-0.5,0,-2,0,1.5,0.7", "--json"]], []),
    ("info-ur5", [["info", "ur5", "--json"]], []),
    ("info-panda", [["info", "panda", "--json"]], []),
]
for robot, samples in (("planar_2r", "4000"), ("planar_3r", "20000"), ("ur5", "60000")):
    for w in ("1", "2", "auto"):
        COMMANDS.append(
            (
                f"sweep-{robot}-w{w}",
                [["sweep", robot, "--samples", samples, "--workers", w, "--json", "--quiet"]],
                [],
            )
        )
for w in ("1", "2", "auto"):
    COMMANDS.append(
        (
            f"sweep-panda-w{w}",
            [["sweep", "panda", "--samples", "40000", "--workers", w, "--json", "--quiet"]],
            [],
        )
    )
COMMANDS += [
    # Large enough that `auto` takes two chunk workers (workers.auto_workers).
    (
        "sweep-ur5-big-auto",
        [["sweep", "ur5", "--samples", "250000", "--workers", "auto", "--json", "--quiet"]],
        [],
    ),
    (
        "sweep-ur5-structure",
        [["sweep", "ur5", "--samples", "20000", "--structure", "--json", "--quiet"]],
        [],
    ),
    (
        # The second run reads the first one's verdicts from the on-disk cache.
        "sweep-ur5-twice",
        [
            ["sweep", "ur5", "--samples", "30000", "--workers", "2", "--json", "--quiet"],
            ["sweep", "ur5", "--samples", "30000", "--workers", "2", "--json", "--quiet"],
        ],
        [],
    ),
    (
        "sweep-2r-text",
        [["sweep", "planar_2r", "--grid", "61,61", "--quiet"]],
        [],
    ),
    (
        "sweep-3r-structure-tilt",
        [["sweep", "planar_3r", "--samples", "8000", "--structure", "--tilt", "--json", "--quiet"]],
        [],
    ),
    (
        "sweep-3r-out-csv-w2",
        [
            [
                "sweep",
                "planar_3r",
                "--samples",
                "40000",
                "--workers",
                "2",
                "--out",
                "s.csv",
                "--json",
            ]
        ],
        ["s.csv"],
    ),
    (
        "sweep-2r-out-npz-w1",
        [["sweep", "planar_2r", "--grid", "101,101", "--out", "s.npz", "--json", "--quiet"]],
        ["s.npz"],
    ),
    (
        "sweep-ur5-out-npz-w2",
        [["sweep", "ur5", "--samples", "40000", "--workers", "2", "--out", "s.npz", "--json"]],
        ["s.npz"],
    ),
    (
        "sweep-ur5-checkpoint",
        [
            ["sweep", "ur5", "--samples", "50000", "--checkpoint", "ck", "--json", "--quiet"],
            # Resumed from the finished checkpoint: the same result.
            ["sweep", "ur5", "--samples", "50000", "--checkpoint", "ck", "--json", "--quiet"],
        ],
        [],
    ),
    (
        "sweep-3r-checkpoint-w2-out",
        [
            [
                "sweep",
                "planar_3r",
                "--samples",
                "40000",
                "--workers",
                "2",
                "--checkpoint",
                "ck",
                "--out",
                "s.csv",
                "--json",
                "--quiet",
            ]
        ],
        ["s.csv"],
    ),
    (
        "sweep-3r-checkpoint-w2",
        [
            [
                "sweep",
                "planar_3r",
                "--samples",
                "40000",
                "--workers",
                "2",
                "--checkpoint",
                "ck",
                "--json",
                "--quiet",
            ]
        ],
        [],
    ),
    (
        "sweep-2r-dask-local2",
        [["sweep", "planar_2r", "--samples", "40000", "--scheduler", "local:2", "--json"]],
        [],
    ),
    (
        "sweep-ur5-shards-merge",
        [
            ["sweep", "ur5", "--samples", "50000", "--shard", "0/2", "--out", "p0.json"],
            ["sweep", "ur5", "--samples", "50000", "--shard", "1/2", "--out", "p1.json"],
            ["merge", "p0.json", "p1.json", "--json"],
        ],
        ["p0.json", "p1.json"],
    ),
    (
        "sweep-2r-small-auto",
        [["sweep", "planar_2r", "--samples", "3000", "--workers", "auto", "--json", "--quiet"]],
        [],
    ),
    ("path-ur5", [["path", "ur5", UR5_PATH, "--json"]], []),
    ("path-ur5-waypoints", [["path", "ur5", UR5_PATH, "--waypoints", "--json"]], []),
    ("servo-ur5", [["servo-thresholds", "ur5"]], []),
    ("servo-ur5-json", [["servo-thresholds", "ur5", "--json"]], []),
    ("report-2r", [["report", "planar_2r", "--samples", "4000", "--out", "r.html"]], ["r.html"]),
    ("report-ur5", [["report", "ur5", "--samples", "20000", "--out", "r.html"]], ["r.html"]),
    ("report-panda", [["report", "panda", "--samples", "20000", "--out", "r.html"]], ["r.html"]),
    ("servo-panda-json", [["servo-thresholds", "panda", "--json"]], []),
]

TIMING_KEYS = re.compile(r"(^elapsed|_s$|_ms$|^configs_per_s$|per_s$)")
TEXT_TIMING = re.compile(r"\d[\d.,]*(e[+-]?\d+)?\s*(k|M)?\s*(configs/s|samples/s|ms\b|s\b|seconds)")
DATE = re.compile(r"\d{4}-\d{2}-\d{2}[ T]\d{2}:\d{2}(:\d{2})?(\.\d+)?( ?UTC|Z|[+-]\d{2}:?\d{2})?")


def _scrub(obj):
    if isinstance(obj, dict):
        return {
            k: ("<time>" if TIMING_KEYS.search(k) and isinstance(v, (int, float)) else _scrub(v))
            for k, v in obj.items()
            # A shard's partial result (singscan.partial/1) signs its timing fields too, so
            # its digest differs between two runs of one tree; the fields it signs are compared.
            if not (k == "digest" and obj.get("schema") == "singscan.partial/1")
        }
    if isinstance(obj, list):
        return [_scrub(v) for v in obj]
    return obj


def normalise(text: str) -> str:
    """``text`` with timings replaced: JSON by key, anything else by pattern."""
    stripped = text.strip()
    if stripped[:1] in "{[":
        try:
            return json.dumps(_scrub(json.loads(stripped)), indent=1, sort_keys=False) + "\n"
        except ValueError:
            pass
    return DATE.sub("<date>", TEXT_TIMING.sub("<time>", text))


def file_digest(path: Path) -> str:
    if not path.exists():
        return "<missing>\n"
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            lines = []
            for k in sorted(z.files):
                a = z[k]
                h = hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()
                lines.append(f"{k} {a.dtype} {a.shape} {h}")
            return "\n".join(lines) + "\n"
    return normalise(path.read_text())


def run(src: str, name: str, steps: list[list[str]], files: list[str], base: Path) -> str:
    where = base / name
    where.mkdir(parents=True)
    env = dict(
        os.environ,
        PYTHONPATH=src,
        SINGSCAN_CACHE_DIR=str(base / "cache"),
        COLUMNS="100",
        NO_COLOR="1",
    )
    parts = []
    for args in steps:
        p = subprocess.run(
            [PY, "-c", ENTRY, *args],
            cwd=where,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        parts.append(f"$ singscan {' '.join(args)}\nexit {p.returncode}\n")
        parts.append("--- stdout\n" + normalise(p.stdout))
        parts.append("--- stderr\n" + normalise(p.stderr))
    for f in files:
        parts.append(f"--- file {f}\n" + file_digest(where / f))
    return "".join(parts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", help="the reference tree's src directory")
    ap.add_argument("after", help="the changed tree's src directory")
    ap.add_argument("--only", nargs="*", help="run only these commands (by name)")
    ap.add_argument("--keep", help="write each tree's normalised outputs under this directory")
    args = ap.parse_args()
    chosen = [c for c in COMMANDS if not args.only or c[0] in args.only]
    same = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, steps, files in chosen:
            a = run(args.before, name, steps, files, Path(tmp) / "before")
            b = run(args.after, name, steps, files, Path(tmp) / "after")
            if args.keep:
                for side, text in (("before", a), ("after", b)):
                    out = Path(args.keep) / side
                    out.mkdir(parents=True, exist_ok=True)
                    (out / f"{name}.txt").write_text(text)
            if a == b:
                same += 1
                print(f"same  {name}", flush=True)
            else:
                print(f"DIFF  {name}", flush=True)
                sys.stdout.writelines(
                    list(
                        difflib.unified_diff(
                            a.splitlines(True), b.splitlines(True), "before", "after", n=1
                        )
                    )[:60]
                )
    print(f"{same} of {len(chosen)} commands give identical outputs (outside timing fields)")
    return 0 if same == len(chosen) else 1


if __name__ == "__main__":
    sys.exit(main())
