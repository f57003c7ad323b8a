"""The `singscan` command as a user runs it (subprocess of the installed entry point)."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from conftest import ROBOTS, planar_2r_jacobian


def strict_json(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def ok_json(cli, *args, rc=0):
    proc = cli(*args, "--json")
    assert proc.returncode == rc, proc.stderr
    assert "Traceback" not in proc.stderr
    return strict_json(proc.stdout)


# ---------------------------------------------------------------------------
# Normal use
# ---------------------------------------------------------------------------
def test_check_default_robot(cli):
    proc = cli("check", "--q", "0", "0")
    assert proc.returncode == 0, proc.stderr
    assert "BOUNDARY" in proc.stdout
    assert proc.stderr == ""


def test_check_negative_values_space_separated(cli):
    data = ok_json(cli, "check", "--q", "-1.57", "0.3")
    assert data["q"] == [-1.57, 0.3]
    assert data["classification"] == "regular" and data["rank"] == 2
    s = np.linalg.svd(planar_2r_jacobian([-1.57, 0.3], 1, 1) / 2, compute_uv=False)
    np.testing.assert_allclose(data["singular_values"], s, rtol=1e-9)
    assert data["condition_number"] == pytest.approx(s[0] / s[1], rel=1e-9)


@pytest.mark.parametrize("value", ["-1.57 0.3", "-1.57,0.3", " -1.57, 0.3 "])
def test_check_one_quoted_list_starting_negative(cli, value):
    """A quoted list whose first value is negative is values, not an option name."""
    data = ok_json(cli, "check", "--q", value)
    assert data["q"] == [-1.57, 0.3]


def test_a_quoted_option_lookalike_is_still_an_option(cli):
    """Only numbers are taken as values: a quoted ``"-x 1"`` is still an option name."""
    proc = cli("check", "--q", "0", "0", "-x 1")
    assert proc.returncode == 2 and proc.stderr.startswith("error:")


def test_check_equals_sign_comma_separated(cli):
    data = ok_json(cli, "check", "--q=-1.57,0.3")
    assert data["q"] == [-1.57, 0.3]


def test_check_degrees(cli):
    data = ok_json(cli, "check", "--q", "90", "-45", "--deg")
    assert data["q"] == pytest.approx([math.pi / 2, -math.pi / 4], abs=1e-12)
    # ZYX yaw of a planar arm is theta1 + theta2 = 45 degrees.
    assert data["euler"]["angles"][0] == pytest.approx(math.pi / 4, abs=1e-12)


@pytest.mark.parametrize("t1", ["0", "0.3"])
def test_check_json_at_singular_configuration(cli, t1):
    data = ok_json(cli, "check", "--q", t1, "0")
    for key in (
        "schema",
        "robot",
        "q",
        "rank",
        "generic_rank",
        "singular_values",
        "condition_number",
        "manipulability",
        "classification",
        "singular",
        "null_space",
        "lost_directions",
        "euler",
        "pseudoinverse",
        "flags",
    ):
        assert key in data
    assert data["classification"] == "boundary" and data["singular"] is True
    assert data["condition_number"] is None
    # null space of J(theta1, 0) is spanned by (l2, -(l1 + l2)) = (1, -2)
    v = np.array(data["null_space"][0])
    assert abs(v @ np.array([1.0, -2.0]) / math.sqrt(5)) == pytest.approx(1.0, abs=1e-12)
    assert strict_json(json.dumps(data)) == data


def test_check_other_robots(cli):
    data = ok_json(
        cli, "check", ROBOTS / "puma560_dh.yaml", "--q", "0.4", "0.8", "-0.5", "0.5", "0", "-0.3"
    )
    assert data["rank"] == 5 and data["robot"]["nq"] == 6
    data = ok_json(cli, "check", "planar_3r", "--q", "0.3", "0", "3.141592653589793")
    assert data["classification"] == "interior"


# ---------------------------------------------------------------------------
# --fail-on exit codes
# ---------------------------------------------------------------------------
def test_fail_on_singular(cli):
    assert cli("check", "--q", "0", "0", "--fail-on", "singular").returncode == 1
    assert cli("check", "--q", "0.3", "1.2", "--fail-on", "singular").returncode == 0


def test_fail_on_ill_conditioned(cli):
    # theta2 = 0.01: rank 2 (regular) but kappa = sigma_1 / sigma_2 >> 100.
    s = np.linalg.svd(planar_2r_jacobian([0.3, 0.01], 1, 1), compute_uv=False)
    assert s[0] / s[1] > 100
    assert cli("check", "--q", "0.3", "0.01", "--fail-on", "ill-conditioned").returncode == 1
    assert cli("check", "--q", "0.3", "0.01", "--fail-on", "singular").returncode == 0
    assert cli("check", "--q", "0.3", "1.5", "--fail-on", "ill-conditioned").returncode == 0


def test_fail_on_gimbal_lock(cli):
    # The planar tool turns about z only: the ZYZ middle angle is always 0.
    assert (
        cli("check", "--q", "0.3", "1.2", "--euler", "ZYZ", "--fail-on", "gimbal-lock").returncode
        == 1
    )
    assert cli("check", "--q", "0.3", "1.2", "--fail-on", "gimbal-lock").returncode == 0


def test_fail_on_gimbal_lock_ur5(cli, ur5_gimbal_q):
    q = [repr(float(v)) for v in ur5_gimbal_q]
    proc = cli(
        "check", ROBOTS / "ur5.yaml", "--q", *q, "--json", "--fail-on", "gimbal-lock,singular"
    )
    assert proc.returncode == 1, proc.stderr
    data = strict_json(proc.stdout)
    assert data["classification"] == "regular" and data["flags"] == ["gimbal-lock"]
    assert (
        cli(
            "check", ROBOTS / "ur5.yaml", "--q", *q, "--fail-on", "singular,ill-conditioned"
        ).returncode
        == 0
    )


def test_fail_on_several_conditions(cli):
    assert (
        cli("check", "--q", "0.3", "1.2", "--fail-on", "singular,ill-conditioned").returncode == 0
    )
    assert cli("check", "--q", "0.3", "0", "--fail-on", "gimbal-lock,singular").returncode == 1


# ---------------------------------------------------------------------------
# Other commands
# ---------------------------------------------------------------------------
def test_info(cli):
    proc = cli("info")
    assert proc.returncode == 0 and "joint1" in proc.stdout
    data = ok_json(cli, "info", ROBOTS / "planar_3r.yaml")
    assert data["generic_rank"] == 2 and data["robot"]["nq"] == 3
    assert [j["name"] for j in data["joints"]] == ["joint1", "joint2", "joint3"]


def test_robots(cli):
    proc = cli("robots")
    assert proc.returncode == 0 and "planar_2r" in proc.stdout
    data = ok_json(cli, "robots")
    assert {"planar_2r", "planar_3r", "puma560_dh", "ur5", "panda"} <= set(data["builtin"])
    assert {"ur5", "panda"} <= set(data["example_robot_data"])


def test_version(cli):
    proc = cli("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("singscan ")


def test_help_names_the_values_of_strict_options(capsys):
    """Options read by a strict parser show the kind of value, not the parser's name."""
    for command, flag, kind in (
        ("check", "--tol", "<float>"),
        ("check", "--margin-deg", "<float>"),
        ("sweep", "--seed", "<int>"),
        ("path", "--step", "<float>"),
        ("servo-thresholds", "--stop-deg", "<float>"),
    ):
        code, out, err = run_main(capsys, [command, "--help"])
        assert code == 0, err
        assert f"{flag} {kind}" in " ".join(out.split()), (command, flag)
        assert "strict_" not in out


