"""Coverage plans: grids hit their endpoints, seeds reproduce, chunks are independent."""

import math

import numpy as np
import pytest

from singscan.cli.options import error_message
from singscan.exceptions import OptionError
from singscan.sampling.plan import MAX_GRID_POINTS, chunk, chunks, make_plan

LIMITS2 = np.array([[-math.pi, math.pi], [-math.pi, math.pi]])
LIMITS6 = np.tile([-1.0, 2.0], (6, 1))


def all_samples(plan):
    return np.vstack([Q for _, Q in chunks(plan)])


def test_default_method_is_sobol_for_every_joint_count():
    # The default does not change with the joint count (issue 23, item 4).
    for n in (1, 2, 3, 6):
        limits = np.tile([-1.0, 2.0], (n, 1))
        assert make_plan(limits, None, 2048, None, 0).method == "sobol"
        assert make_plan(limits, None, None, None, 0).total == 100_000
    # Only a grid size given: a grid.
    assert make_plan(LIMITS2, None, None, [5], 0).method == "grid"


def test_grid_default_includes_endpoints_and_zero():
    plan = make_plan(LIMITS2, "grid", None, None, 0)
    assert plan.method == "grid" and plan.grid == (101, 101)
    Q = all_samples(plan)
    assert Q.shape == (101 * 101, 2)
    values = np.unique(Q[:, 1])
    assert values[0] == -math.pi and values[-1] == math.pi
    assert np.min(np.abs(values)) < 1e-15  # θ2 = 0 is on the grid exactly


def test_grid_per_joint_counts_and_samples_rounding():
    plan = make_plan(LIMITS2, "grid", None, [3, 5], 0)
    Q = all_samples(plan)
    assert Q.shape == (15, 2)
    assert sorted(set(Q[:, 0])) == pytest.approx([-math.pi, 0.0, math.pi])
    assert make_plan(LIMITS2, "grid", 400, None, 0).grid == (20, 20)


def test_default_method_is_sobol_beyond_three_joints_and_within_limits():
    plan = make_plan(LIMITS6, None, 5000, None, 3)
    assert plan.method == "sobol"
    Q = all_samples(plan)
    assert Q.shape == (5000, 6)
    assert Q.min() >= -1.0 and Q.max() <= 2.0


@pytest.mark.parametrize("method", ["random", "sobol"])
def test_same_seed_same_samples_other_seed_other_samples(method):
    a = all_samples(make_plan(LIMITS6, method, 3000, None, 7))
    b = all_samples(make_plan(LIMITS6, method, 3000, None, 7))
    c = all_samples(make_plan(LIMITS6, method, 3000, None, 8))
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_sobol_chunks_do_not_depend_on_chunk_size():
    big = all_samples(make_plan(LIMITS6, "sobol", 1000, None, 1, chunk=1000))
    small = all_samples(make_plan(LIMITS6, "sobol", 1000, None, 1, chunk=128))
    assert np.allclose(big, small, rtol=0, atol=1e-15)


def test_chunk_is_a_pure_function_of_its_index():
    plan = make_plan(LIMITS6, "random", 100, None, 2, chunk=30)
    assert np.array_equal(chunk(plan, 2), chunk(plan, 2))
    assert plan.chunks == 4 and len(chunk(plan, 3)) == 10


@pytest.mark.parametrize(
    "kwargs, parameter, message",
    [
        (dict(method="bogus"), "method", "unknown method 'bogus'"),
        (dict(samples=0), "samples", "samples must be a positive integer"),
        (dict(samples=-4), "samples", "samples must be a positive integer"),
        (dict(method="grid", grid=[3, 4, 5]), "grid", "one value or one per moving joint"),
        (dict(method="grid", grid=[0]), "grid", "positive integers"),
        (dict(method="random", grid=[4]), "grid", "grid goes with method grid"),
        (dict(method="grid", grid=[4], samples=16), "grid", "samples and grid both set"),
        (dict(seed=-1), "seed", "seed must be a non-negative integer"),
    ],
)
def test_bad_plans_name_the_parameter(kwargs, parameter, message):
    args = dict(method=None, samples=None, grid=None, seed=0)
    args.update(kwargs)
    with pytest.raises(OptionError, match=message) as info:
        make_plan(LIMITS2, args["method"], args["samples"], args["grid"], args["seed"])
    # The library speaks of parameters; only the CLI spells them as flags.
    assert info.value.parameter == parameter and "--" not in str(info.value)
    assert "--" + parameter in error_message(info.value)


def test_grid_overflow_names_the_size_and_suggests_samples():
    with pytest.raises(OptionError) as info:
        make_plan(LIMITS6, "grid", None, [10**3], 0)
    text = str(info.value)
    assert "1e+18" in text and "with samples instead" in text
    assert "use --method sobol with --samples" in error_message(info.value)
    assert 10**18 > MAX_GRID_POINTS


def test_grid_minima_are_local_minima_along_every_axis_within_the_chunk():
    """f = (i − 3)² + |j − 5| on a 7 × 9 grid has one minimum, at (3, 5); a function
    of i alone has its valley floor j = 0..8 as minima (ties along j); a constant has
    none; random and Sobol plans have no grid neighbours."""
    from singscan.sampling.plan import grid_minima

    plan = make_plan(np.array([[0.0, 1.0], [0.0, 1.0]]), "grid", None, (7, 9), 0)
    i, j = np.unravel_index(np.arange(63), (7, 9))
    assert grid_minima(plan, 0, (i - 3.0) ** 2 + np.abs(j - 5.0)).tolist() == [3 * 9 + 5]
    assert grid_minima(plan, 0, (i - 3.0) ** 2 + 0.0 * j).tolist() == list(range(27, 36))
    assert grid_minima(plan, 0, np.ones(63)).size == 0
    # A chunk sees only its own samples: (3, 5) in chunk 1 of chunks of 30.
    box = np.array([[0.0, 1.0], [0.0, 1.0]])
    small = make_plan(box, "grid", None, (7, 9), 0, chunk=30)
    f = ((i - 3.0) ** 2 + np.abs(j - 5.0))[30:60]
    assert grid_minima(small, 1, f).tolist() == [3 * 9 + 5 - 30]
    rnd = make_plan(np.array([[0.0, 1.0], [0.0, 1.0]]), "random", 50, None, 0)
    assert grid_minima(rnd, 0, np.arange(50.0)).size == 0
