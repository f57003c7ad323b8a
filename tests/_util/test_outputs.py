"""outputs.check_writable: the one output-path check, made before any work."""

from __future__ import annotations

import errno
import io
import pickle

import pytest

from singscan._util.outputs import GuardedStream, OutputError, atomic_path, check_writable
from singscan.exceptions import OptionError


def test_accepts_a_known_suffix_in_an_existing_directory(tmp_path):
    assert check_writable(tmp_path / "s.npz", "out", (".npz", ".csv")) == tmp_path / "s.npz"
    assert check_writable(tmp_path / "m.PNG", "out", (".png",), ignore_case=True).name == "m.PNG"


def test_refuses_an_unknown_suffix_naming_the_parameter(tmp_path):
    with pytest.raises(OptionError) as info:
        check_writable(tmp_path / "s.NPZ", "out", (".npz", ".csv"))
    assert info.value.parameter == "out"
    assert str(info.value).startswith("out must end in .npz or .csv")
    assert info.value.render({"out": "--out"}).startswith("--out must end in .npz or .csv")


def test_refuses_a_missing_directory(tmp_path):
    with pytest.raises(OptionError, match="does not exist") as info:
        check_writable(tmp_path / "no" / "m.svg", "plot", (".svg",))
    assert info.value.parameter == "plot"


def test_errors_keep_their_parameter_across_processes(tmp_path):
    with pytest.raises(OptionError) as info:
        check_writable(tmp_path / "x.txt", "out", (".npz",))
    copy = pickle.loads(pickle.dumps(info.value))
    assert type(copy) is OptionError and copy.parameter == "out" and str(copy) == str(info.value)


def test_refuses_a_directory_and_a_directory_where_nothing_can_be_created(tmp_path):
    (tmp_path / "d.npz").mkdir()
    with pytest.raises(OptionError, match="it is a directory"):
        check_writable(tmp_path / "d.npz", "out", (".npz",))
    with pytest.raises(OptionError, match="no file can be created in /proc") as info:
        check_writable("/proc/x.npz", "out", (".npz",))
    assert info.value.parameter == "out"


def test_atomic_path_renames_on_success_and_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "m.png"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp != target
        tmp.write_bytes(b"complete")
    assert target.read_bytes() == b"complete"
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"complete"  # untouched
    assert [p.name for p in tmp_path.iterdir()] == ["m.png"]


def test_a_failing_stream_is_one_output_error_then_silent():
    class Full(io.StringIO):
        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

    stream = GuardedStream(Full())
    with pytest.raises(OutputError, match="cannot write to the standard output: No space left"):
        stream.write("x")
    assert stream.failed
    stream.write("y")  # dropped: the failure was reported once
    stream.flush()
