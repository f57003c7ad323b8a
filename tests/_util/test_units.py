"""A robot in millimetres behaves exactly like the same robot in metres —
prismatic joints included — in check, sweep and path."""

import json

import numpy as np
import pytest

import singscan
from singscan.engines.driver import run_sweep
from singscan.path.check import check_path
from singscan.sampling.plan import make_plan

RPR = """name: rpr-{unit}
type: dh
dh:
  - {{a: {a1}, alpha: 1.5707963267948966, d: {d1}, theta: 0.0}}
  - {{a: 0.0, alpha: -1.5707963267948966, d: {d2}, theta: 0.0, joint: prismatic}}
  - {{a: {a3}, alpha: 0.0, d: 0.0, theta: 0.0}}
limits: [[-3.141592653589793, 3.141592653589793], [{lo}, {hi}], [-3.141592653589793, 3.141592653589793]]
task: position
"""


def rpr(tmp_path, k):
    unit = "m" if k == 1 else "mm"
    text = RPR.format(
        unit=unit, a1=0.1 * k, d1=0.3 * k, d2=0.2 * k, a3=0.25 * k, lo=-0.2 * k, hi=0.4 * k
    )
    path = tmp_path / f"rpr_{unit}.yaml"
    path.write_text(text)
    return singscan.load_robot(str(path))


@pytest.fixture
def pair(tmp_path):
    return rpr(tmp_path, 1.0), rpr(tmp_path, 1000.0)


def to_mm(q):
    q = np.array(q, dtype=float)
    q[..., 1] *= 1000.0
    return q


def test_check_is_unit_free_with_a_prismatic_joint(pair):
    m, mm = pair
    assert mm.length_scale == pytest.approx(1000 * m.length_scale)
    rng = np.random.default_rng(0)
    for q in m.sample(rng, 20):
        a, b = singscan.analyze(m, q), singscan.analyze(mm, to_mm(q))
        np.testing.assert_allclose(a.singular_values, b.singular_values, rtol=1e-9, atol=1e-12)
        assert a.rank == b.rank and a.classification.kind == b.classification.kind
        assert a.ill_conditioned == b.ill_conditioned


def test_sweep_is_unit_free_with_a_prismatic_joint(pair):
    m, mm = pair
    a = run_sweep(m, make_plan(m.limits, "grid", None, [21], 0)).to_json()
    b = run_sweep(mm, make_plan(mm.limits, "grid", None, [21], 0)).to_json()
    assert a["summary"]["counts"] == b["summary"]["counts"]
    assert a["summary"]["ill_conditioned"] == b["summary"]["ill_conditioned"]
    assert [f["label"] for f in a["families"] if f["fixed"] and f["fixed"][0]["index"] != 1] == [
        f["label"] for f in b["families"] if f["fixed"] and f["fixed"][0]["index"] != 1
    ]
    assert len(a["families"]) == len(b["families"])
    assert [f["classification"] for f in a["families"]] == [
        f["classification"] for f in b["families"]
    ]


def test_path_is_unit_free_with_a_prismatic_joint(pair):
    m, mm = pair
    points = np.array([[0.1, -0.1, 0.5], [0.4, 0.3, -0.6], [0.2, 0.35, 0.9]])
    a = check_path(m, points, singscan.Settings(), 0.01, None, None).to_json()
    b = check_path(mm, to_mm(points), singscan.Settings(), 0.01, None, None).to_json()
    assert a["checked_points"] == b["checked_points"]
    assert [e["kind"] for e in a["events"]] == [e["kind"] for e in b["events"]]
    assert a["min_ratio"] == pytest.approx(b["min_ratio"], rel=1e-6)
    json.dumps(a, allow_nan=False)


def test_length_scale_is_in_the_specs_own_unit(tmp_path):
    # --length-scale is length per radian in the spec's unit: 0.5 for the metre
    # arm is 500 for the millimetre one, and both give the same scaled Jacobian.
    from singscan.cli.declarations import ScaleOpt

    assert "metres" not in ScaleOpt.help.lower()
    assert "own length unit" in ScaleOpt.help
    rpr(tmp_path, 1.0), rpr(tmp_path, 1000.0)
    m = singscan.load_robot(str(tmp_path / "rpr_m.yaml"), length_scale=0.5)
    mm = singscan.load_robot(str(tmp_path / "rpr_mm.yaml"), length_scale=500.0)
    q = np.array([0.3, 0.1, -0.7])
    np.testing.assert_allclose(
        singscan.analyze(m, q).singular_values,
        singscan.analyze(mm, to_mm(q)).singular_values,
        rtol=1e-9,
    )