def test_joints_option_on_ur5_spec(cli):
    proc = cli(
        "check",
        ROBOTS / "ur5.yaml",
        "--joints",
        "shoulder_lift_joint",
        "elbow_joint",
        "--q",
        "-1.1",
        "0.7",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    assert strict_json(proc.stdout)["robot"]["joints"] == ["shoulder_lift_joint", "elbow_joint"]


# ---------------------------------------------------------------------------
# Bad input: exit 2, exactly one line "error: ..." on stderr, no traceback
# ---------------------------------------------------------------------------
BAD_SPECS = {
    "malformed.yaml": "type: planar\nlinks: [1.0, 1.0\n",
    "unknown_type.yaml": "type: spaceship\nlinks: [1.0, 1.0]\n",
    "unknown_key.yaml": "type: planar\nlinks: [1.0, 1.0]\ncolour: red\n",
    "negative.yaml": "type: planar\nlinks: [1.0, -0.5]\n",
    "zero.yaml": "type: planar\nlinks: [1.0, 0]\n",
    "empty.yaml": "type: planar\nlinks: []\n",
    "erd_unknown.yaml": "type: example-robot-data\nrobot: no_such_robot_xyz\n",
    "bad.urdf": "<robot name='x'><link name='a'></robot",
}


@pytest.fixture(scope="session")
def bad_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    for name, text in BAD_SPECS.items():
        (d / name).write_text(text)
    (d / "x.yaml").mkdir()  # exists but is not a readable file
    return d


BAD_CASES = {
    "too-many-q": ["check", "--q", "0", "0", "0"],
    "too-few-q": ["check", "--q", "0"],
    "non-numeric-q": ["check", "--q", "a", "0"],
    "non-numeric-q-comma": ["check", "--q=0,zero"],
    "nan-q": ["check", "--q", "nan", "0"],
    "inf-q": ["check", "--q", "0", "inf"],
    "minus-inf-q": ["check", "--q=-inf,0"],
    "missing-file": ["check", "{bad}/missing.yaml", "--q", "0", "0"],
    "directory-as-file": ["check", "{bad}/x.yaml", "--q", "0", "0"],
    "malformed-yaml": ["check", "{bad}/malformed.yaml", "--q", "0", "0"],
    "unknown-type": ["check", "{bad}/unknown_type.yaml", "--q", "0", "0"],
    "unknown-key": ["check", "{bad}/unknown_key.yaml", "--q", "0", "0"],
    "negative-link": ["check", "{bad}/negative.yaml", "--q", "0", "0"],
    "zero-link": ["check", "{bad}/zero.yaml", "--q", "0", "0"],
    "empty-links": ["check", "{bad}/empty.yaml", "--q", "0"],
    "unknown-erd-name": ["check", "no_such_robot_xyz", "--q", "0"],
    "unknown-erd-name-in-spec": ["check", "{bad}/erd_unknown.yaml", "--q", "0"],
    "unknown-frame": ["check", "--frame", "no_such_frame", "--q", "0", "0"],
    "unknown-joint": ["check", "--joints", "no_such_joint", "--q", "0"],
    "urdf-not-xml": ["check", "{bad}/bad.urdf", "--q", "0"],
    "tol-zero": ["check", "--q", "0", "0", "--tol", "0"],
    "tol-negative": ["check", "--q", "0", "0", "--tol", "-1e-6"],
    "kappa-zero": ["check", "--q", "0", "0", "--kappa", "0"],
    "kappa-negative": ["check", "--q", "0", "0", "--kappa=-5"],
    "unknown-fail-on": ["check", "--q", "0", "0", "--fail-on", "everything"],
    "unknown-euler": ["check", "--q", "0", "0", "--euler", "QQQ"],
    "mixed-case-euler": ["check", "--q", "0", "0", "--euler", "ZYx"],
    "info-unknown-frame": ["info", "--frame", "no_such_frame"],
}


def run_main(capsys, args):
    """In-process `singscan.cli.main(args)`: (exit code, stdout, stderr).  Any exception
    other than SystemExit escaping main would be a traceback for the user."""
    from singscan.cli import main

    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    code = exc.value.code
    return (0 if code is None else code), out, err


def _assert_one_error_line(code, out, err):
    assert "Traceback" not in err and "Traceback" not in out
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error:"), err


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_input_is_one_error_line_and_exit_2(capsys, bad_dir, case):
    # In-process (fast) for the whole matrix ...
    args = [a.format(bad=bad_dir) for a in BAD_CASES[case]]
    _assert_one_error_line(*run_main(capsys, args))


@pytest.mark.parametrize(
    "case",
    [
        "too-many-q",
        "nan-q",
        "directory-as-file",
        "malformed-yaml",
        "unknown-erd-name",
        "urdf-not-xml",
        "tol-negative",
        "unknown-fail-on",
    ],
)
def test_bad_input_through_the_installed_command(cli, bad_dir, case):
    # ... and a sample of it through the real entry point.
    args = [a.format(bad=bad_dir) for a in BAD_CASES[case]]
    proc = cli(*args)
    _assert_one_error_line(proc.returncode, proc.stdout, proc.stderr)


def test_main_in_process_matches_exit_codes(capsys):
    assert run_main(capsys, ["check", "--q", "0", "0", "--fail-on", "singular"])[0] == 1
    assert run_main(capsys, ["check", "--q", "0.3", "1", "--fail-on", "singular"])[0] == 0


def test_unreadable_spec_file(capsys, tmp_path):
    path = tmp_path / "secret.yaml"
    path.write_text("type: planar\nlinks: [1, 1]\n")
    path.chmod(0)
    try:
        if os.access(path, os.R_OK):
            pytest.skip(
                "running as root: chmod 000 does not stop reading "
                "(the directory-as-file case covers an unreadable path)"
            )
        _assert_one_error_line(*run_main(capsys, ["check", path, "--q", "0", "0"]))
    finally:
        path.chmod(0o644)
