"""The hostile inputs of the "never silently wrong, never lost" review, one row each.

Each row is a command line plus the files it needs; the expectation is an
exit code and, for refusals (exit 2), one ``error:`` line on stderr holding a
fragment (and, where the defect was a misleading message, a fragment it must
not hold).  No row may print a traceback.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass, field

import pytest

from singscan.cli import main

LOADERS = "fixed on branch h-loaders"
CLISIG = "fixed on branch h-clisig"

URDF_HEAD = '<?xml version="1.0"?>\n<robot name="r">\n'


def urdf(joints: str, links: str = '<link name="base"/><link name="l1"/><link name="l2"/>') -> str:
    return URDF_HEAD + links + joints + "\n</robot>\n"


REV = (
    '<joint name="{name}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
    '<origin xyz="{x} 0 0"/><axis xyz="{axis}"/>'
    '<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>{extra}</joint>'
)


def rev(name, p, c, x=0.0, axis="0 0 1", lo=-3, hi=3, extra=""):
    return REV.format(name=name, p=p, c=c, x=x, axis=axis, lo=lo, hi=hi, extra=extra)


MJCF_HINGE = """<mujoco model="m"><worldbody><body name="b1"><joint name="j1" type="hinge"
 axis="0 0 1" range="-90 90"/><geom type="sphere" size="0.1"/><site name="tip" pos="1 0 0"/>
