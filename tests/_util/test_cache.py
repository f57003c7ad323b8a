"""The on-disk cache: used when present, ignored when corrupt, skipped when the
directory cannot be written, off on request."""

from __future__ import annotations

import os

import pytest

import singscan._util.cache as cache
import singscan.model.rank as rank
from singscan.classify.analysis import generic_rank
from singscan.model.loading import load_robot


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_DIR, str(tmp_path / "c"))
    monkeypatch.delenv(cache.ENV_SWITCH, raising=False)
    return tmp_path / "c"


def test_second_call_uses_the_stored_value(cache_dir):
    calls = []

    def compute():
        calls.append(1)
        return {"rank": 5}

    assert cache.cached("t", b"k", compute) == {"rank": 5}
    assert cache.cached("t", b"k", compute) == {"rank": 5}
    assert len(calls) == 1
    assert cache.cached("t", b"other", compute) == {"rank": 5} and len(calls) == 2


def test_corrupt_entry_is_recomputed(cache_dir):
    cache.store("t", b"k", 1)
    path = cache.entry_path("t", b"k")
    path.write_bytes(b"not a pickle")
    assert cache.cached("t", b"k", lambda: 2) == 2
    assert cache.load("t", b"k") == 2  # and rewritten


def test_unwritable_directory_falls_back(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv(cache.ENV_DIR, str(blocker / "sub"))  # a directory under a file
    assert cache.store("t", b"k", 1) is False
    assert cache.cached("t", b"k", lambda: 3) == 3


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_read_only_directory_falls_back(cache_dir):
    cache_dir.mkdir()
    cache_dir.chmod(0o500)
    try:
        assert cache.cached("t", b"k", lambda: 4) == 4
        assert list(cache_dir.iterdir()) == []
    finally:
        cache_dir.chmod(0o700)


def test_switch_turns_the_cache_off(cache_dir, monkeypatch):
    monkeypatch.setenv(cache.ENV_SWITCH, "off")
    assert cache.directory() is None
    assert cache.store("t", b"k", 1) is False
    assert not cache_dir.exists()


def test_generic_rank_is_kept_on_disk_and_a_stale_value_is_read(cache_dir):
    # A planted value proves the lookup reads the disk: the 2R's true generic rank is 2.
    robot = load_robot()  # the built-in planar 2R
    assert generic_rank(robot, 1e-6) == 2
    files = list(cache_dir.glob("generic-rank-*"))
    assert len(files) == 1
    import pickle

    key, value = pickle.loads(files[0].read_bytes())
    assert value == 2
    files[0].write_bytes(pickle.dumps((key, 1)))
    # The in-process cache: a Robot is a value, equal robots share it.
    rank._GENERIC_RANKS.clear()
    fresh = load_robot()
    assert generic_rank(fresh, 1e-6) == 1


def test_example_robot_data_model_is_kept_and_a_corrupt_one_rebuilt(cache_dir):
    import singscan.model.loading as loading

    memo = loading._example_robot_data_model  # the per-process copy in front of the disk
    memo.cache_clear()
    first = load_robot("ur5")
    (entry,) = cache_dir.glob("erd-model-*")
    memo.cache_clear()
    again = load_robot("ur5")  # from the entry
    assert again.model == first.model
    entry.write_bytes(entry.read_bytes()[:100])  # truncated
    memo.cache_clear()
    rebuilt = load_robot("ur5")
    assert rebuilt.model == first.model and rebuilt.n == 6


def test_distribution_versions_read_from_dist_info_names_match_importlib_metadata():
    """The fast path (directory names) agrees with importlib.metadata's answer."""
    from importlib.metadata import version

    from singscan._util.cache import distribution_versions

    names = ("numpy", "pin", "example-robot-data-loaders", "example-robot-data", "PyYAML")
    assert distribution_versions(*names) == repr([version(n) for n in names]).encode()


def test_distribution_versions_take_the_first_path_entry_and_doubt_an_ambiguous_one(
    tmp_path, monkeypatch
):
    import sys

    import singscan._util.cache as cache

    first, second = tmp_path / "a", tmp_path / "b"
    (first / "Foo_Bar-1.2.dist-info").mkdir(parents=True)
    (second / "foo_bar-9.0.dist-info").mkdir(parents=True)
    (first / "twice-1.0.dist-info").mkdir()
    (first / "twice-2.0.dist-info").mkdir()
    (first / "old-0.1.egg-info").mkdir()
    monkeypatch.setattr(sys, "path", [str(first), str(second)])
    found = cache._dist_info_versions()
    assert found["foo_bar"] == "1.2"  # as `import` would: the first entry wins
    assert found["twice"] is None and found["old"] is None
    assert cache._normalized("Foo.Bar-baz") == "foo_bar_baz"
    # An inconclusive name goes to importlib.metadata, whose answer is kept whole.
    for d in first.iterdir():
        version = d.name.split("-")[1].rsplit(".", 1)[0]
        (d / "METADATA").write_text(f"Metadata-Version: 2.1\nName: x\nVersion: {version}\n")
    assert cache.distribution_versions("twice") == cache._metadata_versions("twice")
    assert cache.distribution_versions("twice") in (b"['1.0']", b"['2.0']")
    assert cache.distribution_versions("Foo-Bar") == b"['1.2']"
    assert cache.distribution_versions("no-such-distribution") == b"['?']"


def _svd_points(robot, qs):
    import numpy as np

    from singscan.classify.analysis import Settings
    from singscan.measures.metrics import numerical_rank

    out = []
    for q in qs:
        q = np.asarray(q, dtype=float)
        U, s, Vt = np.linalg.svd(robot.jacobian(q))
        out.append((q, U, Vt, int(numerical_rank(s, Settings().tol)), s))
    return out


def test_verdicts_are_kept_on_disk_and_read_only_for_the_same_robot_point_and_code(
    cache_dir, monkeypatch
):
    """Equal-link 2R: θ2 = 0 puts the hand on the outer circle |p| = 2ℓ (a boundary),
    θ2 = π at the origin, inside the reachable disk (interior).  A second call reads
    both verdicts, exactly as probed, without probing; other settings, another point,
    edited sources or the cache switched off probe again."""
    import singscan.classify.classification as cl
    from singscan.classify.analysis import Settings

    robot = load_robot("planar_2r")
    probe = Settings().probe
    points = _svd_points(robot, [(0.3, 0.0), (-1.1, 3.141592653589793), (0.4, 1.0)])
    probed = []
    real = cl.search_many

    def counted(robot, requests, settings):
        probed.append(len(requests))
        return real(robot, requests, settings)

    monkeypatch.setattr(cl, "search_many", counted)
    first = cl.classify_many(robot, points, 2, probe)
    assert [c.kind for c in first] == ["boundary", "interior", "regular"]
    assert len(probed) == 1
    again = cl.classify_many(robot, points, 2, probe)
    assert len(probed) == 1  # nothing probed: both singular verdicts read
    assert [repr(c) for c in again] == [repr(c) for c in first]
    assert len(list(cache_dir.glob("verdict-*"))) == 2  # the regular point is not kept

    other = type(probe)(**{**probe.__dict__, "seed": 1})
    cl.classify_many(robot, points, 2, other)
    assert len(probed) == 2
    moved = _svd_points(robot, [(0.31, 0.0)])
    assert cl.classify_many(robot, moved, 2, probe)[0].kind == "boundary"
    assert len(probed) == 3
    monkeypatch.setattr(cache, "source_digest", lambda: "edited")
    assert [repr(c) for c in cl.classify_many(robot, points, 2, probe)] == [repr(c) for c in first]
    assert len(probed) == 4
    monkeypatch.setenv(cache.ENV_SWITCH, "0")
    cl.classify_many(robot, points, 2, probe)
    assert len(probed) == 5
