"""outputs.check_writable: the one output-path check, made before any work."""

from __future__ import annotations

import pickle

import pytest

from singscan.exceptions import OptionError
from singscan.outputs import check_writable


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
