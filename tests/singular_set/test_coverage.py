"""Coverage that does not depend on the method (issue 23, item 4).

The default method is scrambled Sobol' for every joint count, so a small leg at
the catalogue's budget finds its hip-axis surface (the foot in the plane of the
abduction axis and the hip flexion axis), which a 13³ grid of the same budget
stepped over.  Every family carries its independent hits; a family found from
few samples says so.  Truth: plain
Pinocchio placements (the foot's distance to that plane) and SVD.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import run_cli

pytest.importorskip("example_robot_data")


def _sv(r, q):
    data = r.model.createData()
    rows = [("x", "y", "z", "wx", "wy", "wz").index(t) for t in r.task]
    scale = np.where(np.array(rows) < 3, r.length_scale, 1.0)[:, None]
    J = pin.computeFrameJacobian(
        r.model, data, r.to_pinocchio(q), r.frame_id, pin.LOCAL_WORLD_ALIGNED
    )[:, r.idx_v]
    return np.linalg.svd(J[rows] / scale, compute_uv=False)


def _foot_off_hip_plane(r, q):
    """Distance (m) from the foot to the plane through the HAA axis parallel to the
    HFE axis, from placements.  HFE and KFE are parallel (y): their velocities at
    the foot span the plane normal to y; HAA's, x × (p − p_HAA), falls in it, and
    the position Jacobian loses rank, when (p − p_HAA)·(y × x) = 0."""
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, r.to_pinocchio(q))
    haa, hfe = (data.oMi[r.model.getJointId(j)] for j in r.joints[:2])
    x = haa.rotation @ np.array([1.0, 0.0, 0.0])  # anymal's HAA: a revolute about x
    y = hfe.rotation @ np.array([0.0, 1.0, 0.0])  # HFE (and KFE): about y
    n = np.cross(y, x)
    n /= np.linalg.norm(n)
    return float(abs((data.oMf[r.frame_id].translation - haa.translation) @ n))


def test_default_finds_anymal_hip_axis_surface_at_catalogue_budget():
    from singscan.model.loading import load_robot

    r = load_robot("anymal", limb="LF_FOOT")
    kinds = [r.model.joints[r.model.getJointId(j)].shortname() for j in r.joints]
    assert kinds == ["JointModelRX", "JointModelRY", "JointModelRY"]
    res = run_cli(
        "sweep", "anymal", "--limb", "LF_FOOT", "--samples", "2048", "--json", "--quiet",
        timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["settings"]["method"] == "sobol"
    in_plane = []
    for f in data["families"]:
        q = np.array(f["example_q"])
        s = _sv(r, q)
        assert s[-1] / max(s[0], 1.0) < 1e-5, f["label"]  # singular, independently
        cov = f["coverage"]
        assert cov["hits"] == f["count"] >= 1
        assert cov["miss_chance"] == pytest.approx(math.exp(-cov["hits"]))
        assert cov["few"] == (cov["hits"] < 5) and bool(cov["words"]) == cov["few"]
        if _foot_off_hip_plane(r, q) < 1e-6:
            in_plane.append(f)
    # The hip-axis surface: a set in HFE and KFE alone (the plane turns with HAA).
    assert in_plane, [f["label"] for f in data["families"]]
    assert any(set(f["depends_on"]) == set(r.joints[1:]) for f in in_plane)


def test_few_hits_are_said_in_the_table(tmp_path):
    """A 2R swept with 128 samples finds its sets from a handful of samples (the
    band σ ratio < 0.01 is about 1 % of joint space): the text says so (θ2 = 0 and
    ±π by hand: det J = ℓ1ℓ2 sin θ2)."""
    from conftest import write_planar_spec

    spec = write_planar_spec(tmp_path, [1.0, 1.0])
    res = run_cli("sweep", spec, "--samples", "128", "--json", "--quiet")
    assert res.returncode == 0, res.stderr
    fams = json.loads(res.stdout)["families"]
    few = [f for f in fams if f["coverage"]["few"]]
    assert few, [f["coverage"] for f in fams]
    text = run_cli("sweep", spec, "--samples", "128")
    assert text.returncode == 0, text.stderr
    for f in few:
        assert f"found from {f['coverage']['hits']} sample" in text.stdout
        # Each such family is θ2 = 0 or ±π, checked by hand.
        theta2 = f["example_q"][1]
        assert abs(math.sin(theta2)) < 1e-6


def _planar_ratio(theta2: float, l1: float = 1.0, l2: float = 1.0, scale: float = 2.0) -> float:
    """σ_min/max(σ_max, 1) of the 2R's position Jacobian (by hand, lengths / scale)."""
    J = np.array(
        [
            [-l1 * math.sin(0.3) - l2 * math.sin(0.3 + theta2), -l2 * math.sin(0.3 + theta2)],
            [l1 * math.cos(0.3) + l2 * math.cos(0.3 + theta2), l2 * math.cos(0.3 + theta2)],
        ]
    )
    s = np.linalg.svd(J / scale, compute_uv=False)
    return float(s[-1] / max(s[0], 1.0))


