"""Shards: K/N runs merged by `singscan merge` equal one run; parts from another
sweep, missing, duplicated or interrupted shards are refused with one line."""

from __future__ import annotations

import json
import math

import jsonschema
import pytest

from singscan.cli import main
from singscan.engines.driver import LocalEngine
from singscan.engines.shards import Shard, parse_shard, part_digest, sweep_shard
from singscan.exceptions import OptionError
from singscan.model.loading import load_robot
from singscan.report.schema import load_schema
from singscan.sampling.plan import make_plan

# 2R arm, 300 × 300 grid: 90 000 samples in 6 chunks of 16 384.
SWEEP = ["sweep", "planar_2r", "--grid", "300"]


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def comparable(text: str) -> dict:
    d = json.loads(text)
    for key in ("elapsed_s", "configs_per_s"):
        d["summary"].pop(key)
    d["settings"].pop("workers")
    return d


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    d = tmp_path_factory.mktemp("shards")
    paths = []
    for k in range(3):
        path = d / f"part{k}.json"
        with pytest.raises(SystemExit) as exc:
            main([*SWEEP, "--shard", f"{k}/3", "--out", str(path)])
        assert exc.value.code == 0
        paths.append(path)
    foreign = d / "foreign.json"
    with pytest.raises(SystemExit):
        main([*SWEEP, "--band", "0.02", "--shard", "1/3", "--out", str(foreign)])
    return paths, foreign


def test_parse_shard():
    assert parse_shard("2/5") == Shard(2, 5)
    assert Shard(1, 3).chunks(7) == [1, 4]
    for bad in ("3/3", "-1/2", "1", "a/b", "0/0"):
        with pytest.raises(OptionError, match="K/N") as exc:
            parse_shard(bad)
        assert exc.value.parameter == "shard"


def test_parts_validate_against_the_partial_schema(parts):
    validator = jsonschema.Draft202012Validator(load_schema("partial"))
    for k, path in enumerate(parts[0]):
        obj = json.loads(path.read_text())
        validator.validate(obj)
        assert obj["shard"] == {"index": k, "count": 3}
        assert obj["tally"]["chunks"] == list(range(k, 6, 3))


def test_merged_shards_equal_one_run(capsys, parts):
    code, one, err = run(capsys, *SWEEP, "--json")
    assert code == 0, err
    code, merged, err = run(capsys, "merge", *reversed(parts[0]), "--json")
    assert code == 0, err
    assert comparable(merged) == comparable(one)
    res = json.loads(merged)
    jsonschema.Draft202012Validator(load_schema("sweep")).validate(res)
    # Independent truth: θ2 = 0 and θ2 = ±π are the 2R arm's singular sets
    # (found to within a grid step: 0 is not a point of a 300-point grid on [-π, π]).
    values = sorted(abs(f["fixed"][0]["value"]) for f in res["families"])
    assert values == pytest.approx([0.0, math.pi], abs=2 * math.pi / 299)
    assert res["summary"]["samples"] == 90_000


@pytest.mark.parametrize(
    "which, message",
    [
        ("missing", "missing shard 2/3"),
        ("twice", "shard 1/3 given twice"),
        ("foreign", "is from another sweep"),
    ],
)
def test_merge_refuses(capsys, parts, which, message):
    paths, foreign = parts
    given = {
        "missing": paths[:2],
        "twice": [paths[0], paths[1], paths[1], paths[2]],
        "foreign": [paths[0], foreign, paths[2]],
    }[which]
    code, out, err = run(capsys, "merge", *given)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err


def test_merge_refuses_interrupted_and_broken_parts(capsys, parts, tmp_path):
    paths, _ = parts
    robot = load_robot("planar_2r")
    plan = make_plan(robot.limits, None, None, [300], 0)

    def interrupt(done, total):
        if done >= 1:
            raise KeyboardInterrupt

    obj = sweep_shard(LocalEngine(1), robot, plan, Shard(2, 3), progress=interrupt)
    assert obj["partial"] and obj["tally"]["chunks"] == [2]
    cut = tmp_path / "cut.json"
    cut.write_text(json.dumps(obj))
    code, _, err = run(capsys, "merge", paths[0], paths[1], cut)
    assert code == 2 and "interrupted shard 2/3 (1 of 2 chunks)" in err
    obj = json.loads(paths[2].read_text())
    obj["plan"]["seed"] = 7  # contents no longer match the digest, nor the fingerprint
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(obj))
    code, _, err = run(capsys, "merge", paths[0], paths[1], edited)
    assert code == 2 and "digest" in err and "edited" in err
    obj["digest"] = part_digest(obj)  # digest recomputed: the fingerprint still catches it
    edited.write_text(json.dumps(obj))
    code, _, err = run(capsys, "merge", paths[0], paths[1], edited)
    assert code == 2 and "fingerprint" in err
    truncated = tmp_path / "truncated.json"
    truncated.write_text(paths[2].read_text()[:100])
    code, _, err = run(capsys, "merge", paths[0], paths[1], truncated)
    assert code == 2 and err.count("\n") == 1 and "not JSON" in err


def test_shard_refuses_per_sample_output(capsys, tmp_path):
    code, _, err = run(capsys, *SWEEP, "--shard", "0/2", "--out", tmp_path / "x.npz")
    assert code == 2 and ".json" in err
    code, _, err = run(capsys, *SWEEP, "--shard", "0/2", "--plot", tmp_path / "x.png")
    assert code == 2 and "--plot" in err
