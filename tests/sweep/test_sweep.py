"""Sweeps: the singular families of known arms, reproducibility, per-sample classes."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import singscan
from singscan.classify.analysis import Settings
from singscan.engines.driver import run_sweep
from singscan.sampling.plan import make_plan
from singscan.sweep.result import SweepSettings

SINGSCAN = [sys.executable, "-m", "singscan.cli"]


def run_cli(*args, check_rc=None):
    proc = subprocess.run(SINGSCAN + list(args), capture_output=True, text=True, timeout=300)
    if check_rc is not None:
        assert proc.returncode == check_rc, proc.stderr
    return proc


def families_by_label(res, robot):
    return {f.label(robot): f for f in res.families}


def angle_close(a, b, tol=1e-3):
    return abs(math.atan2(math.sin(a - b), math.cos(a - b))) < tol


def fixed_families(res):
    """[(joint index, value, classification)] of the fixed-joint families."""
    out = []
    for f in res.families:
        assert len(f.fixed) <= 1
        if f.fixed:
            out.append((f.fixed[0]["index"], f.fixed[0]["value"], f.classification))
    return out


@pytest.fixture(scope="module")
def r2():
    return singscan.load_robot()


@pytest.fixture(scope="module")
def r2_unequal():
    return singscan.load_robot("robots/planar_2r_unequal.yaml")


@pytest.fixture(scope="module")
def ur5():
    return singscan.load_robot("robots/ur5.yaml")


def assert_2r_families(res, folded_kind):
    fams = fixed_families(res)
    # det J = l1 l2 sin θ2: the singular set is θ2 ∈ {0, ±π}, whatever θ1.
    assert len(res.families) == 2, [f.label(res.robot) for f in res.families]
    assert all(j == 1 for j, _, _ in fams)
    stretched = [k for j, v, k in fams if angle_close(v, 0.0)]
    folded = [k for j, v, k in fams if angle_close(v, math.pi)]
    assert stretched == ["boundary"]
    assert folded == [folded_kind]
    for f in res.families:
        assert not f.mixed
        assert f.depends_on == ["joint2"]


def test_2r_grid_families(r2):
    res = run_sweep(r2, make_plan(r2.limits, "grid", None, None, 0))
    assert_2r_families(res, "interior")
    # The 101-point grid hits θ2 = -π, 0, π exactly: 3 rows of 101 singular samples.
    assert res.counts["boundary"] == 101 and res.counts["interior"] == 202


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_2r_random_families_several_seeds(r2, seed):
    res = run_sweep(r2, make_plan(r2.limits, "random", 4000, None, seed))
    assert_2r_families(res, "interior")


@pytest.mark.parametrize("method, seed", [("grid", 0), ("random", 5)])
def test_2r_unequal_links_folded_is_boundary(r2_unequal, method, seed):
    samples = None if method == "grid" else 4000
    res = run_sweep(r2_unequal, make_plan(r2_unequal.limits, method, samples, None, seed))
    assert_2r_families(res, "boundary")


def test_ur5_random_sweep_finds_wrist_elbow_and_shoulder(ur5):
    res = run_sweep(ur5, make_plan(ur5.limits, "random", 3000, None, 0))
    fams = fixed_families(res)
    wrist = [v for j, v, _ in fams if j == 4]  # wrist_2_joint
    elbow = [v for j, v, _ in fams if j == 2]  # elbow_joint
    # UR5: sin θ5 = 0 (wrist axes 4 and 6 parallel), sin θ3 = 0 (elbow stretched/folded).
    assert any(angle_close(v, 0.0) for v in wrist)
    assert any(angle_close(v, math.pi) for v in wrist)
    assert any(angle_close(v, 0.0) for v in elbow)
    assert {j for j, _, _ in fams} <= {2, 4}
    # The shoulder singularity is a surface through joints 2-4, no joint fixed.
    surfaces = [f for f in res.families if not f.fixed]
    assert any(
        {"shoulder_lift_joint", "elbow_joint", "wrist_1_joint"} <= set(f.depends_on)
        for f in surfaces
    )
    for f in res.families:
        if f.fixed and f.fixed[0]["index"] == 4:
            assert f.classification == "interior"


def strip_timing(obj):
    obj = json.loads(json.dumps(obj))
    for key in ("elapsed_s", "configs_per_s"):
        obj["summary"].pop(key)
    obj["settings"].pop("workers")
    return obj


def test_same_seed_same_json_for_one_and_two_workers(ur5):
    plan = make_plan(ur5.limits, "sobol", 3 * 2048, None, 4, chunk=2048)
    one = run_sweep(ur5, plan, workers=1)
    two = run_sweep(ur5, plan, workers=2)
    again = run_sweep(ur5, plan, workers=1)
    assert strip_timing(one.to_json()) == strip_timing(two.to_json())
    assert strip_timing(one.to_json()) == strip_timing(again.to_json())


def test_batches_of_several_chunks_give_the_one_worker_json(ur5):
    """40 chunks for 2 workers: batches of up to MAX_BATCH chunks travel together,
    and their order within a batch must survive the merge."""
    from singscan.engines.workers import schedule

    plan = make_plan(ur5.limits, "sobol", 40 * 256, None, 4, chunk=256)
    assert max(len(b) for b in schedule(range(plan.chunks), 2)) > 1
    one = run_sweep(ur5, plan, workers=1)
    two = run_sweep(ur5, plan, workers=2)
    assert strip_timing(one.to_json()) == strip_timing(two.to_json())
    assert one.samples == two.samples == 40 * 256


def test_cli_json_identical_across_workers():
    args = [
        "sweep",
        "robots/planar_2r_unequal.yaml",
        "--method",
        "random",
        "--samples",
        "40000",
        "--seed",
        "3",
        "--json",
    ]
    a = json.loads(run_cli(*args, "--workers", "1", check_rc=0).stdout)
    b = json.loads(run_cli(*args, "--workers", "2", check_rc=0).stdout)
    assert strip_timing(a) == strip_timing(b)
    assert a["schema"] == "singscan.sweep/1"


def test_per_sample_classes_equal_check(r2, r2_unequal):
    for robot in (r2, r2_unequal):
        res = run_sweep(
            robot,
            make_plan(robot.limits, "grid", None, [9], 0),
            sweep=SweepSettings(keep_samples=True),
        )
        data = res.per_sample
        singular = np.flatnonzero(data["singular"])
        assert singular.size == 3 * 9
        rng = np.random.default_rng(0)
        regular = rng.choice(np.flatnonzero(~data["singular"]), 5, replace=False)
        for i in list(singular) + list(regular):
            a = singscan.analyze(robot, data["q"][i])
            assert a.classification.kind == data["classification"][i]
            assert a.sigma_min == pytest.approx(data["sigma_min"][i], rel=1e-6, abs=1e-12)


def test_sweep_statistics_match_the_analytic_2r(r2):
    # For l1 = l2 = 1 (L = 2) the unit-free J has σ1 σ2 = det/L² = |sin θ2| / 4.
    res = run_sweep(
        r2, make_plan(r2.limits, "grid", None, [41], 0), sweep=SweepSettings(keep_samples=True)
    )
    d = res.per_sample
    assert np.allclose(d["manipulability"], np.abs(np.sin(d["q"][:, 1])) / 4, atol=1e-12)
    assert res.samples == 41 * 41


def test_ill_conditioned_and_gimbal_counts_follow_settings(ur5):
    plan = make_plan(ur5.limits, "random", 2000, None, 1)
    loose = run_sweep(ur5, plan, Settings(kappa=1e12))
    strict = run_sweep(ur5, plan, Settings(kappa=5.0))
    assert loose.ill_conditioned < strict.ill_conditioned <= 2000
    lock = run_sweep(ur5, plan, Settings(gimbal_tol=0.5))
    # |cos β| < 0.5 for a uniform-ish orientation happens often, < 1e-2 rarely.
    assert lock.gimbal_lock > loose.gimbal_lock


def test_out_files(tmp_path):
    npz = tmp_path / "s.npz"
    csv = tmp_path / "s.csv"
    run_cli("sweep", "--grid", "11", "--out", str(npz), "--quiet", check_rc=0)
    run_cli("sweep", "--grid", "11", "--out", str(csv), "--json", check_rc=0)
    data = np.load(npz)
    assert data["q"].shape == (121, 2)
    assert data["classification"].dtype == np.uint8
    names = data["classification_legend"][data["classification"]]
    assert set(names) == {"regular", "boundary", "interior"}
    lines = csv.read_text().splitlines()
    assert len(lines) == 122
    assert lines[0].startswith("joint1,joint2,x,y,z,sigma_min,condition_number")


def test_fail_on_and_exit_codes():
    assert run_cli("sweep", "--grid", "11", "--fail-on", "singular").returncode == 1
    assert run_cli("sweep", "--grid", "11", "--fail-on", "gimbal-lock").returncode == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--samples", "0"], "--samples must be a positive integer"),
        (["--samples", "-3"], "--samples must be a positive integer"),
        (["--samples", "2.5"], "--samples must be a positive integer"),
        (["--samples", "many"], "--samples must be a positive integer"),
        (["--grid", "0"], "--grid must be a positive integer"),
        (["--grid", "4", "5", "6"], "one value or one per moving joint"),
        (["--method", "halton"], "unknown --method"),
        (["--workers", "0"], "--workers must be a positive integer or 'auto'"),
        (["--workers", "lots"], "--workers must be a positive integer or 'auto'"),
        (["--joints", "elbow"], "unknown joint 'elbow'"),
        (
            ["robots/ur5.yaml", "--method", "grid", "--grid", "100000"],
            "use --method sobol with --samples",
        ),
        (["--out", "x.txt"], "--out must end in .npz or .csv"),
        (["--band", "2"], "--band must be in (0, 1)"),
    ],
)
def test_bad_sweep_input(args, message, capfd):
    # In this process (the entry point's main, as the installed `singscan` calls it): an
    # input error is decided before any work, and a process per case costs its start-up.
    from singscan.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["sweep", *args])
    stderr = capfd.readouterr().err
    assert exc.value.code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], stderr
    assert "Traceback" not in stderr


def _cpu_seconds(pid):
    """User + system CPU time of a process (Linux /proc; 0 where unavailable)."""
    import os

    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def _tree_cpu_seconds(pid):
    """CPU time of a process and its live children: with ``--workers 2`` the sweep's work
    is the workers', and the parent's own CPU stops at its start-up (~1 s)."""
    import os

    children = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        children.append(int(entry))
            except (OSError, ValueError, IndexError):
                continue
    return _cpu_seconds(pid) + sum(_cpu_seconds(c) for c in children)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_ctrl_c_reports_what_was_covered(workers):
    import signal
    import time

    proc = subprocess.Popen(
        SINGSCAN
        + ["sweep", "robots/ur5.yaml", "--samples", "100000000", "--json", "--workers", workers],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Interrupt once the sweep runs: startup (imports, JIT) takes seconds of CPU and,
    # on a loaded machine, many more of wall time.
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and _tree_cpu_seconds(proc.pid) < 3:
        time.sleep(0.2)
    time.sleep(1)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert "Traceback" not in err
    data = json.loads(out)
    assert data["summary"]["partial"] is True
    assert data["summary"]["samples"] < 100_000_000
    assert data["settings"]["samples"] == 100_000_000


def test_slice_sweep_varies_two_joints_of_the_whole_arm(ur5):
    base = np.array([0.3, -1.0, 0.5, 0.2, 0.7, 0.1])
    plan = make_plan(ur5.limits, "grid", None, [41], 0, axes=[2, 4], base=base)
    res = run_sweep(ur5, plan, sweep=SweepSettings(keep_samples=True))
    Q = res.per_sample["q"]
    held = [0, 1, 3, 5]
    assert np.array_equal(Q[:, held], np.tile(base[held], (len(Q), 1)))
    assert np.unique(Q[:, 2]).size == 41 and np.unique(Q[:, 4]).size == 41
    # Refinement stays in the slice.
    for f in res.families:
        for m in f.members:
            assert np.allclose(m.q[held], base[held], atol=0)
    fams = fixed_families(res)
    assert any(j == 4 and angle_close(v, 0.0) for j, v, _ in fams)  # wrist
    assert any(j == 2 and angle_close(v, 0.0) for j, v, _ in fams)  # elbow
    assert res.to_json()["settings"]["axes"] == ["elbow_joint", "wrist_2_joint"]


def test_worst_samples_selection_equals_a_full_stable_sort():
    from singscan.sweep.chunk import _smallest

    rng = np.random.default_rng(5)
    for values in (
        rng.random(5000),
        np.round(rng.random(5000), 2),  # many ties
        np.r_[np.full(4990, np.nan), rng.random(10)],
        np.r_[np.full(4995, np.nan), rng.random(5)],
        rng.random(7),
    ):
        assert np.array_equal(_smallest(values, 10), np.argsort(values, kind="stable")[:10])


def test_histogram_equals_numpy_histogram_bin_for_bin():
    """sweep._hist bins log10 values as np.histogram over HIST_EDGES does, edges,
    values a rounding step below them, out-of-range values and NaN included."""
    from singscan.sweep.chunk import _hist
    from singscan.sweep.result import HIST_EDGES

    rng = np.random.default_rng(7)
    for _ in range(20):
        values = np.concatenate(
            [
                10 ** rng.uniform(-20, 3, 3000),
                10 ** HIST_EDGES[rng.integers(0, len(HIST_EDGES), 300)],
                10 ** np.nextafter(HIST_EDGES, -np.inf)[rng.integers(0, len(HIST_EDGES), 300)],
                [0.0, 1e-300, np.inf, 10.0, 1e-17, 1.0, np.nan],
            ]
        )
        with np.errstate(divide="ignore"):
            logs = np.clip(np.log10(np.maximum(values, 1e-300)), HIST_EDGES[0], HIST_EDGES[-1])
        want = np.histogram(logs, bins=HIST_EDGES)[0]
        assert np.array_equal(_hist(values), want)
    assert _hist(np.zeros(0)).shape == (len(HIST_EDGES) - 1,)


def test_classification_budget_is_shared_fairly_and_reported(r2):
    """The 2R has two families (θ2 = 0 and θ2 = ±π).  A budget of 0 classifies
    nothing and says so; a budget of 2 gives each family its first pick (round
    robin) rather than two to the first; the default budget is not reached."""
    from singscan.report.schema import validate

    plan = make_plan(r2.limits, "grid", None, None, 0)  # the grid: 303 singular samples
    full = run_sweep(r2, plan)
    assert not full.classification_cut and not full.to_json()["summary"]["classification_cut"]
    assert full.classified_points == sum(f.classified for f in full.families)
    none = run_sweep(r2, plan, sweep=SweepSettings(classify_max=0))
    j = none.to_json()
    validate(j)
    assert j["summary"]["classification_cut"] and j["summary"]["classified_points"] == 0
    assert j["settings"]["classify_max"] == 0
    assert {f["classification"] for f in j["families"]} == {"unclassified"}
    singular = j["summary"]["singular"]
    assert singular > 0 and j["summary"]["counts"]["unclassified"] == singular
    two = run_sweep(r2, plan, sweep=SweepSettings(classify_max=2))
    assert two.classification_cut and [f.classified for f in two.families] == [1, 1]
    # Each family's one classified point agrees with the full sweep's verdict.
    assert [f.classification for f in two.families] == [f.classification for f in full.families]


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_classification_budget_must_be_a_count(bad):
    from singscan.exceptions import OptionError

    with pytest.raises(OptionError, match="classify_max"):
        SweepSettings(classify_max=bad)


def test_held_3r_folded_family_between_grid_points_is_found():
    """Planar 3R (1, 0.8, 0.5) with joint 3 held at 0.9, swept over (q1, q2): a 2R
    whose second link is the rigid joint-2 → tip vector, length
    ρ = √(ℓ2² + ℓ3² + 2ℓ2ℓ3 cos q3) ≈ 1.178 at angle q2 + φ, φ = atan2(ℓ3 sin q3,
    ℓ2 + ℓ3 cos q3) ≈ 0.339.  det J = ℓ1 ρ sin(q2 + φ): singular at q2 = −φ
    (stretched, r = ℓ1 + ρ, the outer radius: boundary) and q2 = π − φ ≈ 2.803
    (folded, r = ρ − ℓ1 ≈ 0.178: ρ > ℓ1, so the reach is the annulus [ρ − ℓ1, ρ + ℓ1]
    and the folded tip is on its inner circle: boundary too).  σ/σ_max rises
    ≈ 0.84 per rad across the folded set, so its band (1e-2) is ±0.012 rad wide while
    the 101-point grid steps 0.063 rad: no sample falls in it."""
    from singscan.model.builders import build_robot, planar_model

    l1, l2, l3, t3 = 1.0, 0.8, 0.5, 0.9
    robot = build_robot(
        planar_model([l1, l2, l3]), name="3r", task="planar", joints=["joint1", "joint2"]
    ).holding({"joint3": t3})
    phi = math.atan2(l3 * math.sin(t3), l2 + l3 * math.cos(t3))
    rho = math.hypot(l2 + l3 * math.cos(t3), l3 * math.sin(t3))
    assert phi == pytest.approx(0.339, abs=5e-4) and math.pi - phi == pytest.approx(2.803, abs=5e-4)

    def radius(q1, q2):  # closed-form forward kinematics
        x = l1 * math.cos(q1) + l2 * math.cos(q1 + q2) + l3 * math.cos(q1 + q2 + t3)
        y = l1 * math.sin(q1) + l2 * math.sin(q1 + q2) + l3 * math.sin(q1 + q2 + t3)
        return math.hypot(x, y)

    assert radius(0.4, -phi) == pytest.approx(l1 + rho)
    assert radius(0.4, math.pi - phi) == pytest.approx(rho - l1)
    res = run_sweep(robot, make_plan(robot.limits, "grid", None, (101, 101), 0))
    found = {}
    for f in res.families:
        assert f.fixed and f.fixed[0].index == 1, f.label(robot)
        found[round(f.fixed[0].value, 3)] = f.classification
    assert found == {round(-phi, 3): "boundary", round(math.pi - phi, 3): "boundary"}


# -- an interrupted sweep reports at once, its families honestly unclassified ------------
def _no_probe(monkeypatch):
    """Make classifying a family member record the call instead of probing."""
    import singscan.singular_set.families

    calls = []
    real = singscan.singular_set.families.classify_many

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(singscan.singular_set.families, "classify_many", counted)
    return calls


def _all_unclassified(res):
    assert res.partial is True and res.classification_cut is True
    assert res.families and res.classified_points == 0
    assert {f.classification for f in res.families} == {"unclassified"}
    singular = res.samples - res.counts["regular"]
    assert singular > 0 and res.counts["unclassified"] == singular
    assert res.counts["boundary"] == res.counts["interior"] == 0
    singscan.report.schema.validate(res.to_json())


def test_an_interrupted_sweep_classifies_nothing_after_the_interrupt(robot_2r, monkeypatch):
    # Classifying can take seconds: after Ctrl-C the sweep reports what it
    # covered without it (θ2 = 0 and θ2 = π are singular: families are found).
    calls = _no_probe(monkeypatch)
    plan = make_plan(robot_2r.limits, "grid", None, [251], 0)
    assert plan.chunks >= 3

    def stop(done, total):
        if done == 2:
            raise KeyboardInterrupt

    res = run_sweep(robot_2r, plan, progress=stop)
    assert 0 < res.samples < plan.total
    assert calls == []
    _all_unclassified(res)


def test_an_interrupt_while_classifying_keeps_the_covered_sweep(robot_2r, monkeypatch):
    import singscan.singular_set.families

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(singscan.singular_set.families, "classify_many", interrupted)
    plan = make_plan(robot_2r.limits, "grid", None, [41], 0)
    res = run_sweep(robot_2r, plan)
    assert res.samples == plan.total  # every sample was evaluated: nothing lost
    _all_unclassified(res)
