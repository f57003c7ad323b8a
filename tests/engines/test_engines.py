"""Engines: local processes and a Dask LocalCluster give the local sweep's result;
a worker killed mid-chunk changes nothing; Ctrl-C cancels; an unreachable
scheduler is one line and exit 2."""

from __future__ import annotations

import json
import math
import os
import sys
import time

import pytest

from singscan.classify.analysis import Settings
from singscan.cli import main
from singscan.engines.driver import (
    CONNECT_TIMEOUT,
    DaskEngine,
    LocalEngine,
    batches,
    open_engine,
    run_chunks,
    run_sweep,
    sweep_on,
)
from singscan.exceptions import MissingExtraError, OptionError
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan
from singscan.sweep.result import SweepSettings
from singscan.sweep.tasks import KILL_HOOK_ENV, make_task

pytest.importorskip("distributed")


def comparable(res) -> dict:
    """The sweep JSON without its timing and engine fields."""
    d = json.loads(json.dumps(res.to_json()))
    for key in ("elapsed_s", "configs_per_s"):
        d["summary"].pop(key)
    d["settings"].pop("workers")
    return d


@pytest.fixture(scope="module")
def kill_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("kill")


@pytest.fixture(scope="module")
def cluster(kill_dir):
    # Workers read the test-only kill hook from their environment at start.
    os.environ[KILL_HOOK_ENV] = str(kill_dir)
    engine = DaskEngine("local:2", task_samples=2000)
    yield engine
    engine.close()
    os.environ.pop(KILL_HOOK_ENV, None)


@pytest.fixture(scope="module")
def arm():
    """A 2R arm on a grid whose singular set is known: θ2 = 0 and θ2 = ±π."""
    robot = load_robot("planar_2r")
    plan = make_plan(robot.limits, "grid", None, [121], 0, chunk=2000)
    return robot, plan, comparable(run_sweep(robot, plan))


def test_reference_sweep_finds_the_known_families(arm):
    _, plan, ref = arm
    assert plan.chunks == 8
    assert ref["summary"]["samples"] == 121 * 121
    # Grid values of θ2 at 0 and ±π are singular: 3 grid lines of 121 points.
    assert ref["summary"]["singular"] == 3 * 121
    assert sorted(round(f["fixed"][0]["value"], 6) for f in ref["families"]) == [
        0.0,
        round(math.pi, 6),
    ]


def test_local_engine_equals_run_sweep(arm):
    robot, plan, ref = arm
    assert comparable(sweep_on(LocalEngine(1), robot, plan)) == ref
    assert comparable(sweep_on(LocalEngine(2), robot, plan)) == ref


def test_local_cluster_equals_local_sweep(arm, cluster):
    robot, plan, ref = arm
    res = sweep_on(cluster, robot, plan)
    assert res.workers == 2 and not res.partial
    assert comparable(res) == ref


def test_killed_worker_chunk_is_rerun_with_the_same_result(arm, cluster, kill_dir):
    robot, plan, ref = arm
    marker = kill_dir / "kill-once"
    marker.touch()
    res = sweep_on(cluster, robot, plan)
    assert not marker.exists()  # a worker took the hook and died
    assert comparable(res) == ref


def test_ctrl_c_cancels_and_keeps_what_finished(arm, cluster):
    robot, plan, _ = arm
    task = make_task(robot, plan, Settings(), SweepSettings(), 2)
    calls = []

    def interrupt(done, total):
        calls.append(done)
        if done >= 2:
            raise KeyboardInterrupt

    tally, partial = run_chunks(robot, task, cluster, None, None, interrupt)
    assert partial and 2 <= len(tally.chunks) < plan.chunks
    # The remaining futures were cancelled: the client holds none of them.
    assert not cluster.client.futures


def test_batches_cover_every_chunk_once():
    got = batches(list(range(10)), chunk=100, workers=2, task_samples=300)
    assert [i for b in got for i in b] == list(range(10))
    assert max(len(b) for b in got) == 3
    # Never fewer than 2 tasks per worker when there are enough chunks.
    assert len(batches(list(range(10)), 100, 2, 10**9)) >= 4
    assert batches([], 100, 2, 300) == []


def test_missing_dask_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingExtraError, match=r"singscan\[distributed\]"):
        open_engine("local:1")


def test_bad_local_spec():
    with pytest.raises(OptionError, match="local:N"):
        open_engine("local:0")


def test_unreachable_scheduler_is_one_line_exit_2(capsys, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--scheduler", "tcp://127.0.0.1:1"])
    elapsed = time.perf_counter() - t0
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot reach the Dask scheduler")
    assert elapsed < CONNECT_TIMEOUT + 10  # "a few seconds", on a busy machine


def test_cli_without_dask_exits_2_with_the_install_hint(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--scheduler", "local:2"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1
    assert "pip install 'singscan[distributed]'" in err


def _worker_signals():
    import os
    import signal

    return os.getpgid(0), signal.getsignal(signal.SIGINT) == signal.SIG_IGN


def test_local_cluster_workers_leave_interrupts_to_singscan(cluster):
    # A signal to the command's group (Ctrl-C, `timeout -s TERM`) must reach
    # only singscan, which stops the cluster, as with a local pool's workers.
    # A worker killed by an earlier test is restarted by its nanny: wait for it.
    cluster.client.wait_for_workers(2, timeout=60)
    got = cluster.client.run(_worker_signals)
    assert len(got) == 2
    for pgid, ignores_sigint in got.values():
        assert pgid != os.getpgid(0) and ignores_sigint
