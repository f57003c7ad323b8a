"""Integrity of what a sweep reads back (issue 24, defects 6 and 12, and the
seeded foreign-fingerprint bug): a checkpoint chunk edited into other valid
JSON, or copied in from another seed's run, is recomputed, never trusted; a
chunk name taken by a directory is one error before the sweep; a chunk that
cannot be saved does not lose the sweep; an edited shard part is refused by
``merge`` with one line naming it.

The truth each test rests on is the uninterrupted, checkpoint-free sweep of the
same plan (computed without any file read back), not a stored value."""

from __future__ import annotations

import errno
import json
import shutil

import pytest

from singscan.cli import main
from singscan.engines.checkpoint import Checkpoint
from singscan.engines.driver import LocalEngine, run_sweep, sweep_on
from singscan.exceptions import OptionError
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan


def comparable(res) -> dict:
    d = json.loads(json.dumps(res.to_json()))
    for key in ("elapsed_s", "configs_per_s"):
        d["summary"].pop(key)
    d["settings"].pop("workers")
    return d


class First:
    """A progress callback recording the chunks already done at the start."""

    def __init__(self) -> None:
        self.first: int | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.first is None:
            self.first = done


@pytest.fixture(scope="module")
def arm():
    robot = load_robot("planar_3r")
    plan = make_plan(robot.limits, "sobol", 6000, None, 1, chunk=1000)
    return robot, plan, comparable(run_sweep(robot, plan))


def checkpointed(arm, where):
    robot, plan, _ = arm
    sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(where))
    return sorted(where.glob("chunk-*.json"))


def resume(arm, where):
    robot, plan, _ = arm
    seen = First()
    res = sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(where), progress=seen)
    return res, seen.first


def test_chunk_edited_into_valid_json_is_recomputed(arm, tmp_path):
    """Defect 12: `tally.singular + 500` in one chunk used to be trusted."""
    _, plan, ref = arm
    files = checkpointed(arm, tmp_path / "ck")
    obj = json.loads(files[2].read_text())
    obj["tally"]["singular"] += 500  # still valid JSON, still a valid tally
    files[2].write_text(json.dumps(obj))
    res, first = resume(arm, tmp_path / "ck")
    assert first == plan.chunks - 1  # the edited chunk was not counted as done
    assert comparable(res) == ref
    assert json.loads(files[2].read_text())["tally"]["singular"] == obj["tally"]["singular"] - 500


def test_chunk_with_a_foreign_fingerprint_is_recomputed(arm, tmp_path):
    """Seeded bug: a chunk of another seed's run, copied in, merged silently.

    The copied file is whole and consistent (its own digest matches), so only
    the fingerprint check can reject it: this test fails if that check goes."""
    robot, plan, ref = arm
    mine = checkpointed(arm, tmp_path / "seed1")
    other = make_plan(robot.limits, "sobol", 6000, None, 2, chunk=1000)
    sweep_on(LocalEngine(1), robot, other, checkpoint_dir=str(tmp_path / "seed2"))
    foreign = tmp_path / "seed2" / mine[3].name
    assert json.loads(foreign.read_text())["tally"] != json.loads(mine[3].read_text())["tally"]
    shutil.copyfile(foreign, mine[3])
    res, first = resume(arm, tmp_path / "seed1")
    assert first == plan.chunks - 1
    assert comparable(res) == ref


def test_chunk_without_a_digest_is_recomputed(arm, tmp_path):
    _, plan, ref = arm
    files = checkpointed(arm, tmp_path / "ck")
    obj = json.loads(files[0].read_text())
    del obj["digest"]
    files[0].write_text(json.dumps(obj))
    res, first = resume(arm, tmp_path / "ck")
    assert first == plan.chunks - 1 and comparable(res) == ref


def test_chunk_that_is_a_directory_is_one_error_before_the_sweep(capsys, tmp_path):
    """Defect 6: it used to be exit 3 after the whole sweep, the result lost."""
    ck = tmp_path / "ck"
    args = ["sweep", "planar_2r", "--grid", "300", "--checkpoint", str(ck), "--json"]
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 0
    capsys.readouterr()
    chunk = ck / "chunk-00000003.json"
    chunk.unlink()
    chunk.mkdir()
    others = {p: p.stat().st_mtime_ns for p in ck.glob("chunk-*.json")}
    with pytest.raises(SystemExit) as exc:
        main(args)
    out, err = capsys.readouterr()
    assert exc.value.code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert "chunk-00000003.json is a directory" in err and "--checkpoint" in err
    assert out == ""
    assert {p: p.stat().st_mtime_ns for p in ck.glob("chunk-*.json")} == others  # nothing ran


def test_a_chunk_that_cannot_be_saved_does_not_lose_the_sweep(arm, tmp_path, monkeypatch, caplog):
    robot, plan, ref = arm
    real = Checkpoint._write

    def full_disk(self, path, obj):
        if path.name.startswith("chunk-") and path.name != "chunk-00000000.json":
            raise OSError(errno.ENOSPC, "No space left on device")
        real(self, path, obj)

    monkeypatch.setattr(Checkpoint, "_write", full_disk)
    res = sweep_on(LocalEngine(1), robot, plan, checkpoint_dir=str(tmp_path / "ck"))
    assert not res.partial and comparable(res) == ref
    assert [p.name for p in (tmp_path / "ck").glob("chunk-*.json")] == ["chunk-00000000.json"]
    warnings = [r.getMessage() for r in caplog.records if "cannot save" in r.getMessage()]
    assert len(warnings) == 1 and "No space left on device" in warnings[0]


# -- shard parts --------------------------------------------------------------------
SWEEP = ["sweep", "planar_2r", "--grid", "300"]


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    d = tmp_path_factory.mktemp("parts")
    paths = [d / f"part{k}.json" for k in range(2)]
    for k, path in enumerate(paths):
        with pytest.raises(SystemExit) as exc:
            main([*SWEEP, "--shard", f"{k}/2", "--out", str(path)])
        assert exc.value.code == 0
    return paths


def test_parts_carry_the_digest_of_their_contents(parts):
    from singscan.engines.shards import part_digest

    for path in parts:
        obj = json.loads(path.read_text())
        assert obj["digest"] == part_digest(obj)
        assert len(obj["digest"]) == 64


@pytest.mark.parametrize(
    "edit",
    [
        lambda o: o["tally"].__setitem__("singular", o["tally"]["singular"] + 500),
        lambda o: o.__setitem__("elapsed_s", o["elapsed_s"] + 1.0),
        lambda o: o["tally"]["worst"][0].__setitem__("sigma_ratio", 0.5),
        lambda o: o.pop("digest"),
    ],
    ids=["singular+500", "elapsed", "worst", "no-digest"],
)
def test_merge_refuses_an_edited_part_naming_it(capsys, parts, tmp_path, edit):
    obj = json.loads(parts[1].read_text())
    edit(obj)
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(obj))
    code, out, err = run(capsys, "merge", parts[0], edited, "--json")
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert str(edited) in err and "digest" in err
    assert out == ""
    code, out, err = run(capsys, "merge", parts[0], parts[1], "--json")  # the originals merge
    assert code == 0, err


def test_read_part_names_the_file(parts, tmp_path):
    from singscan.engines.shards import read_part

    obj = json.loads(parts[0].read_text())
    obj["shard"]["index"] = 1
    edited = tmp_path / "moved.json"
    edited.write_text(json.dumps(obj))
    with pytest.raises(OptionError, match="moved.json does not match its digest"):
        read_part(edited)
