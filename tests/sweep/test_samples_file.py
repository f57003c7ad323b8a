"""The sweep file: streamed chunk by chunk to disk, read back unchanged.

The streamed ``.npz``/``.csv`` must hold exactly what the in-memory sweep
holds (whose per-sample classes tests/sweep/test_sweep.py checks against
``check``), with classes as ``uint8`` codes named by a legend; a file that
cannot be finished leaves neither a truncated target nor its spool behind.
"""

from __future__ import annotations

import csv
import zipfile

import numpy as np
import pytest

import singscan.sweep.samples_file as samples_file
from singscan.engines.driver import run_sweep
from singscan.exceptions import OptionError
from singscan.sampling.plan import make_plan
from singscan.sweep.result import SweepSettings
from singscan.sweep.samples_file import (
    CLASS_LEGEND,
    SAMPLES_SCHEMA,
    SampleWriter,
    load_arrays,
    sample_arrays,
    write_samples,
)


def plan_2r(robot, grid=41, chunk=300):
    # Several chunks, the last one short: the spool must append them in order.
    return make_plan(robot.limits, "grid", None, [grid], 0, chunk=chunk)


@pytest.fixture(scope="module")
def in_memory(robot_2r):
    return run_sweep(robot_2r, plan_2r(robot_2r), sweep=SweepSettings(keep_samples=True))


def streamed(robot, path, keep=False):
    sink = SampleWriter(path)
    res = run_sweep(robot, plan_2r(robot), sweep=SweepSettings(keep_samples=keep), sink=sink)
    write_samples(res, str(path))
    return res


def test_streamed_npz_equals_the_in_memory_arrays(tmp_path, robot_2r, in_memory):
    path = tmp_path / "s.npz"
    res = streamed(robot_2r, path)
    assert res.per_sample is None  # nothing kept in memory
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]  # spool removed
    with zipfile.ZipFile(path) as zf:
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_STORED}
    raw = np.load(path)
    assert str(raw["schema"]) == SAMPLES_SCHEMA
    assert raw["classification"].dtype == np.uint8
    assert tuple(raw["classification_legend"]) == CLASS_LEGEND
    loaded = load_arrays(path)
    expected = sample_arrays(in_memory)
    assert set(loaded) == set(expected)
    for key, value in expected.items():
        np.testing.assert_array_equal(loaded[key], value, err_msg=key)
    assert set(loaded["classification"]) == {"regular", "boundary", "interior"}


def test_in_memory_result_writes_the_same_file(tmp_path, in_memory):
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    write_samples(in_memory, str(a))
    streamed(in_memory.robot, b)
    la, lb = load_arrays(a), load_arrays(b)
    for key in la:
        np.testing.assert_array_equal(la[key], lb[key], err_msg=key)


def test_streamed_csv_rows(tmp_path, robot_2r, in_memory):
    path = tmp_path / "s.csv"
    streamed(robot_2r, path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    d = in_memory.per_sample
    assert len(rows) == 1 + len(d["q"])
    assert [r[8] for r in rows[1:]] == list(d["classification"])
    np.testing.assert_allclose([[float(r[0]), float(r[1])] for r in rows[1:]], d["q"], rtol=1e-9)


def test_version_1_files_still_load(tmp_path, in_memory):
    path = tmp_path / "old.npz"
    arrays = sample_arrays(in_memory)
    arrays["schema"] = np.array("singscan.sweep-samples/1")
    del arrays["classification_legend"]
    np.savez_compressed(path, **arrays)
    loaded = load_arrays(path)
    np.testing.assert_array_equal(loaded["classification"], in_memory.per_sample["classification"])


def test_codes_outside_the_legend_are_refused(tmp_path, in_memory):
    path = tmp_path / "bad.npz"
    arrays = sample_arrays(in_memory)
    arrays["classification"] = np.full(len(arrays["q"]), 7, dtype=np.uint8)
    np.savez(path, **arrays)
    with pytest.raises(OptionError, match="class codes outside its legend"):
        load_arrays(path)


def test_a_failed_write_leaves_no_file_and_no_spool(tmp_path, robot_2r, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(samples_file, "_write_npz", full)
    with pytest.raises(OSError, match="No space"):
        streamed(robot_2r, tmp_path / "s.npz")
    assert list(tmp_path.iterdir()) == []


def test_rows_of_an_interrupted_chunk_are_not_counted(tmp_path):
    w = SampleWriter(tmp_path / "x.npz")
    w.add({"q": np.zeros((3, 2)), "flag": np.ones(3, bool)})
    assert w.count == 3
    with pytest.raises(ValueError, match="same arrays"):
        w.add({"q": np.zeros((2, 2))})
    assert w.count == 3
    w.close()
    assert list(tmp_path.iterdir()) == []


def test_no_spool_next_to_a_missing_directory(tmp_path):
    with pytest.raises(OptionError, match="cannot write"):
        SampleWriter(tmp_path / "missing" / "x.npz")


def test_a_directory_is_refused_before_the_sweep(tmp_path):
    (tmp_path / "existing.npz").mkdir()
    with pytest.raises(OptionError, match="is a directory"):
        SampleWriter(tmp_path / "existing.npz")
