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
#: A sample of small, quick rows: a 2-DOF tip, a 3-DOF finger, a leg, a 6R arm.
SAMPLE = [
    ("asr_twodof", "Tip"),
    ("finger_edu", "finger_tip_link"),
    ("solo12", "FL_FOOT"),
    ("ur10", "tool0"),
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