</body></worldbody></mujoco>
"""
MJCF_SLIDE = """<mujoco model="m"><compiler angle="degree"/><worldbody><body name="b1">
<joint name="j1" type="hinge" axis="0 0 1" range="-90 90"/><geom type="sphere" size="0.1"/>
<body name="b2" pos="1 0 0"><joint name="j2" type="slide" axis="1 0 0" range="-0.5 0.5"/>
<geom type="sphere" size="0.1"/><site name="tip" pos="0.5 0 0"/></body></body></worldbody>
</mujoco>
"""
MJCF_INCLUDE = """<mujoco model="m"><include file="missing_part.xml"/><worldbody>
<body name="b1"><joint name="j1" type="hinge" axis="0 0 1"/><geom type="sphere" size="0.1"/>
</body></worldbody></mujoco>
"""


@dataclass
class Row:
    id: str
    args: list[str]
    code: int
    fragment: str = ""  # in the one stderr line (exit 2) or in stdout (exit 0/1)
    absent: str = ""  # must not appear in stderr
    files: dict[str, str | bytes] = field(default_factory=dict)
    xfail: str = ""  # "issue 10 item N: fixed on branch …"
    stdout_to: str = ""  # a path stdout is redirected to (a subprocess run)


def item(n: int, branch: str) -> str:
    return f"issue 10 item {n}: {branch}"


ONE_PLANAR = {"one.yaml": "type: planar\nlinks: [1.0]\n"}
ONE_DH = {"one.yaml": "type: dh\ndh:\n  - {a: 1.0, alpha: 0.0, d: 0.0, theta: 0.0}\n"}
ONE_URDF = {"one.urdf": urdf(rev("j1", "base", "l1"), '<link name="base"/><link name="l1"/>')}
TWO_R = ["--q", "0.3", "0.4"]

ROWS = [
    # 1. single-joint robots in every command
    Row(
        "1R-planar-info",
        ["info", "one.yaml", "--json"],
        0,
        files=ONE_PLANAR,
    ),
    Row(
        "1R-planar-check",
        ["check", "one.yaml", "--q", "0.3", "--json"],
        0,
        files=ONE_PLANAR,
    ),
    Row(
        "1R-planar-sweep",
        ["sweep", "one.yaml", "--grid", "5", "--json"],
        0,
        files=ONE_PLANAR,
    ),
    Row(
        "1R-dh-check",
        ["check", "one.yaml", "--q", "0.3", "--json"],
        0,
        files=ONE_DH,
    ),
    Row("1R-urdf-info", ["info", "one.urdf", "--json"], 0, files=ONE_URDF),
    Row(
        "1R-mjcf-info",
        ["info", "one.xml", "--json"],
        0,
        files={"one.xml": MJCF_HINGE},
    ),
    Row(
        "task-wz",
        ["check", "--task", "wz", "--q", "0.3", "0.4", "--json"],
        0,
    ),
    # 2. output paths checked before the work starts
    Row(
        "out-is-a-directory",
        ["sweep", "--grid", "5", "--json", "--out", "existing.npz"],
        2,
        "is a directory",
        files={"existing.npz/keep": ""},
    ),
    Row(
        "out-in-proc", ["sweep", "--grid", "5", "--json", "--out", "/proc/x.npz"], 2, "/proc/x.npz"
    ),
    Row(
        "plot-in-missing-dir",
        ["sweep", "--grid", "5", "--json", "--plot", "nodir/m.png"],
        2,
        "nodir",
    ),
    # 5. unreadable input, unwritable output
    Row(
        "non-utf8-spec",
        ["check", "b.yaml", "--q", "0", "0"],
        2,
        "UTF-8",
        files={"b.yaml": b"\xff\xfe\x00\x01binary"},
    ),
    Row(
        "stdout-full",
        ["check", "--q", "0", "0", "--json"],
        2,
        "",
        stdout_to="/dev/full",
    ),
    # 7. MJCF slide ranges are lengths, not degrees
    Row(
        "mjcf-slide-range",
        ["info", "slide.xml", "--json"],
        0,
        "-0.5,",
        files={"slide.xml": MJCF_SLIDE},
    ),
    # 8. URDF/MJCF mistakes are errors
    Row(
        "urdf-inverted-limits",
        ["info", "r.urdf"],
        2,
        "limit",
        files={"r.urdf": urdf(rev("j1", "base", "l1", lo=1, hi=-1) + rev("j2", "l1", "l2", 1))},
    ),
    Row(
        "urdf-zero-axis",
        ["info", "r.urdf"],
        2,
        "axis",
        files={"r.urdf": urdf(rev("j1", "base", "l1", axis="0 0 0") + rev("j2", "l1", "l2", 1))},
    ),
    Row(
        "mjcf-missing-include",
        ["info", "inc.xml"],
        2,
        "missing_part.xml",
        files={"inc.xml": MJCF_INCLUDE},
    ),
    # 9. length scales that change the generic rank
    Row(
        "length-scale-1e7",
        ["info", "ur5", "--length-scale", "1e7"],
        2,
        "too far from the arm",
    ),
    Row(
        "length-scale-1e-300",
        [
            "check",
            "ur5",
            "--q",
            "0",
            "-1",
            "1",
            "0",
            "1",
            "0",
            "--length-scale",
            "1e-300",
            "--json",
        ],
        2,
        "too far from the arm",
    ),
    # 12. urdfdom diagnostics captured: one line
    Row(
        "urdf-two-roots",
        ["info", "r.urdf"],
        2,
        "",
        files={
            "r.urdf": urdf(
                rev("j1", "base", "l1"), '<link name="base"/><link name="l1"/><link name="orphan"/>'
            )
        },
    ),
    Row(
        "urdf-not-a-robot",
        ["info", "r.urdf"],
        2,
        "",
        files={"r.urdf": "<html><body/></html>\n"},
    ),
    # 13. unknown schema versions
    Row(
        "schema-unknown-version",
        ["schema", "singscan.check/2"],
        2,
        "check/2",
    ),
    # 14. misleading messages
    Row(
        "xml-not-mujoco",
        ["info", "page.xml"],
        2,
        "",
        "mjcf-graph.cpp",
        files={"page.xml": "<html><body/></html>\n"},
    ),
    Row(
        "symlink-loop",
        ["info", "loop.yaml"],
        2,
        "",
        "not found",
        files={"loop.yaml": "@loop.yaml"},
    ),
    # 15. lenient parsing
    Row(
        "repeated-q",
        ["check", "--q", "0.1", "0.2", "--q", "0.3", "0.4"],
        2,
        "--q",
    ),
    Row("q-empty-item", ["check", "--q=0.3,,1"], 2, "--q"),
    Row("q-underscore", ["check", "--q", "1_0", "0"], 2, "--q"),
    Row("q-arabic-indic", ["check", "--q", "\u0661", "0"], 2, "--q"),
    Row(
        "joints-empty",
        ["sweep", "--joints", "", "--grid", "5"],
        2,
        "--joints",
    ),
    Row(
        "samples-and-grid",
        ["sweep", "--samples", "100", "--grid", "5"],
        2,
        "--grid",
    ),
    Row(
        "gimbal-tol-5",
        ["check", "--q", "0", "0", "--gimbal-tol", "5"],
        2,
        "--gimbal-tol",
    ),
    # Inputs that were already handled well stay so.
    Row("bad-q-count", ["check", "--q", "0.1"], 2, "1 q value"),
    Row("missing-spec", ["info", "nope.yaml"], 2, "nope.yaml"),
    Row("empty-trajectory", ["path", "t.csv"], 2, "no waypoints", files={"t.csv": "\n"}),
    Row("nan-trajectory", ["path", "t.csv"], 2, "finite", files={"t.csv": "0,0\nnan,0\n"}),
    Row(
        "step-too-small",
        ["path", "t.csv", "--step", "1e-12"],
        2,
        "--step",
        files={"t.csv": "0,0\n1,1\n"},
    ),
    Row("2R-check-ok", ["check", *TWO_R, "--json"], 0, '"schema": "singscan.check/1"'),
]


def write_files(tmp_path, files) -> None:
    for name, text in files.items():
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, str) and text.startswith("@"):
            p.symlink_to(tmp_path / text[1:])  # a link to itself: a loop
        elif isinstance(text, bytes):
            p.write_bytes(text)
        else:
            p.write_text(text)


def run_row(row: Row, tmp_path, capfd, monkeypatch) -> tuple[int, str, str]:
    write_files(tmp_path, row.files)
    monkeypatch.chdir(tmp_path)
    if row.stdout_to:
        with open(row.stdout_to, "w") as out:
            proc = subprocess.run(
                [sys.executable, "-m", "singscan.cli", *row.args],
                stdout=out,
                stderr=subprocess.PIPE,
                text=True,
                timeout=120,
                env=dict(os.environ, NO_COLOR="1"),
            )
        return proc.returncode, "", proc.stderr
    with pytest.raises(SystemExit) as exc:
        main(row.args)
    out, err = capfd.readouterr()
    code = exc.value.code
    return (0 if code is None else code), out, err


@pytest.mark.parametrize(
    "row",
    [
        pytest.param(r, id=r.id, marks=[pytest.mark.xfail(strict=True, reason=r.xfail)])
        if r.xfail
        else pytest.param(r, id=r.id)
        for r in ROWS
    ],
)
def test_hostile_input(row, tmp_path, capfd, monkeypatch):
    code, out, err = run_row(row, tmp_path, capfd, monkeypatch)
    assert "Traceback" not in err
    assert code == row.code, err
    if row.code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), err
        assert row.fragment in lines[0]
    elif row.fragment:
        assert row.fragment in out
    if row.absent:
        assert row.absent not in err
