"""The suite-wide JSON check of tests/conftest.py catches what it must.

Every ``--json`` output a test obtains from the CLI (in-process through
``singscan.cli.main``, or a subprocess through ``subprocess.run``) is parsed
strictly and validated against the schema it names; these tests show that a
document breaking either rule fails the test that produced it.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

import singscan.cli
import singscan.report
from conftest import JSON_CHECKED, check_output_json
from singscan.cli import main


def test_the_entry_point_is_wrapped():
    assert main is singscan.cli.main
    assert main.__name__ == "checked_main"
    assert subprocess.run.__name__ == "checked_run"


@pytest.mark.parametrize(
    "text, message",
    [
        ('{"schema": "singscan.check/1"}', "invalid at"),
        ('{"schema": "singscan.path/2", "min_ratio": NaN}', "non-standard JSON constant NaN"),
        ("[1, 2]", "no 'schema' field"),
        ("not json", "not JSON"),
    ],
)
def test_invalid_documents_are_caught(text, message):
    with pytest.raises(AssertionError, match=message):
        check_output_json(["check", "--json"], text)


def test_text_output_and_no_output_are_not_checked():
    check_output_json(["check"], "not json")
    check_output_json(["check", "--json"], "")


def test_an_invalid_cli_document_fails_the_run(monkeypatch, capsys):
    monkeypatch.setattr(singscan.report, "dumps", lambda obj: '{"schema": "singscan.check/1"}')
    with pytest.raises(AssertionError, match="singscan.check/1 invalid"):
        main(["check", "--q", "0.1", "0.2", "--json"])


def test_a_valid_cli_document_is_counted(capsys):
    before = JSON_CHECKED["documents"]
    with pytest.raises(SystemExit):
        main(["check", "--q", "0.1", "0.2", "--json"])
    assert JSON_CHECKED["documents"] == before + 1


def test_subprocess_outputs_are_checked():
    before = JSON_CHECKED["documents"]
    proc = subprocess.run(
        [sys.executable, "-m", "singscan.cli", "robots", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0
    assert JSON_CHECKED["documents"] == before + 1
