"""The catalogue (docs/catalogue.md) is reproducible: a sample of its sections,
re-run with the rerun line each section gives, shows the same families, and each
fixed-value family there is singular where it says (plain Pinocchio + SVD)."""

from __future__ import annotations

import re
import shlex

import numpy as np
import pinocchio as pin
import pytest

from conftest import REPO, run_cli

PAGE = REPO / "docs" / "catalogue.md"
#: A sample of small, quick rows: a 2-DOF tip, a 3-DOF finger, a leg, a 6R arm, a
#: 7R arm (codimension-2 sets) and a humanoid's arm swept from its branch point.
SAMPLE = [
    ("asr_twodof", "Tip"),
    ("finger_edu", "finger_tip_link"),
    ("solo12", "FL_FOOT"),
    ("ur10", "tool0"),
    ("xarm7", "link_eef"),
    ("icub", "l_gripper"),
]


def _section(robot: str, limb: str) -> tuple[str, list[tuple[str, str]]]:
    text = PAGE.read_text()
    head = f"### {robot} · {limb}\n"
    if head not in text:
        pytest.skip(f"{robot} · {limb} not in the catalogue")
    body = text.split(head, 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]
    rerun = re.search(r"- rerun: `([^`]+)`", body)
    assert rerun, body[:400]
    rows = []
    for line in body.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[0] not in ("family", "---"):
            rows.append((cells[0], cells[1]))
    return rerun.group(1), rows


@pytest.mark.parametrize("robot, limb", SAMPLE)
def test_catalogue_rows_reproduce(robot, limb):
    import json

    rerun, rows = _section(robot, limb)
    args = shlex.split(rerun)
    assert args[:2] == ["singscan", "sweep"]
    res = run_cli(*args[1:], "--json", "--quiet", timeout=300)
    assert res.returncode == 0, res.stderr
    fams = json.loads(res.stdout)["families"]
    got = sorted((f["label"], f["classification"]) for f in fams)
    want = sorted((label.replace("\\|", "|"), kind.split(" (")[0]) for label, kind in rows)
    assert [g[0] for g in got] == [w[0] for w in want]
    assert [g[1] for g in got] == [w[1] for w in want]
    # Each fixed-value family that is a whole slice is singular on random draws.
    from singscan.model.loading import load_robot

    r = load_robot(robot, limb=limb)
    rng = np.random.default_rng(0)
    data = r.model.createData()
    rows_ = [("x", "y", "z", "wx", "wy", "wz").index(t) for t in r.task]
    scale = np.where(np.array(rows_) < 3, r.length_scale, 1.0)[:, None]

    def sv(q):
        J = pin.computeFrameJacobian(
            r.model, data, r.to_pinocchio(q), r.frame_id, pin.LOCAL_WORLD_ALIGNED
        )[:, r.idx_v]
        return np.linalg.svd(J[rows_] / scale, compute_uv=False)

    def draw():
        return r.limits[:, 0] + (r.limits[:, 1] - r.limits[:, 0]) * rng.random(r.n)

    # The generic rank, independently: the largest numerical rank at random draws.
    rank = max(int(np.sum(s > 1e-6 * max(s[0], 1.0))) for s in (sv(draw()) for _ in range(8)))
    for f in fams:
        c = f.get("certificate")
        if not f["fixed"] or c is None or len(f["fixed"]) != c["codimension"]:
            continue
        for _ in range(6):
            q = draw()
            for x in f["fixed"]:
                q[x["index"]] = x["value"]
            s = sv(q)
            assert s[rank - 1] / max(s[0], 1.0) < 1e-5, f["label"]


def test_every_family_row_has_a_dimension_and_a_certificate_cell():
    """Every family row of the page gives its dimension and codimension (n − c, c)
    and a certificate cell; the codimension is at least 1 and at most the joints."""
    text = PAGE.read_text()
    rows = 0
    for section in text.split("\n### ")[1:]:
        n = int(re.search(r"- joints \((\d+)\)", section).group(1))
        for line in section.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) != 6 or cells[0] in ("family",) or cells[0].startswith("---"):
                continue
            m = re.fullmatch(r"(\d+) \((\d+)\)", cells[2])
            assert m, line
            dim, codim = int(m.group(1)), int(m.group(2))
            assert dim + codim == n and 1 <= codim <= n, line
            assert cells[3], line
            rows += 1
    assert rows > 100


def test_ur3_row_says_it_is_the_ur5_model_and_the_real_ur3s_do_not():
    """example-robot-data 5.0.0's ``ur3`` loads the UR5's URDF: its upper arm is the
    UR5's 0.425 m and its forearm 0.39225 m (the UR3's are 0.24365 m and 0.21325 m),
    read from the model's own joint placements; ``ur3_gripper`` and ``ur3_limited``
    load UR3 files, and their rows must not call themselves the UR5."""
    erd = pytest.importorskip("example_robot_data")
    text = PAGE.read_text()
    for name, (upper, fore) in {
        "ur3": (0.425, 0.39225),
        "ur3_gripper": (0.24365, 0.21325),
        "ur3_limited": (0.24365, 0.21325),
    }.items():
        model = erd.load(name).model
        elbow, wrist = (model.getJointId(j) for j in ("elbow_joint", "wrist_1_joint"))
        assert abs(model.jointPlacements[elbow].translation).max() == pytest.approx(upper)
        assert abs(model.jointPlacements[wrist].translation).max() == pytest.approx(fore)
        body = text.split(f"\n### {name} · tool0\n", 1)[1].split("\n### ", 1)[0]
        assert ("to the UR5 model" in body) == (name == "ur3"), name


def test_ur5_row_counts_eight_aspects():
    """The UR5's det J factors into shoulder, elbow (sin q3) and wrist (sin q5)
    terms (tests/singular_set/test_grouping.py derives it), each changing sign across its
    set within the limits: 2³ = 8 aspects, the count the row must give as certain."""
    text = PAGE.read_text()
    body = text.split("\n### ur5 · tool0\n", 1)[1].split("\n### ", 1)[0]
    assert re.search(r"- aspects: 8 \(certain\)", body), body[:600]
