"""Structural verdicts that do not hang on last bits, and "not found" told from
"absent" (singscan.singular_set.structure, issue 23 item 5).

Independent truth: det J = ℓ1 ℓ2 sin θ2 for the planar 2R (any ℓ1, ℓ2), and, for
the offset RR arm below, the tip is on joint 1's axis (the only way its 3-D
position Jacobian loses rank) only when the second joint's circle meets that
axis, which needs the DH offset d2 = 0 exactly.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from conftest import write_dh_spec
from singscan.classify.analysis import Settings, generic_rank
from singscan.engines.driver import run_sweep
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan
from singscan.singular_set.structure import ABSENT_FACTOR, family_structure, perturbed


def _planar(tmp_path, l1, l2, name):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        f"name: {name}\ntype: planar\nlinks: [{l1!r}, {l2!r}]\n"
        f"limits: [[{-math.pi!r}, {math.pi!r}], [{-math.pi!r}, {math.pi!r}]]\n"
    )
    return load_robot(path)


def _verdicts(robot):
    res = run_sweep(robot, make_plan(robot.limits, None, None, None, 0))
    st = family_structure(robot, res.families, generic_rank(robot), Settings())
    out = {}
    for f, s in zip(res.families, st):
        name = "stretched" if abs(f.fixed[0].value) < 1e-6 else "folded"
        out[name] = (f.classification, s.set_kind, s.class_kind)
    return out


EXPECTED = {
    "stretched": ("boundary", "structural", "structural"),
    "folded": ("interior", "structural", "accidental"),
}


@pytest.mark.parametrize("ulps", [(0, 0), (1, 0), (0, 1), (3, -2), (-4, 4)])
def test_2r_verdicts_survive_a_few_ulps(tmp_path, ulps):
    """Link lengths moved by a few ulps: the same verdicts (set θ2 = ±π structural,
    its class accidental; θ2 = 0 structural/structural)."""
    l1, l2 = 1.0, 1.0
    for _ in range(abs(ulps[0])):
        l1 = np.nextafter(l1, 2.0 if ulps[0] > 0 else 0.0)
    for _ in range(abs(ulps[1])):
        l2 = np.nextafter(l2, 2.0 if ulps[1] > 0 else 0.0)
    assert _verdicts(_planar(tmp_path, float(l1), float(l2), "ulp")) == EXPECTED


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_2r_verdicts_on_both_backends(backend):
    """The same verdicts with the numpy and the numba evaluation (a fresh process
    each, SINGSCAN_BACKEND chosen before import)."""
    if backend == "numba":
        pytest.importorskip("numba")
    code = (
        "import json, pathlib, singscan\n"
        "from singscan.model.loading import load_robot\n"
        "from singscan.classify.analysis import Settings, generic_rank\n"
        "from singscan.sampling.plan import make_plan\n"
        "from singscan.engines.driver import run_sweep\n"
        "from singscan.singular_set.structure import family_structure\n"
        "r = load_robot(pathlib.Path(singscan.__file__).parent / 'robots/planar_2r.yaml')\n"
        "res = run_sweep(r, make_plan(r.limits, None, None, None, 0))\n"
        "st = family_structure(r, res.families, generic_rank(r), Settings())\n"
        "print(json.dumps({('stretched' if abs(f.fixed[0].value) < 1e-6 else 'folded'):"
        " [f.classification, s.set_kind, s.class_kind] for f, s in zip(res.families, st)}))\n"
    )
    env = dict(os.environ, SINGSCAN_BACKEND=backend, SINGSCAN_CACHE="off")
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    import json

    got = {k: tuple(v) for k, v in json.loads(out.stdout.strip().splitlines()[-1]).items()}
    assert got == EXPECTED


def _offset_rr(spec_dir):
    """Joint 1 about z; joint 2 about an axis perpendicular to it, its centre 0.5
    from joint 1's axis along the common normal (a1 = 0.5, α1 = 90°, d2 = 0); the
    tip 1.0 from joint 2's centre (a2 = 1).  The tip's circle lies in a plane
    through joint 1's axis and crosses it where 0.5 + cos θ2 = 0: θ2 = ±2π/3."""
    path = write_dh_spec(spec_dir, [(0.5, math.pi / 2, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)], "rr")
    path.write_text(path.read_text() + "task: position\n")
    return load_robot(path)


def _sigma_ratio(robot, q):
    data = robot.model.createData()
    J = pin.computeFrameJacobian(
        robot.model, data, robot.to_pinocchio(q), robot.frame_id, pin.LOCAL_WORLD_ALIGNED
    )[:3]
    s = np.linalg.svd(J, compute_uv=False)
    return s[-1] / max(s[0], 1.0)


def test_an_accidental_set_is_absent_with_its_floor(tmp_path):
    """θ2 = ±2π/3 of the offset RR arm needs d2 = 0 exactly: a 1e-3 perturbation of
    the placements removes it.  The verdict is "accidental", and the floor it gives
    is at least ABSENT_FACTOR rank tolerances and no more than σ_min/σ_1 measured
    independently (plain Pinocchio + SVD) on a fine grid near the family."""
    robot = _offset_rr(tmp_path)
    q = np.array([0.3, 2 * math.pi / 3])
    assert _sigma_ratio(robot, q) < 1e-12  # the set is there in the nominal model
    res = run_sweep(robot, make_plan(robot.limits, "sobol", 2048, None, 0))
    fams = [f for f in res.families if f.key.single and f.key.joint == 1]
    assert fams
    st = family_structure(robot, fams, generic_rank(robot), Settings(), trials=3)
    tol = Settings().tol
    for f, s in zip(fams, st):
        assert abs(abs(f.fixed[0].value) - 2 * math.pi / 3) < 1e-3
        assert s.set_kind == "accidental" and s.absent >= 1
        assert s.floor is not None and s.floor >= ABSENT_FACTOR * tol
        assert "sigma_floor" in s.to_json()
    rng = np.random.default_rng(0)
    models = [perturbed(robot, rng) for _ in range(3)]
    grid = [
        np.array([a, b])
        for a in np.linspace(-math.pi, math.pi, 13)
        for b in np.linspace(2 * math.pi / 3 - 0.05, 2 * math.pi / 3 + 0.05, 401)
    ]
    lowest = min(min(_sigma_ratio(m, g) for g in grid) for m in models)
    for s in st:
        assert s.floor <= lowest * (1 + 1e-6)