def test_set_just_past_a_limit_is_found_on_the_limit(tmp_path):
    """θ2 = π (det J = ℓ1ℓ2 sin θ2 = 0) lies 2.5e-7 rad past θ2's upper limit: at the
    limit σ ratio ≈ 1e-7, singular by the rank test (tol 1e-6), so the set is found
    there, at the limit's value (it was dropped as outside the range)."""
    from conftest import write_planar_spec

    hi = 3.1415924
    assert math.pi - hi == pytest.approx(2.5e-7, rel=0.1)
    assert _planar_ratio(math.pi) < 1e-15 and _planar_ratio(hi) < 1e-6
    spec = write_planar_spec(
        tmp_path, [1.0, 1.0], limits=f"[[-3.14159265, 3.14159265], [-1.0, {hi!r}]]"
    )
    res = run_cli("sweep", spec, "--samples", "4096", "--json", "--quiet")
    assert res.returncode == 0, res.stderr
    fams = json.loads(res.stdout)["families"]
    values = sorted(x["value"] for f in fams for x in f["fixed"] if x["joint"] == "joint2")
    assert len(fams) == 2 and values == pytest.approx([0.0, hi], abs=1e-9)


def test_human_hip_set_just_past_its_limit(tmp_path):
    """human's left_hip_X stops at 1.570795, 1.33e-6 rad short of π/2, where hip Z and
    hip Y line up (σ ≈ 1e-17 on random draws, plain Pinocchio); at the limit σ ratio is
    below the rank tolerance on every draw, so the family is there, certified."""
    from singscan.model.loading import load_robot

    r = load_robot("human", limb="left_foot")
    j = r.joints.index("left_hip_X")
    hi = r.limits[j, 1]
    assert 1e-6 < math.pi / 2 - hi < 2e-6
    rng = np.random.default_rng(1)
    for _ in range(8):
        q = r.limits[:, 0] + (r.limits[:, 1] - r.limits[:, 0]) * rng.random(r.n)
        q[j] = math.pi / 2
        s = _sv(r, q)
        assert s[-1] / max(s[0], 1.0) < 1e-12
        q[j] = hi
        s = _sv(r, q)
        assert s[-1] / max(s[0], 1.0) < 1e-6
    res = run_cli(
        "sweep", "human", "--limb", "left_foot", "--samples", "2048", "--json", "--quiet",
        timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    hip = [
        f
        for f in json.loads(res.stdout)["families"]
        if [x["joint"] for x in f["fixed"]] == ["left_hip_X"]
    ]
    assert len(hip) == 1 and hip[0]["fixed"][0]["value"] == pytest.approx(hi, abs=1e-9)
    claim = hip[0]["certificate"]["claims"][0]
    assert claim["published"] and claim["held"] == claim["landed"] >= 8


@pytest.mark.parametrize("side", ["left", "right"])
def test_talos_arm_has_a_codimension_2_elbow_set(side):
    """TALOS's arm, from its placements: axes 2 and 3 meet at the shoulder point S,
    axes 5-7 at the wrist centre W, so |SW| depends on the elbow q4 alone; it is
    largest at q4* (inside the elbow's range).  Joint 1's axis misses S, so the set
    needs a second condition: bounded minimisation of the σ ratio (scipy L-BFGS-B
    on a plain Pinocchio SVD), away from the shoulder (q2 = 0) and wrist (q6 = 0)
    sets, reaches below 1e-8 at q4 = q4*, while at q4* with the others random σ
    stays well away from 0: an elbow set of codimension 2."""
    from scipy.optimize import minimize, minimize_scalar

    from singscan.model.loading import load_robot

    r = load_robot("talos", limb=f"gripper_{side}_base_link")
    m, data = r.model, r.model.createData()
    ids = [m.getJointId(j) for j in r.joints]

    def sw(q):
        pin.forwardKinematics(m, data, r.to_pinocchio(q))
        return float(np.linalg.norm(data.oMi[ids[4]].translation - data.oMi[ids[1]].translation))

    def ratio(q):
        s = _sv(r, q)
        return s[-1] / max(s[0], 1.0)

    best = minimize_scalar(
        lambda t: -sw(np.r_[0, 0, 0, t, 0, 0, 0]), bounds=(-1, 1), method="bounded"
    )
    q4 = best.x
    assert r.limits[3, 0] < q4 < r.limits[3, 1]
    rng = np.random.default_rng(0)
    # |SW| is q4's alone: the same at random other joints.
    for _ in range(3):
        q = r.limits[:, 0] + (r.limits[:, 1] - r.limits[:, 0]) * rng.random(r.n)
        q[3] = q4
        assert sw(q) == pytest.approx(-best.fun, rel=1e-9)
    lo, hi = r.limits[:, 0].copy(), r.limits[:, 1].copy()
    lo[3], hi[3] = -0.6, min(hi[3], 0.6)
    if side == "left":
        lo[1], lo[5] = 0.3, 0.4
    else:
        hi[1], lo[5] = -0.3, 0.4
    found = []
    for _ in range(12):
        x0 = lo + (hi - lo) * rng.random(r.n)
        o = minimize(ratio, x0, method="L-BFGS-B", bounds=list(zip(lo, hi)))
        if o.fun < 1e-8:
            found.append(o.x)
    assert found
    assert any(abs(x[3] - q4) < 1e-3 for x in found)
    held = []
    for _ in range(32):
        q = r.limits[:, 0] + (r.limits[:, 1] - r.limits[:, 0]) * rng.random(r.n)
        q[3] = q4
        held.append(ratio(q))
    assert np.median(held) > 1e-4  # q4 = q4* alone is not singular: a second condition


@pytest.mark.parametrize("side", ["left", "right"])
def test_talos_elbow_appears_at_the_catalogue_budget(side):
    """The elbow set above, q4 = q4* (where |SW| is largest, found here by a scalar
    search on plain forward kinematics) and a second condition, is met by the
    catalogue's sweep (2048 Sobol samples, seed 0, the arm from its branch point):
    the boundary members of one family lie at q4*, each singular by a plain SVD.
    (Before the second-order refinement step, 2048 samples found no family.)"""
    from scipy.optimize import minimize_scalar

    from singscan.engines.driver import run_sweep
    from singscan.model.loading import load_robot
    from singscan.sampling.plan import make_plan

    r = load_robot("talos", limb=f"gripper_{side}_base_link")
    m, data = r.model, r.model.createData()
    ids = [m.getJointId(j) for j in r.joints]

    def sw(t):
        pin.forwardKinematics(m, data, r.to_pinocchio(np.r_[0, 0, 0, t, 0, 0, 0]))
        return -float(np.linalg.norm(data.oMi[ids[4]].translation - data.oMi[ids[1]].translation))

    q4 = minimize_scalar(sw, bounds=(-1, 1), method="bounded", options={"xatol": 1e-10}).x
    res = run_sweep(r, make_plan(r.limits, "sobol", 2048, None, 0))
    elbow = [
        m_
        for f in res.families
        for m_, kind in zip(f.members, f.classes)
        if kind == "boundary" and abs(m_.q[3] - q4) < 1e-3
    ]
    assert elbow
    for m_ in elbow:
        s = _sv(r, m_.q)
        assert s[-1] / max(s[0], 1.0) < 1e-6
