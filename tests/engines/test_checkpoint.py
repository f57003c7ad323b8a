"""Checkpoints: an interrupted run resumed gives the uninterrupted result and
recomputes only what was missing; corrupt chunk files are recomputed; a
checkpoint of another sweep is refused."""

from __future__ import annotations

import json

import pytest

from singscan.classify.analysis import Settings, generic_rank
from singscan.cli import main
from singscan.engines.checkpoint import Checkpoint
from singscan.engines.driver import LocalEngine, run_sweep, sweep_on
from singscan.exceptions import OptionError
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan
from singscan.sweep.result import SweepSettings
from singscan.sweep.tasks import make_task


def comparable(res) -> dict:
    d = json.loads(json.dumps(res.to_json()))
    for key in ("elapsed_s", "configs_per_s"):
        d["summary"].pop(key)
    d["settings"].pop("workers")
    return d


@pytest.fixture(scope="module")
def arm():
    robot = load_robot("planar_3r")
    plan = make_plan(robot.limits, "sobol", 6000, None, 1, chunk=1000)
    return robot, plan, comparable(run_sweep(robot, plan))


class Stop:
    """A progress callback that presses Ctrl-C once ``after`` chunks are done;
    it also records the first report (chunks already done at the start)."""

    def __init__(self, after: int | None = None) -> None:
        self.after, self.first = after, None

    def __call__(self, done: int, total: int) -> None:
        if self.first is None:
            self.first = done
        if self.after is not None and done >= self.after:
            raise KeyboardInterrupt


def test_resume_after_interruption_equals_uninterrupted(arm, tmp_path):
    robot, plan, ref = arm
    ck = tmp_path / "ck"
    cut = sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(ck), progress=Stop(after=2))
    assert cut.partial and cut.samples == 2000
    assert len(list(ck.glob("chunk-*.json"))) == 2
    resumed = Stop()
    res = sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(ck), progress=resumed)
    assert resumed.first == 2  # the two done chunks were read, not recomputed
    assert not res.partial and comparable(res) == ref
    assert len(list(ck.glob("chunk-*.json"))) == plan.chunks
    assert not list(ck.glob(".tmp-*"))


def test_corrupt_chunk_is_recomputed(arm, tmp_path):
    robot, plan, ref = arm
    ck = tmp_path / "ck"
    sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(ck))
    files = sorted(ck.glob("chunk-*.json"))
    files[1].write_text(files[1].read_text()[:200])  # truncated
    files[3].write_text(files[4].read_text())  # another chunk under this name
    resumed = Stop()
    res = sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(ck), progress=resumed)
    assert resumed.first == plan.chunks - 2
    assert comparable(res) == ref
    assert json.loads(files[1].read_text())["index"] == 1  # rewritten whole


def test_foreign_checkpoint_is_refused(arm, tmp_path):
    robot, plan, _ = arm
    ck = tmp_path / "ck"
    sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(ck))
    other = make_plan(robot.limits, "sobol", 6000, None, 2, chunk=1000)
    with pytest.raises(OptionError, match="another plan"):
        sweep_on(LocalEngine(1), robot, other, checkpoint_dir=str(ck))
    with pytest.raises(OptionError, match="other settings"):
        sweep_on(LocalEngine(1), robot, plan, Settings(kappa=50.0), checkpoint_dir=str(ck))
    two = load_robot("planar_2r")
    with pytest.raises(OptionError, match="another robot"):
        sweep_on(
            LocalEngine(1),
            two,
            make_plan(two.limits, "sobol", 6000, None, 1, chunk=1000),
            checkpoint_dir=str(ck),
        )


def test_not_a_checkpoint_directory(arm, tmp_path):
    robot, plan, _ = arm
    task = make_task(robot, plan, Settings(), SweepSettings(), generic_rank(robot, 1e-6))
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OptionError, match="not a singscan checkpoint"):
        Checkpoint(tmp_path, task)
    with pytest.raises(OptionError, match="is a file"):
        Checkpoint(tmp_path / "notes.txt", task)
    keep = make_task(robot, plan, Settings(), SweepSettings(keep_samples=True), 2)
    with pytest.raises(OptionError, match="per-sample"):
        Checkpoint(tmp_path / "new", keep)


def test_cli_checkpoint_resume_and_refusal(capsys, tmp_path):
    ck = tmp_path / "ck"
    args = ["sweep", "planar_2r", "--grid", "200", "--checkpoint", str(ck), "--json"]
    for _ in range(2):
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 0
    text = capsys.readouterr().out
    first, end = json.JSONDecoder().raw_decode(text)
    second, _ = json.JSONDecoder().raw_decode(text[end:].lstrip())
    for d in (first, second):
        d["summary"].pop("elapsed_s"), d["summary"].pop("configs_per_s")
    assert first == second and first["summary"]["samples"] == 40_000
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "planar_2r", "--grid", "150", "--checkpoint", str(ck)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "another plan" in err
