"""Shell completion through Typer's own mechanism (``--show-completion``, and the
``_SINGSCAN_COMPLETE`` protocol the generated script uses)."""

from __future__ import annotations

import os
import subprocess

from conftest import SINGSCAN


def complete(words: str) -> list[str]:
    parts = words.split(" ")
    env = dict(
        os.environ,
        _SINGSCAN_COMPLETE="complete_bash",
        COMP_WORDS=words,
        COMP_CWORD=str(len(parts) - 1),
    )
    proc = subprocess.run([str(SINGSCAN)], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def test_commands_and_options_complete():
    assert {"check", "sweep", "servo-thresholds", "report"} <= set(complete("singscan "))
    assert complete("singscan servo-th") == ["servo-thresholds"]
    assert complete("singscan check --xacro") == ["--xacro-arg"]
    assert complete("singscan servo-thresholds ur5 --fo") == ["--format"]


def test_show_completion_script():
    proc = subprocess.run(
        [str(SINGSCAN), "--show-completion", "bash"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert "_SINGSCAN_COMPLETE=complete_bash" in proc.stdout
    assert "complete -o default -F _singscan_completion singscan" in proc.stdout
