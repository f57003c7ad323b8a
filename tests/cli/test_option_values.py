"""Empty and non-ASCII option values are refused (issue 24, defect 13).

``--checkpoint ""`` and ``--scheduler ""`` used to run with no checkpoint and
no scheduler, silently; ``--shard '０/3'`` (a full-width digit) was read as
0/3.  Python's ``int()`` and ``float()`` read full-width, Arabic-Indic and
other Unicode digits, so every numeric option is tried with one here."""

from __future__ import annotations

import pytest

from singscan.cli import main
from singscan.exceptions import OptionError

FULL_WIDTH_ONE = "\uff11"  # '１'
ARABIC_INDIC_TWO = "\u0662"  # '٢'


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def refused(capsys, *args) -> str:
    code, out, err = run(capsys, *args)
    assert code == 2, (args, code, err)
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and out == ""
    return err


@pytest.mark.parametrize(
    "args",
    [
        ["sweep", "planar_2r", "--checkpoint", ""],
        ["sweep", "planar_2r", "--checkpoint="],
        ["sweep", "planar_2r", "--scheduler", ""],
        ["sweep", "planar_2r", "--scheduler", "  "],
        ["sweep", "planar_2r", "--shard", ""],
        ["sweep", "planar_2r", "--out", ""],
        ["sweep", "planar_2r", "--fail-on", ""],
        ["sweep", "planar_2r", "--frame", ""],
        ["check", "planar_2r", "--q", "0", "0", "--task", ""],
        ["report", "planar_2r", "--out", ""],
        ["merge", ""],
    ],
)
def test_empty_values_are_refused(capsys, args):
    err = refused(capsys, *args)
    assert "empty" in err


def test_empty_value_message_names_the_option():
    from singscan.cli.options import refuse_empty_values

    with pytest.raises(OptionError, match="--checkpoint has an empty value"):
        refuse_empty_values(["sweep", "ur5", "--checkpoint", ""])
    with pytest.raises(OptionError, match="--scheduler has an empty value"):
        refuse_empty_values(["sweep", "ur5", "--scheduler="])
    refuse_empty_values(["sweep", "ur5", "--", ""])  # after --: not options
    refuse_empty_values(["sweep", "ur5", "--q", "-1", "0.5"])


@pytest.mark.parametrize("digit", [FULL_WIDTH_ONE, ARABIC_INDIC_TWO])
@pytest.mark.parametrize(
    "args",
    [
        ["sweep", "planar_2r", "--shard", "{d}/3"],
        ["sweep", "planar_2r", "--shard", "0/{d}"],
        ["sweep", "planar_2r", "--workers", "{d}"],
        ["sweep", "planar_2r", "--scheduler", "local:{d}"],
        ["sweep", "planar_2r", "--seed", "{d}"],
        ["sweep", "planar_2r", "--samples", "{d}000"],
        ["sweep", "planar_2r", "--grid", "{d}0"],
        ["sweep", "planar_2r", "--band", "0.0{d}"],
        ["sweep", "planar_2r", "--classify-max", "{d}"],
        ["sweep", "planar_2r", "--tol", "{d}e-6"],
        ["sweep", "planar_2r", "--kappa", "{d}00"],
        ["sweep", "planar_2r", "--gimbal-tol", "0.{d}"],
        ["sweep", "planar_2r", "--length-scale", "{d}"],
        ["check", "planar_2r", "--q", "0", "{d}"],
        ["check", "planar_2r", "--q", "0", "1", "--margin-deg", "{d}"],
        ["report", "planar_2r", "--out", "r.html", "--seed", "{d}"],
        ["report", "planar_2r", "--out", "r.html", "--samples", "{d}000"],
        ["servo-thresholds", "ur5", "--seed", "{d}"],
        ["servo-thresholds", "ur5", "--stop-deg", "{d}"],
        ["servo-thresholds", "ur5", "--starts", "{d}"],
        ["plot", "planar_2r", "--size", "{d}00x100"],
        ["plot", "planar_2r", "--dpi", "{d}00"],
        ["plot", "planar_2r", "--grid", "{d}0"],
    ],
)
def test_non_ascii_digits_are_refused(capsys, tmp_path, monkeypatch, args, digit):
    monkeypatch.chdir(tmp_path)
    refused(capsys, *(a.format(d=digit) for a in args))
    assert not list(tmp_path.iterdir())  # nothing was written
