"""Singular families (singscan.singular_set.families): mixed families against closed-form facts
of the UR5, and their serialisation."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import UR5_BASE_Q, with_joint
from singscan.classify.analysis import Settings, generic_rank
from singscan.engines.driver import run_sweep
from singscan.sampling.plan import make_plan
from singscan.singular_set.families import Family, FamilyKey, FixedJoint, classify_families
from singscan.singular_set.refinement import Refined


def _member(q):
    return Refined(
        q=np.asarray(q, dtype=float), normal=np.eye(6)[2], sample=0, singular_sample=True
    )


def test_a_family_whose_members_disagree_is_mixed(ur5):
    """The UR5 elbow = 0 family: at base (a) the pose is on the boundary, at base (b)
    another IK branch reaches past the stretched elbow (interior; both derived with
    independent IK in test_classify).  A family holding both is reported as mixed with
    the count of each class, one example per class and each class's joint ranges."""
    a = with_joint(UR5_BASE_Q, 2, 0.0)
    b = with_joint(np.array([-1.2, -2.0, 0.8, 1.3, -0.6, 2.0]), 2, 0.0)
    fam = Family(
        FamilyKey("fixed", (2,), 0.0),
        (FixedJoint(2, "elbow_joint", 0.0, True),),
        ["elbow_joint"],
        [_member(a), _member(b)],
    )
    n = classify_families(ur5, [fam], generic_rank(ur5), Settings(), per_family=2)
    assert n == 2
    assert fam.classification == "mixed" and fam.mixed
    assert fam.kinds == {"boundary": 1, "interior": 1}
    np.testing.assert_allclose(fam.examples["boundary"], a)
    np.testing.assert_allclose(fam.examples["interior"], b)
    assert fam.regions["boundary"]["shoulder_pan_joint"] == [pytest.approx(a[0])] * 2
    assert "elbow_joint" not in fam.regions["boundary"]
    doc = fam.to_json(ur5, 10)
    assert doc["classification"] == "mixed" and doc["majority"] in ("boundary", "interior")
    import json
    from importlib.resources import files

    import jsonschema

    schema = json.loads(files("singscan").joinpath("schemas/sweep.json").read_text())
    jsonschema.validate(doc, schema["properties"]["families"]["items"])


def test_sweep_table_says_mixed_with_counts(robot_3r):
    """The human table prints a mixed family as 'mixed — boundary 2 / interior 4'."""
    from io import StringIO

    from rich.console import Console

    from singscan.report import render_sweep

    res = run_sweep(robot_3r, make_plan(robot_3r.limits, "random", 3000, None, 0))
    f = res.families[0]
    f.kinds = {"boundary": 2, "interior": 4}
    buf = StringIO()
    render_sweep(res, Console(file=buf, width=200))
    assert "mixed — boundary 2 / interior 4" in buf.getvalue()


def test_separation_names_a_one_joint_threshold(robot_3r):
    from singscan.singular_set.families import _separation

    P = np.array([[0.1, 0.0, 0.0], [0.4, 0.0, 0.0], [1.0, 0.0, 0.0], [1.6, 0.0, 0.0]])
    kinds = ["boundary", "boundary", "interior", "interior"]
    assert _separation(robot_3r, P, kinds) == "boundary where joint1 < 0.700, interior above"
    assert _separation(robot_3r, P, ["boundary", "interior", "boundary", "interior"]) == ""
