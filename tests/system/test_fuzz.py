"""Fuzzing the CLI entry point with generated and mutated inputs (hypothesis).

Specs (YAML), URDF and MJCF snippets, trajectory files and option strings,
each through ``singscan.cli.main`` in-process.  The property, for every input:
the exit code is one of 0, 1, 2, 130; no traceback; at most a few lines on
stderr; and any ``--json`` output is strict JSON valid against its shipped
schema (checked by the wrapper tests/conftest.py puts around ``main``).  The
budget is fixed: derandomised, a set number of examples per strategy.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from singscan.cli import main

FUZZ = settings(
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
CODES = {0, 1, 2, 130}
MAX_STDERR_LINES = 3


def run(argv, capfd) -> tuple[int, str, str]:
    capfd.readouterr()
    try:
        main([str(a) for a in argv])
        code = 0
    except SystemExit as exc:
        code = 0 if exc.code is None else exc.code
    out, err = capfd.readouterr()
    return code, out, err


def assert_property(argv, capfd) -> int:
    code, out, err = run(argv, capfd)
    assert code in CODES, (argv, code, err)
    assert "Traceback" not in err, (argv, err)
    assert len(err.strip().splitlines()) <= MAX_STDERR_LINES, (argv, err)
    if code == 2:
        assert err.startswith("error: "), (argv, err)
    return code


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(10**6), 10**6),
    st.sampled_from([0, 1, -1, 0.5, 1e-300, 1e300, "nan", "inf", "1e400", "", "x", None, True]),
)
small = st.floats(-4, 4, allow_nan=False)


def yaml_value(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v).replace("inf", ".inf").replace("nan", ".nan")
    return repr(v) if isinstance(v, str) else str(v)


@st.composite
def specs(draw) -> str:
    kind = draw(st.sampled_from(["planar", "dh", "urdf", "bogus", None]))
    lines = [] if kind is None else [f"type: {kind}"]
    if draw(st.booleans()):
        lines.append(f"name: {draw(st.sampled_from(['r', '', '[1]', '{}', 'ünï']))}")
    if kind in ("planar", "bogus") or draw(st.booleans()):
        links = draw(st.lists(numbers, min_size=0, max_size=4))
        lines.append("links: [" + ", ".join(yaml_value(v) for v in links) + "]")
    if kind == "dh" or draw(st.booleans()):
        rows = draw(
            st.lists(
                st.dictionaries(
                    st.sampled_from(["a", "alpha", "d", "theta", "type", "zz"]),
                    numbers,
                    max_size=5,
                ),
                max_size=3,
            )
        )
        lines.append("dh:")
        for row in rows:
            body = ", ".join(f"{k}: {yaml_value(v)}" for k, v in row.items())
            lines.append(f"  - {{{body}}}")
    if draw(st.booleans()):
        lo, hi = draw(numbers), draw(numbers)
        lines.append(f"limits: [[{yaml_value(lo)}, {yaml_value(hi)}]]")
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from(["length_scale: 0", "task: [x, q]", "frame: 3", ": :"])))
    text = "\n".join(lines) + "\n"
    if draw(st.booleans()):  # a mutation: one character replaced, inserted or dropped
        k = draw(st.integers(0, max(len(text) - 1, 0)))
        c = draw(st.sampled_from(["", ":", "-", "[", "\t", "\x00", "#", "'", "9"]))
        text = text[:k] + c + text[k + 1 :]
    return text


@settings(FUZZ, max_examples=40)
@given(text=specs(), command=st.sampled_from(["info", "check"]))
@example(text="type: planar\nlinks: [1.0, 1.0]\n", command="check")
def test_specs(tmp_path, capfd, text, command):
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    argv = [command, spec, "--json"] + (["--q", "0.3", "0.4"] if command == "check" else [])
    assert_property(argv, capfd)


@st.composite
def urdfs(draw) -> str:
    n = draw(st.integers(0, 3))
    links = "".join(f'<link name="l{k}"/>' for k in range(n + 1))
    joints = []
    for k in range(n):
        kind = draw(st.sampled_from(["revolute", "prismatic", "continuous", "fixed", "weird"]))
        axis = " ".join(yaml_value(draw(st.sampled_from([0, 1, -1, 0.5, "nan"]))) for _ in "xyz")
        lo, hi = draw(numbers), draw(numbers)
        parent = draw(st.sampled_from([k, k, 0, n + 1]))
        joints.append(
            f'<joint name="j{k}" type="{kind}"><parent link="l{parent}"/>'
            f'<child link="l{k + 1}"/><origin xyz="{yaml_value(draw(small))} 0 0"/>'
            f'<axis xyz="{axis}"/><limit lower="{yaml_value(lo)}" upper="{yaml_value(hi)}" '
            'effort="1" velocity="1"/></joint>'
        )
    body = links + "".join(joints)
    text = f'<?xml version="1.0"?>\n<robot name="r">{body}</robot>\n'
    if draw(st.booleans()):
        k = draw(st.integers(0, len(text) - 1))
        text = text[:k] + draw(st.sampled_from(["", "<", ">", '"', "&"])) + text[k + 1 :]
    return text


@settings(FUZZ, max_examples=25)
@given(text=urdfs())
def test_urdf_snippets(tmp_path, capfd, text):
    path = tmp_path / "r.urdf"
    path.write_text(text)
    assert_property(["info", path, "--json"], capfd)


@st.composite
def mjcfs(draw) -> str:
    bodies = []
    for k in range(draw(st.integers(1, 2))):
        kind = draw(st.sampled_from(["hinge", "slide", "ball", "free", "spin"]))
        rng = f'range="{yaml_value(draw(numbers))} {yaml_value(draw(numbers))}"'
        bodies.append(
            f'<body name="b{k}" pos="{yaml_value(draw(small))} 0 0"><joint name="j{k}" '
            f'type="{kind}" axis="0 0 1" {rng if draw(st.booleans()) else ""}/>'
            '<geom type="sphere" size="0.1"/>'
        )
    body = "".join(bodies) + "</body>" * len(bodies)
    angle = draw(st.sampled_from(["", '<compiler angle="degree"/>', '<compiler angle="radian"/>']))
    return f'<mujoco model="m">{angle}<worldbody>{body}</worldbody></mujoco>\n'


@settings(FUZZ, max_examples=15)
@given(text=mjcfs())
def test_mjcf_snippets(tmp_path, capfd, text):
    path = tmp_path / "m.xml"
    path.write_text(text)
    assert_property(["info", path, "--json"], capfd)


cells = st.one_of(
    small.map(lambda v: f"{v:.6g}"),
    st.sampled_from(["", "nan", "inf", "x", "time", "joint1", "joint2", "1e999", "0x10", " "]),
)


@settings(FUZZ, max_examples=30)
@given(
    rows=st.lists(st.lists(cells, min_size=0, max_size=4), min_size=0, max_size=6),
    suffix=st.sampled_from([".csv", ".json", ".yaml", ".txt"]),
    extra=st.sampled_from([[], ["--deg"], ["--step", "0.5"], ["--margin", "0.1"]]),
)
def test_trajectory_files(tmp_path, capfd, rows, suffix, extra):
    path = tmp_path / f"t{suffix}"
    if suffix == ".csv" or suffix == ".txt":
        path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    else:
        path.write_text("[" + ", ".join("[" + ", ".join(r) + "]" for r in rows) + "]\n")
    assert_property(["path", path, "--json", *extra], capfd)


FLAGS = {
    "check": [
        "--q",
        "--deg",
        "--task",
        "--frame",
        "--tol",
        "--kappa",
        "--euler",
        "--gimbal-tol",
        "--length-scale",
        "--fail-on",
        "--json",
    ],
    "info": ["--task", "--frame", "--joints", "--length-scale", "--tol", "--json"],
    "sweep": [
        "--grid",
        "--method",
        "--seed",
        "--band",
        "--tol",
        "--kappa",
        "--joints",
        "--json",
        "--fail-on",
        "--euler",
    ],
    "schema": [],
    "robots": ["--json"],
}
VALUES = st.sampled_from(
    [
        "0",
        "0.3",
        "-1.57",
        "1e-9",
        "5",
        "2",
        "x",
        "",
        "nan",
        "-inf",
        "1e308",
        "xyz",
        "wz",
        "x,y",
        "ZYX",
        "singular",
        "grid",
        "sobol",
        "joint1",
        "ee",
        "1_0",
        "0.3,,1",
        "--json",
    ]
)


@settings(FUZZ, max_examples=40)
@given(data=st.data(), command=st.sampled_from(sorted(FLAGS)))
def test_option_strings(capfd, data, command):
    argv = [command]
    for _ in range(data.draw(st.integers(0, 4))):
        flags = FLAGS[command] or ["--help"]
        flag = data.draw(st.sampled_from(flags))
        argv.append(flag)
        if flag not in ("--json", "--deg", "--help"):
            argv += data.draw(st.lists(VALUES, min_size=0, max_size=3))
    if command == "sweep" and "--grid" not in argv:
        argv += ["--grid", "5"]  # keeps every generated sweep small
    if command == "schema":
        argv += data.draw(
            st.lists(st.sampled_from(["path", "check/9", "x", "singscan.info/1"]), max_size=1)
        )
    assert_property(argv, capfd)


@pytest.mark.parametrize(
    "stderr, code",
    [("Traceback (most recent call last):\n", 1), ("error: x\n", 3), ("a\nb\nc\nd\n", 2)],
)
def test_the_property_can_fail(capfd, monkeypatch, stderr, code):
    import sys

    def fake(argv):
        sys.stderr.write(stderr)
        sys.exit(code)

    monkeypatch.setattr(sys.modules[__name__], "main", fake)
    with pytest.raises(AssertionError):
        assert_property(["check"], capfd)
