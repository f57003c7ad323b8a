"""Interrupt a 2-worker sweep many times, two runs at a time, and check every answer.

Usage: ``python tests/interrupt_loop.py [--runs 40] [--seed 0] [--singscan PATH]``
(not collected by pytest: it takes minutes).  Each run starts
``singscan sweep ur5 --samples 100000000 --json --workers 2`` in a process
group of its own and signals the whole group, as a terminal's Ctrl-C or a CI
runner's SIGTERM does: SIGINT and SIGTERM alternate; half the runs are
signalled 0-1.5 s after ``main()`` installed its handlers (start-up, loading,
the first chunks), half 0.05-2 s after the worker processes exist.  Every
answer must be exit ``128 + signum``, no traceback, ``interrupted`` as the
last line of stderr, and, whenever the workers were running, a partial
``singscan.sweep/1`` report valid against its schema.  A run that does not
answer within 60 s is a failure (it is killed).  Prints one line per run and
the signal-to-exit times.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_hostile_cli import _handlers_installed, _has_children  # noqa: E402

from singscan.report.schema import validate  # noqa: E402

COMMAND = ["sweep", "ur5", "--samples", "100000000", "--json", "--workers", "2"]


def _run(singscan: str, signum: int, when: str, delay: float, results: list) -> None:
    proc = subprocess.Popen(
        [singscan, *COMMAND],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    ready = _handlers_installed if when == "handlers" else _has_children
    while not ready(proc.pid) and proc.poll() is None:
        time.sleep(0.002)
    time.sleep(delay)
    t0 = time.monotonic()
    try:
        os.killpg(proc.pid, signum)
        out, err = proc.communicate(timeout=60)
        code: int | str = proc.returncode
    except (subprocess.TimeoutExpired, ProcessLookupError) as exc:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        code = type(exc).__name__
    results.append((signum, when, delay, code, out, err, time.monotonic() - t0))


def _problems(signum: int, when: str, code: int | str, out: str, err: str) -> list[str]:
    found = []
    if code != 128 + signum:
        found.append(f"exit {code}")
    if "Traceback" in err or "Exception ignored" in err:
        found.append("traceback")
    if err.strip().splitlines()[-1:] != ["interrupted"]:
        found.append("no 'interrupted' line")
    if out:
        try:
            data = json.loads(out)
            validate(data)
            if not data["summary"]["partial"]:
                found.append("not partial")
        except Exception as exc:  # noqa: BLE001 (any bad report is a finding)
            found.append(f"bad JSON: {exc!r}"[:80])
    elif when == "workers":
        found.append("no report")
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--singscan", default=str(Path(sys.executable).with_name("singscan")))
    args = parser.parse_args()
    rng = random.Random(args.seed)
    plan = []
    for k in range(args.runs):
        when = ("handlers", "workers")[(k // 2) % 2]
        delay = rng.uniform(0.0, 1.5) if when == "handlers" else rng.uniform(0.05, 2.0)
        plan.append(((signal.SIGINT, signal.SIGTERM)[k % 2], when, delay))
    results: list = []
    for k in range(0, len(plan), 2):  # two at a time: two cores, and the races need load
        threads = [
            threading.Thread(target=_run, args=(args.singscan, *p, results))
            for p in plan[k : k + 2]
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    bad = reports = 0
    for signum, when, delay, code, out, err, took in results:
        found = _problems(signum, when, code, out, err)
        bad += bool(found)
        reports += bool(out)
        print(
            "BAD" if found else "ok ",
            signal.Signals(signum).name,
            f"{delay:.2f} s after the {when}: exit {code} in {took:.2f} s",
            "; ".join(found),
        )
    took = sorted(r[-1] for r in results)
    print(
        f"runs {len(results)}, bad {bad}, partial reports {reports}; signal to exit: "
        f"median {took[len(took) // 2]:.2f} s, max {took[-1]:.2f} s"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
