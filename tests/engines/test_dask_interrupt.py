"""Ctrl-C while a ``local:N`` Dask cluster starts prints no worker tracebacks
(issue 24, defect 11).

The worker processes are spawned interpreters that spend seconds importing
before their preload moves them out of the command's process group; a Ctrl-C
to the group then reached them too, and 5 of 7 runs printed 73-140 lines of
``KeyboardInterrupt`` tracebacks.  Here the signal is sent to the group at
exactly that moment: as soon as a spawned worker exists and is still in the
group (read from /proc), so the test does not depend on timing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _sigint_bit(status: str, field: str) -> bool:
    line = next(x for x in status.splitlines() if x.startswith(field + ":"))
    return bool(int(line.split()[1], 16) & (1 << (signal.SIGINT - 1)))


def _workers_in_group(pid: int) -> list[int]:
    """Spawned worker interpreters of ``pid`` still in its process group, once
    Python runs in them (SIGINT caught, or ignored: what a Ctrl-C then does)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
            status = (entry / "status").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        ppid, pgrp = int(fields[1]), int(fields[2])
        if ppid == pid and pgrp == pid and b"--multiprocessing-fork" in cmdline:
            if _sigint_bit(status, "SigCgt") or _sigint_bit(status, "SigIgn"):
                found.append(int(entry.name))
    return found


def test_ctrl_c_while_the_cluster_starts_prints_no_worker_traceback(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "singscan.cli", "sweep", "ur5", "--samples", "2000000"]
        + ["--scheduler", "local:2", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own group, as a terminal's foreground job
    )
    try:
        deadline = time.monotonic() + 120
        while not _workers_in_group(proc.pid):
            assert proc.poll() is None and time.monotonic() < deadline, "no worker spawned"
            time.sleep(0.01)
        time.sleep(0.3)  # well into its imports (they take seconds)
        assert _workers_in_group(proc.pid), "the worker left the group too soon to test"
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.endswith("interrupted\n") and err.count("\n") <= 2, err
