"""The JSON contract: shipped schemas, `singscan schema`, and real outputs validated
against them (jsonschema, draft 2020-12), with no NaN or Infinity anywhere."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

import singscan
from singscan.cli import main

SCHEMA_DIR = Path(singscan.__file__).parent / "schemas"
MINE = ("check", "info", "path", "robots")


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def strict_json(text: str):
    """Parse, refusing the NaN / Infinity / -Infinity tokens Python would accept."""

    def refuse(token):
        raise AssertionError(f"non-standard JSON constant {token} in output")

    return json.loads(text, parse_constant=refuse)


def validator(name: str) -> jsonschema.Draft202012Validator:
    schema = json.loads((SCHEMA_DIR / f"{name}.json").read_text())
    return jsonschema.Draft202012Validator(schema)


def output(capsys, *args, expect: int = 0) -> dict:
    code, out, err = run(capsys, *args, "--json")
    assert code == expect, err
    return strict_json(out)


def assert_valid(name: str, obj: dict) -> None:
    assert obj["schema"] == f"singscan.{name}/{VERSIONS.get(name, 1)}"
    errors = sorted(validator(name).iter_errors(obj), key=lambda e: list(e.path))
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors[:5])


@pytest.fixture(scope="module")
def trajectories(tmp_path_factory):
    d = tmp_path_factory.mktemp("traj")
    (d / "cross.csv").write_text("time,joint1,joint2\n0,0.3,0.805\n1,0.3,-0.7\n2,0.9,0.4\n")
    (d / "clear.json").write_text(json.dumps([[0.0, 0.5], [1.0, 2.5]]))
    (d / "one.yaml").write_text("joint_names: [joint1, joint2]\npoints: [[0.2, 1.0]]\n")
    (d / "gimbal.csv").write_text("joint1,joint2\n1.0,1.0\n0.2,1.0\n")
    return d


#: Schemas past their first version (path/2: waypoints only on request).
VERSIONS = {"path": 2}


def test_shipped_schemas_are_valid_draft_2020_12():
    names = sorted(p.stem for p in SCHEMA_DIR.glob("*.json"))
    assert set(MINE) <= set(names)
    for name in names:
        schema = json.loads((SCHEMA_DIR / f"{name}.json").read_text())
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        assert schema["title"].startswith(f"singscan.{name}/")
    for name in MINE:
        schema = json.loads((SCHEMA_DIR / f"{name}.json").read_text())
        assert schema["title"] == f"singscan.{name}/{VERSIONS.get(name, 1)}"
        assert schema["properties"]["schema"] == {"const": schema["title"]}
        assert schema.get("additionalProperties", True) is True  # adding fields is allowed


def test_schema_command_lists_every_shipped_schema(capsys):
    code, out, _ = run(capsys, "schema")
    assert code == 0
    listed = [line.split("\t") for line in out.strip().splitlines()]
    # Whatever schemas/*.json exist (sweep's included when it is there).
    assert [n for n, _ in listed] == sorted(p.stem for p in SCHEMA_DIR.glob("*.json"))
    assert all(title.startswith(f"singscan.{n}/") for n, title in listed)


@pytest.mark.parametrize(
    "name", ["path", "singscan.path/2", "singscan.check", "CHECK", "info", "robots"]
)
def test_schema_command_prints_the_shipped_file(capsys, name):
    code, out, _ = run(capsys, "schema", name)
    assert code == 0
    stem = name.lower().removeprefix("singscan.").split("/")[0]
    assert json.loads(out) == json.loads((SCHEMA_DIR / f"{stem}.json").read_text())


def test_schema_command_unknown_name(capsys):
    code, out, err = run(capsys, "schema", "nope")
    assert code == 2 and out == ""
    assert err.startswith("error: unknown schema 'nope'") and err.count("\n") == 1


def test_check_outputs_validate(capsys):
    for q in (["0.3", "1.2"], ["0.3", "0"], ["0", "0"], ["0", "3.141592653589793"]):
        assert_valid("check", output(capsys, "check", "--q", *q))
    # q = (0, 0): σ_min is exactly 0, so κ and ‖J⁺‖ are infinite — null, never Infinity.
    j = output(capsys, "check", "--q", "0", "0")
    assert j["condition_number"] is None and j["pseudoinverse"]["norm"] is None


def test_check_output_ur5_validates(capsys):
    assert_valid("check", output(capsys, "check", "ur5", "--q", "0", "-1", "1", "0.5", "0", "0.3"))


def test_info_and_robots_outputs_validate(capsys):
    assert_valid("info", output(capsys, "info"))
    assert_valid("info", output(capsys, "info", "ur5"))
    assert_valid("robots", output(capsys, "robots"))


def test_path_outputs_validate(capsys, trajectories):
    d = trajectories
    cross = output(capsys, "path", d / "cross.csv", "--margin", "0.05", expect=1)
    assert_valid("path", cross)
    assert cross["events"] and cross["trajectory"]["has_time"]
    clear = output(capsys, "path", d / "clear.json", "--waypoints")
    assert_valid("path", clear)
    assert clear["events"] == [] and clear["settings"]["margin"] is None
    assert len(clear["waypoints"]) == 2 and list(clear)[-1] == "waypoints"
    one = output(capsys, "path", d / "one.yaml")
    assert_valid("path", one)
    assert one["trajectory"]["segments"] == 0
    gimbal = output(capsys, "path", d / "gimbal.csv", "--euler", "XZY")
    assert_valid("path", gimbal)
    assert [e["kind"] for e in gimbal["events"]] == ["gimbal-lock"]
    # A waypoint with σ_min exactly 0 (infinite κ) as the worst point.
    (d / "zero.csv").write_text("0,0\n0.5,0.5\n")
    zero = output(capsys, "path", d / "zero.csv")
    assert_valid("path", zero)
    assert zero["worst"]["condition_number"] is None


def test_path_output_ur5_validates(capsys):
    examples = Path(__file__).resolve().parents[2] / "examples" / "ci"
    assert_valid("path", output(capsys, "path", "ur5", examples / "ur5_wrist_crossing.csv"))


def test_schemas_reject_a_removed_or_renamed_field(capsys, trajectories):
    j = output(capsys, "path", trajectories / "clear.json")
    renamed = dict(j)
    renamed["worst_point"] = renamed.pop("worst")
    assert not validator("path").is_valid(renamed)
    c = output(capsys, "check", "--q", "0.3", "1.2")
    del c["classification"]
    assert not validator("check").is_valid(c)
    # Adding a field is allowed (no version bump).
    c2 = output(capsys, "check", "--q", "0.3", "1.2")
    c2["new_field"] = 1
    assert validator("check").is_valid(c2)


def test_python_validate_helper(capsys):
    from singscan.report.schema import validate

    validate(output(capsys, "check", "--q", "0.3", "1.2"))
    with pytest.raises(jsonschema.ValidationError):
        validate({"schema": "singscan.check/1"})
