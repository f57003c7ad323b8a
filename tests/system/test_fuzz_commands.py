"""Every command and every option of the CLI, fed hostile values (hypothesis).

The options are read from the Typer application itself, so an option added
later is fuzzed without editing this file (:func:`test_every_option_is_fuzzed`
fails when a command or option has no value strategy).  Each (command, option)
pair runs on a quick working command line with the option replaced by hostile
values: tiny and huge floats (1e-300 … 1e300), negative and huge integers,
empty strings, non-ASCII digits, paths that are directories or missing, on a
two-joint, a one-joint and a planar six-joint robot.  The property, for every
input: exit code in {0, 1, 2, 130}; no traceback; exit 2 is one ``error:``
line; any ``--json`` output is strict JSON valid against its shipped schema
(checked by the wrapper tests/conftest.py puts around ``main``); and the run
ends within ``HANG_S`` seconds.  The budget is fixed: derandomised, a set
number of examples per test.
"""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

import pytest
import typer
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from singscan.cli import main
from singscan.cli.application import app

FUZZ = settings(
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
CODES = {0, 1, 2, 130}
HANG_S = 60

#: Hostile numbers as a user (or a script gone wrong) types them.
NUMBERS = [
    "1e-300",
    "1e300",
    "-1e300",
    "1e400",
    "-1",
    "0",
    "-0",
    "0.5",
    "-99999999999999999999",
    "99999999999999999999",
    "nan",
    "-inf",
    "",
    " ",
    "٣",  # ARABIC-INDIC DIGIT THREE
    "３",  # FULLWIDTH DIGIT THREE
    "1_0",
    "0x10",
    "x",
]
#: Sizes: no huge positive value (that is a legitimately long run, not bad input).
SIZES = [v for v in NUMBERS if v not in ("99999999999999999999", "1e300", "1e400")] + ["2", "7"]
STRINGS = ["", " ", "x", "é", "ee", "joint1", "joint1,joint1", ",", "--json", "../..", "\u0000x"]


def _files(tmp: Path) -> dict[str, str]:
    """Hostile paths, created once per test session."""
    (tmp / "dir.csv").mkdir(exist_ok=True)
    (tmp / "empty.csv").write_text("")
    (tmp / "spaces.csv").write_text("0.3 1\n0.2 0.5\n")
    (tmp / "header.csv").write_text("joint1,joint2\n")
    (tmp / "bad.csv").write_text("joint1,joint2\n0.1,0.2\n0.1,x\n")
    (tmp / "good.csv").write_text("joint1,joint2\n0.1,0.2\n0.3,1e-300\n")
    (tmp / "binary.json").write_bytes(b"\xff\xfe\x00garbage")
    (tmp / "big.json").write_text("[[1e300, -1e300], [0, 0]]")
    names = ["dir.csv", "empty.csv", "spaces.csv", "header.csv", "bad.csv", "good.csv"]
    return {k: str(tmp / k) for k in [*names, "binary.json", "big.json"]}


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """Robots and files the command lines use."""
    tmp = tmp_path_factory.mktemp("fuzz")
    (tmp / "one.yaml").write_text("name: one\ntype: planar\nlinks: [1.0]\n")
    (tmp / "six.yaml").write_text("name: six\ntype: planar\nlinks: [1, 1, 1, 1, 1, 1]\n")
    files = _files(tmp)
    robots = {"planar_2r": 2, str(tmp / "one.yaml"): 1, str(tmp / "six.yaml"): 6}
    # Two shard parts of one sweep, for merge.
    parts = [str(tmp / f"part{k}.json") for k in (0, 1)]
    for k, part in enumerate(parts):
        code = _run(["sweep", "planar_2r", "--samples", "64", "--shard", f"{k}/2", "--out", part])
        assert code == 0
    return {"tmp": tmp, "files": files, "robots": robots, "parts": parts}


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang(f"no answer within {HANG_S} s")


def _run(argv, stdin: bytes = b"") -> int:
    """``main(argv)`` with ``stdin`` as standard input (for ROBOT ``-``)."""
    import io
    import sys

    old = signal.signal(signal.SIGALRM, _alarm)
    old_stdin = sys.stdin
    sys.stdin = io.TextIOWrapper(io.BytesIO(stdin), encoding="utf-8")
    signal.alarm(HANG_S)
    try:
        main([str(a) for a in argv])
        return 0
    except SystemExit as exc:
        return 0 if exc.code is None else int(exc.code)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        sys.stdin = old_stdin


#: Failures whose fix belongs to another engineer this round (issue 24): the property
#: is still checked, and a failure matching one of these is reported as an expected
#: failure naming it.  Remove an entry when its fix has merged.
KNOWN_ELSEWHERE: list = []  # (applies(argv), reason): a defect fixed on another branch


def assert_property(argv, capfd, stdin: bytes = b"") -> int:
    argv = [str(a) for a in argv]
    try:
        return _check(argv, capfd, stdin)
    except AssertionError:
        for applies, reason in KNOWN_ELSEWHERE:
            if applies(argv):
                pytest.xfail(reason)
        raise


def _check(argv, capfd, stdin: bytes = b"") -> int:
    capfd.readouterr()
    code = _run(argv, stdin)
    out, err = capfd.readouterr()
    assert code in CODES, (argv, code, err[-2000:])
    assert "Traceback" not in err and "internal error" not in err, (argv, err[-2000:])
    if code == 2:
        lines = err.strip().splitlines()
        assert lines and lines[-1].startswith("error: "), (argv, err)
    return code


# ---------------------------------------------------------------------------
# The commands and options, read from the application
# ---------------------------------------------------------------------------
def commands() -> dict[str, Any]:
    group = typer.main.get_command(app)
    return dict(group.commands)  # type: ignore[attr-defined]


def options(cmd: Any) -> list[Any]:
    return [p for p in cmd.params if p.name != "help"]


def option_name(p: Any) -> str:
    return p.opts[0] if _is_option(p) else p.name.upper()


def _is_option(p) -> bool:
    # Typer ships its own click: compare kinds by name, not by class.
    return p.param_type_name == "option"


#: Values per option (beyond the hostile NUMBERS / STRINGS), and the options that are sizes.
SPECIFIC: dict[str, list[str]] = {
    "--task": ["position", "planar", "x,y", "wz", "xyz", "x x", "full"],
    "--euler": ["ZYX", "XYZ", "zyx", "ABC"],
    "--fail-on": ["singular", "ill-conditioned,gimbal-lock", "singular,x"],
    "--method": ["sobol", "grid", "random", "halton"],
    "--metric": ["sigma_min", "kappa", "manipulability", "rank"],
    "--kind": ["map", "sigma", "posture", "histogram"],
    "--projection": ["2d", "pca", "slice"],
    "--size": ["4x3", "0x0", "1e300x1", "-4x3", "4x"],
    "--workers": ["auto", "1", "0", "-1"],
    "--shard": [
        "0/2",
        "1/2",
        "2/2",
        "-1/2",
        "1/0",
        "０/3",
        "1/٣",
        "1e300/2",
        "/",
        "0/99999999999999999999",
    ],
    "--scheduler": ["x", "local:0", "local:-1", "local:x", "tcp://", "local:٣"],
    "--limb": ["ee", "nope", "joint1"],
    "--frame": ["ee", "universe", "joint1", "nope"],
    "--joints": ["joint1", "joint2,joint1", "joint1,joint1", "nope", "joint1 joint2"],
    "--q": ["0 0", "0", "1e300 0", "nan 0", "0,0,0", "٣ ٣", "-1.57 0.3", "0 0 0 0 0 0"],
    "--xacro-arg": ["a:=b", ":=", "a", "a:=", ":=b", "a:=b:=c", "=", "a=b", "é:=\u0000"],
    "--format": ["yaml", "moveit", "YAML", "json", "moveit,yaml"],
    "--min-share": ["0", "1", "0.001", "0.5", "2", "1e-300"],
}
#: ``--package-path NAME=DIR`` values that need the world's files (see :func:`values`).
PACKAGE_PATHS = ["p", "=", "p=", "=/", "p=/nonexistent/dir", "p=p=q"]
#: What ``ROBOT -`` reads from standard input in :func:`test_robot_from_hostile_stdin`.
STDIN_LIMIT_MIB = 16
URDF_2R = """<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="joint2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="ee" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.8 0 0"/></joint>
</robot>
"""
STDIN: dict[str, bytes] = {
    "empty": b"",
    "blank": b"  \n\t\n",
    "binary": b"\x00\x01\xff\xfe" * 64,
    "latin-1": "<robot name='é'/>".encode("latin-1"),
    "huge": b"<robot>" + b" " * (STDIN_LIMIT_MIB * 1024 * 1024) + b"</robot>",
    "not xml": b"name: two\ntype: planar\nlinks: [1, 1]\n",
    "truncated": URDF_2R[:200].encode(),
    "no joints": b'<robot name="r"><link name="a"/></robot>',
    "mjcf garbage": b"<mujoco><worldbody><body><joint/></body></worldbody></mujoco>",
    "ros2 param": b"String value is: " + URDF_2R.encode(),
    "urdf": URDF_2R.encode(),
}
SIZE_OPTIONS = {
    "--samples", "--grid", "--classify-max", "--starts", "--dpi", "--seed", "--poses",
    "--neighbours",
}  # fmt: skip
#: String options for which the generic NUMBERS + STRINGS are the hostile values (a new
#: string option must be added to SPECIFIC or here: the guard test says which is missing).
GENERIC_ENOUGH = {"--from", "REST", "--band"}
PATH_OPTIONS = {
    "--q-file", "--out", "--plot", "--checkpoint", "--from-file", "--from", "FIRST", "SECOND",
}  # fmt: skip
COMMAND_ARGS = {"ROBOT", "PARTS", "NAME", "FIRST", "SECOND"}


def values(world, command: str, p: Any) -> list[str] | None:
    """The hostile values of one option (``None``: a flag, which takes none)."""
    name = option_name(p)
    if _is_option(p) and getattr(p, "is_flag", False):
        return None
    tmp, files = world["tmp"], world["files"]
    if name in PATH_OPTIONS or name in ("PARTS",):
        out = [*files.values(), "", str(tmp / "missing" / "deep" / "x.json"), str(tmp)]
        if name in ("--out", "--plot"):
            out += [str(tmp / "o.png"), str(tmp / "o.json"), str(tmp / "o.svg"), "/dev/full"]
        if name == "--checkpoint":
            out += [str(tmp / "ck"), files["good.csv"]]
        if name == "PARTS":
            out += world["parts"] + [world["parts"][0]]
        return out
    if name == "ROBOT":
        return [*world["robots"], "", "nope", "ur5", str(tmp), files["good.csv"], "-"]
    if name == "--package-path":
        return [*PACKAGE_PATHS, f"p={tmp}", f"p={files['good.csv']}", f"p={tmp / 'dir.csv'}"]
    if name == "NAME":
        return ["check", "poses", "sweep", "path", "servo", "x", "", "check/9", "singscan.info/1"]
    if name in SIZE_OPTIONS:
        return SIZES + SPECIFIC.get(name, [])
    return NUMBERS + STRINGS + SPECIFIC.get(name, [])


#: Ways of running a command that the fuzz treats as commands of their own.
VARIANTS = {"check --q-file": "check"}
#: Options that replace another of the base command line ("not both" otherwise).
MUTEX = {"--q-file": "--q", "--grid": "--samples", "--samples": "--grid", "--from-file": "--grid"}


def real(command: str) -> str:
    return VARIANTS.get(command, command)


def base_argv(world, command: str, robot: str, n: int) -> list[str]:
    """A quick command line that does real work (``argv[0]`` is the real command)."""
    tmp, files = world["tmp"], world["files"]
    q = ["--q", " ".join(["0.3"] * n)]
    traj = [files["good.csv"]] if n == 2 else _traj(tmp, n)
    return {
        "check": [robot, *q],
        "check --q-file": [robot, "--q-file", *traj],
        "sweep": [robot, "--samples", "64"],
        "plot": [robot, "--out", str(tmp / "p.png"), "--grid", "8"],
        "info": [robot],
        "robots": [],
        "path": [robot, *traj],
        "merge": list(world["parts"]),
        "schema": ["check"],
        "servo-thresholds": [robot, "--samples", "64", "--starts", "2"],
        "report": [robot, "--out", str(tmp / "r.html"), "--samples", "64"],
        "aspects": [robot, "--samples", "200", "--poses", "1", "--starts", "8"],
    }[command]


def _traj(tmp: Path, n: int) -> list[str]:
    path = tmp / f"traj{n}.csv"
    path.write_text("\n".join(",".join(["0.1"] * n) for _ in range(2)) + "\n")
    return [str(path)]


def with_option(argv: list[str], command: str, p: Any, value: str | None) -> list[str]:
    """``argv`` (the command first) with option ``p`` set to ``value`` (replacing the
    base's own, if any); a positional argument is replaced in place."""
    name = option_name(p)
    positional = _positionals(commands()[real(command)])
    if name in positional:
        k = 1 + positional.index(name)
        out = list(argv)
        if name == "PARTS":
            return [out[0], value or ""]
        if k < len(out):
            out[k] = value or ""
        else:
            out.append(value or "")
        return out
    out = list(argv)
    for gone in (name, MUTEX.get(name)):
        if gone in out:  # the base sets it: replace
            i = out.index(gone)
            del out[i : i + 2]
    return out + ([name] if value is None else [name, value])


def _positionals(cmd: Any) -> list[str]:
    return [p.name.upper() for p in cmd.params if p.param_type_name == "argument"]


def pairs() -> list[tuple[str, str]]:
    """Every (command, option) of the app, and of each variant (``check --q-file``)."""
    cmds = commands()
    out = [(c, option_name(p)) for c, cmd in sorted(cmds.items()) for p in options(cmd)]
    for variant, c in VARIANTS.items():
        out += [(variant, option_name(p)) for p in options(cmds[c]) if option_name(p) != "--q"]
    return out


# ---------------------------------------------------------------------------
# The tests
# ---------------------------------------------------------------------------
def test_every_option_is_fuzzed(world):
    """Coverage by construction: every command of the app has a working base command
    line, and every option a list of hostile values (or is a flag)."""
    cmds = commands()
    assert set(cmds) >= {
        "check", "sweep", "merge", "path", "info", "robots", "schema", "plot", "report",
        "servo-thresholds",
    }  # fmt: skip
    missing = []
    for command, cmd in cmds.items():
        assert base_argv(world, command, "planar_2r", 2) is not None
        for p in options(cmd):
            vals = values(world, command, p)
            assert vals is None or len(vals) >= 5, (command, option_name(p))
            name = option_name(p)
            special = (
                name in SPECIFIC
                or name in SIZE_OPTIONS | PATH_OPTIONS | COMMAND_ARGS | GENERIC_ENOUGH
                or name == "--package-path"
                or _numeric(p)
            )
            if vals is not None and not special:
                missing.append(f"{command} {name}")
    assert not missing, f"string options with only generic values (add to SPECIFIC): {missing}"
    assert len(pairs()) >= 100
    # The options of this round (issue 24) are among them, with their own values.
    for command in ("aspects", "check", "info", "sweep"):
        names = {option_name(p) for p in options(cmds[command])}
        assert {"--xacro-arg", "--package-path", "--with-torso"} <= names, command
    assert {"--samples", "--poses", "--starts", "--neighbours", "--min-share", "--seed"} <= {
        option_name(p) for p in options(cmds["aspects"])
    }
    assert "posture" in SPECIFIC["--kind"] and "moveit" in SPECIFIC["--format"]
    assert "-" in values(
        world, "check", next(p for p in options(cmds["check"]) if option_name(p) == "ROBOT")
    )


#: Values of each option per run of :func:`test_one_option_hostile`.
PER_OPTION = 2


@pytest.mark.parametrize("command,option", pairs(), ids=[f"{c}{o}" for c, o in pairs()])
def test_one_option_hostile(world, capfd, command, option):
    """One option at a time: ``PER_OPTION`` of its hostile values, spread over its list
    and over the three robots by the option's position (every value of a list is reached
    by some option, deterministically)."""
    cmd = commands()[real(command)]
    (p,) = [q for q in options(cmd) if option_name(q) == option]
    k = pairs().index((command, option))
    robots = sorted(world["robots"].items())
    vals = values(world, command, p)
    if vals is None:  # a flag: once on each robot
        chosen: list[str | None] = [None] * len(robots)
    else:
        chosen = [vals[(k * 7 + j * 5) % len(vals)] for j in range(PER_OPTION)]
        if _numeric(p):  # the extremes always, on top
            chosen += ["1e-300", "1e300"]
    for j, value in enumerate(chosen):
        robot, n = robots[(k + j) % len(robots)]
        argv = [real(command), *base_argv(world, command, robot, n)]
        assert_property(with_option(argv, command, p, value), capfd)


def _numeric(p: Any) -> bool:
    """A number-valued option (Typer's strict float/int parsers), not a string."""
    return _is_option(p) and str(p.type) not in ("STRING", "BOOL")


@pytest.mark.parametrize("command", sorted(commands()) + sorted(VARIANTS))
@settings(FUZZ, max_examples=5)
@given(data=st.data())
def test_option_combinations(world, capfd, command, data):
    """Two to four options of one command together, hostile values, random robot."""
    cmd = commands()[real(command)]
    robot, n = data.draw(st.sampled_from(sorted(world["robots"].items())))
    argv = [real(command), *base_argv(world, command, robot, n)]
    chosen = data.draw(st.lists(st.sampled_from(options(cmd)), min_size=1, max_size=4))
    for p in chosen:
        vals = values(world, command, p)
        argv = with_option(
            argv, command, p, None if vals is None else data.draw(st.sampled_from(vals))
        )
    if command in ("sweep", "report") and "--samples" not in argv and "--grid" not in argv:
        argv += ["--samples", "64"]
    assert_property(argv, capfd)


def _robot_commands() -> list[str]:
    """The commands whose first positional argument is a robot (path's FIRST is one when
    a trajectory follows)."""
    return sorted(c for c, cmd in commands().items() if _positionals(cmd)[:1] in (["ROBOT"],))


@pytest.mark.parametrize("kind", sorted(STDIN))
@pytest.mark.parametrize("command", [*_robot_commands(), "path"])
def test_robot_from_hostile_stdin(world, capfd, command, kind):
    """ROBOT ``-``: standard input empty, blank, binary, not UTF-8, over the 16 MiB limit,
    not XML, truncated XML, a model without joints, or a real two-joint URDF (bare and
    as ``ros2 param get`` prints it).  The property holds, and the real URDF works."""
    argv = [real(command), *base_argv(world, command, "-", 2)]
    if command == "path":
        argv = ["path", "-", world["files"]["good.csv"]]
    code = assert_property(argv, capfd, STDIN[kind])
    if kind in ("urdf", "ros2 param"):
        # servo-thresholds: a 6 x 2 Jacobian never loses rank, which is its exit 2.
        assert code in ((0, 1, 2) if command == "servo-thresholds" else (0, 1)), (argv, code)
    elif kind != "no joints":
        assert code == 2, (argv, kind, code)


def test_each_standard_input_is_read_anew(capfd):
    """One process, two runs with ROBOT ``-``: the second reads its own standard input
    (empty: exit 2), not the first run's robot kept from before."""
    assert assert_property(["info", "-"], capfd, STDIN["urdf"]) == 0
    assert assert_property(["info", "-"], capfd, STDIN["empty"]) == 2
    assert assert_property(["info", "-"], capfd, STDIN["ros2 param"]) == 0


def test_the_property_can_fail(capfd, monkeypatch):
    import sys

    def fake(argv):
        sys.stderr.write("internal error: ValueError: x\n")
        sys.exit(3)

    monkeypatch.setattr(sys.modules[__name__], "main", fake)
    with pytest.raises(AssertionError):
        assert_property(["check"], capfd)
