"""Start-up of the `singscan` command: what importing it costs, and Ctrl-C while it starts.

`import singscan` and `import singscan.cli` must not import the computing
stack (numpy, Pinocchio, numba, SciPy, matplotlib, Dask): `singscan --help`
is then quick, and the CLI's entry point installs its interrupt handlers
before anything heavy is loaded, so an interrupt at any time of the start-up
is the one line ``interrupted`` and exit 130 (143 for SIGTERM), not a traceback.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import SINGSCAN
from singscan.report.schema import validate

HEAVY = ("numpy", "pinocchio", "numba", "scipy", "matplotlib", "dask")
# The singscan modules that compute (each imports numpy or Pinocchio).
COMPUTING = ("analysis", "robot", "loading", "sweep", "report", "kernels", "classify", "plot")


def imported_by(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code``."""
    probe = f"{code}\nimport sys\nprint('\\n' + ' '.join(sorted(sys.modules)))"
    proc = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.rstrip().rsplit("\n", 1)[-1].split())


def heavy_in(modules: set[str]) -> list[str]:
    top = {m.split(".")[0] for m in modules}
    return sorted(top & set(HEAVY)) + sorted(
        m for m in modules if m.split(".")[:2] in [["singscan", c] for c in COMPUTING]
    )


@pytest.mark.parametrize("code", ["import singscan", "import singscan.cli"])
def test_importing_the_package_or_the_cli_loads_no_computing_module(code):
    modules = imported_by(code)
    assert heavy_in(modules) == []
    assert "typer" not in modules  # the entry point's handlers come before Typer


@pytest.mark.parametrize("args", [["--help"], ["check", "--help"], ["--version"]])
def test_help_loads_only_typer_and_the_cli(args):
    modules = imported_by(
        f"from singscan.cli import main\ntry:\n    main({args!r})\nexcept SystemExit:\n    pass"
    )
    assert "typer" in modules
    assert heavy_in(modules) == []


def test_the_public_names_are_there_on_first_use():
    import singscan.classify.analysis

    for name in singscan.__all__:
        assert getattr(singscan, name) is not None, name
        assert name in dir(singscan)
    assert singscan.analyze is singscan.classify.analysis.analyze
    assert singscan.__version__ == singscan.version.__version__
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        singscan.nothing_here  # noqa: B018


# ---------------------------------------------------------------------------
# Ctrl-C while the command starts.
# ---------------------------------------------------------------------------
def caught(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has a handler for ``signum`` (SIGTERM: singscan's)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    mask = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(mask.split()[1], 16) & (1 << (signum - 1)))


def mapped_libraries(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/maps").read_text()
    except FileNotFoundError:
        return ""


def start_sweep() -> subprocess.Popen:
    return subprocess.Popen(
        [str(SINGSCAN), "sweep", "ur5", "--samples", "10000000", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A background job's ignored SIGINT would be inherited and kept ignored.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def assert_interrupted(proc: subprocess.Popen, signum: int, where: str) -> None:
    out, err = proc.communicate(timeout=120)
    where = f"{where}: exit {proc.returncode}, stderr {err!r}"
    assert proc.returncode == 128 + signum, where
    assert "Traceback" not in err, where
    assert err.strip().splitlines()[-1] == "interrupted", where
    if out:  # the sweep had started: what it covered
        data = json.loads(out)
        assert data["summary"]["partial"] is True, where
        validate(data)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_the_handlers_come_before_anything_heavy(signum):
    proc = start_sweep()
    deadline = time.monotonic() + 60
    while not caught(proc.pid, signal.SIGTERM) and proc.poll() is None:
        assert time.monotonic() < deadline, "the handlers were never installed"
        time.sleep(0.001)
    # The command still has Typer and its options to import before numpy.
    libraries = mapped_libraries(proc.pid)
    proc.send_signal(signum)
    assert "numpy" not in libraries and "pinocchio" not in libraries
    assert_interrupted(proc, signum, "right after the handlers")


def test_ctrl_c_at_any_time_of_the_start_up_says_interrupted():
    answered = 0
    for delay in (0.02, 0.05, 0.1, 0.2, 0.4, 1.0):
        proc = start_sweep()
        time.sleep(delay)
        # Before main() installed its handlers the signal meets the interpreter's
        # own start-up (site, the console script): not singscan's to answer.
        ours = caught(proc.pid, signal.SIGTERM)
        proc.send_signal(signal.SIGINT)
        if ours:
            assert_interrupted(proc, signal.SIGINT, f"SIGINT after {delay} s")
            answered += 1
        else:
            proc.communicate(timeout=120)
    # At least the later signals must have met singscan's handlers.
    assert answered > 0
