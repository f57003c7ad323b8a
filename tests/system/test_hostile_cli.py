"""Hostile use of the CLI: lenient parsing, failed writes, signals, internal errors.

Each row is an input a new user (or an adversary) gave and what the CLI must
answer: one line on stderr and the documented exit code, never a traceback,
never a finished result thrown away, never an empty answer to Ctrl-C.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

import singscan.classify.analysis
import singscan.cli as cli
from conftest import REPO, SINGSCAN
from singscan.report.schema import validate


def one_line(proc_or_err: str, prefix: str, text: str) -> str:
    lines = proc_or_err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(prefix), proc_or_err
    assert text in lines[0], lines[0]
    return lines[0]


def _run_main(argv, capsys):
    """singscan's entry point in-process: (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    captured = capsys.readouterr()
    return info.value.code, captured.out, captured.err


# ---------------------------------------------------------------------------
# Lenient parsing that hid mistakes: each is now an error naming the flag.
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, text",
    [
        (["check", "--q", "0", "0", "--q", "1", "1"], "--q is given more than once"),
        (["check", "--q", "0", "0", "--tol", "1e-6", "--tol", "1e-3"], "--tol is given more"),
        (["check", "--q=0.3,,1"], "--q has an empty value"),
        (["check", "--q=0.3,1,"], "--q has an empty value"),
        (["check", "--q", "1_0", "0"], "'1_0' is not a number"),
        (["check", "--q", "\u0661", "0"], "is not a number"),  # Arabic-Indic one
        (["check", "--q", "0", "0", "--tol", "1_0"], "'1_0' is not a number"),
        (["check", "--q", "0", "0", "--kappa", "\u0661\u0660\u0660"], "is not a number"),
        (["sweep", "--seed", "1_0"], "'1_0' is not an integer"),
        (["check", "--q", "0", "0", "--margin-deg", "1_0"], "'1_0' is not a number"),
        (["servo-thresholds", "ur5", "--stop-deg", "1_0"], "'1_0' is not a number"),
        (["servo-thresholds", "ur5", "--quantile", "0_5"], "'0_5' is not a number"),
        # The limb the error asks for can be given.
        # A 3-joint leg: its 6 x 3 Jacobian never loses rank (Servo's κ = σ1/σ3 stays finite).
        (["servo-thresholds", "a1", "--limb", "FL_foot"], "no singular configuration of a1"),
        (["sweep", "--samples", "1_000"], "--samples must be a positive integer"),
        (["sweep", "--grid", "1_0"], "--grid must be a positive integer"),
        (["check", "--q", "0", "0", "--joints", ""], "--joints needs at least one value"),
        (["sweep", "--joints", ""], "--joints needs at least one value"),
        (
            ["sweep", "--method", "grid", "--samples", "100", "--grid", "5"],
            "--samples and --grid both set",
        ),
        (["sweep", "--samples", "100", "--grid", "5"], "--grid goes with --method grid"),
        (["check", "--q", "0", "0", "--gimbal-tol", "5"], "--gimbal-tol must be below 1"),
        (["check", "--q", "0", "0", "--gimbal-tol", "1"], "--gimbal-tol must be below 1"),
        (["schema", "singscan.check/2"], "this singscan ships singscan.check/1"),
        (["schema", "check/0"], "unknown schema"),
    ],
)
def test_lenient_input_is_an_error(args, text, capsys):
    code, out, err = _run_main(args, capsys)
    assert code == 2, (out, err)
    one_line(err, "error:", text)
    assert out == ""


def test_a_grid_that_cannot_have_the_samples_asked_for_says_what_it_ran(capsys):
    code, out, err = _run_main(["sweep", "--method", "grid", "--samples", "1", "--json"], capsys)
    assert code == 0, err
    # 2 joints: the nearest grid keeps both endpoints of each range, 2 x 2.
    one_line(err, "note:", "2×2 = 4 points")
    data = json.loads(out)
    assert data["summary"]["samples"] == 4
    validate(data)
    code, out, err = _run_main(["sweep", "--samples", "100", "--json"], capsys)
    assert code == 0 and err == ""  # 10 x 10: nothing to say


def test_the_versioned_schema_that_ships_is_printed(capsys):
    code, out, err = _run_main(["schema", "singscan.check/1"], capsys)
    assert code == 0 and json.loads(out)["title"] == "singscan.check/1"


# ---------------------------------------------------------------------------
# Outputs that cannot be written.
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "option, name, text",
    [
        ("--out", "existing.npz", "it is a directory"),
        ("--out", "/proc/x.npz", "no file can be created in /proc"),
        ("--plot", "/proc/x.png", "no file can be created in /proc"),
        ("--plot", "existing.npz/../nowhere/x.svg", "does not exist"),
    ],
)
def test_an_output_that_cannot_be_written_is_refused_before_the_sweep(
    tmp_path, option, name, text, capsys, monkeypatch
):
    import singscan.engines.driver

    def never(*args, **kwargs):
        raise AssertionError("the sweep ran")

    monkeypatch.setattr(singscan.engines.driver, "run_sweep", never)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "existing.npz").mkdir()
    code, out, err = _run_main(["sweep", "--grid", "3000", "--json", option, name], capsys)
    assert code == 2, err
    one_line(err, "error:", text)
    assert out == ""


def test_a_write_that_fails_at_the_end_keeps_the_report(tmp_path, monkeypatch, capsys):
    import singscan.report

    def full_disk(res, path):
        Path(path).write_bytes(b"half a file")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(singscan.report, "write_samples", full_disk)
    target = tmp_path / "s.npz"
    code, out, err = _run_main(["sweep", "--grid", "7", "--json", "--out", str(target)], capsys)
    assert code == 2
    one_line(err, "error:", f"cannot write {target}: No space left on device")
    data = json.loads(out)  # the finished sweep is still reported
    assert data["summary"]["samples"] == 49 and data["summary"]["partial"] is False
    validate(data)
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary


def test_an_interrupted_map_leaves_no_image(tmp_path, monkeypatch, capsys):
    from matplotlib.figure import Figure

    def interrupted(self, fname, **kwargs):
        Path(fname).write_bytes(b"\x89PNG half an image")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", interrupted)
    target = tmp_path / "m.png"
    code, out, err = _run_main(["plot", "--grid", "5", "--out", str(target)], capsys)
    assert code == 130
    one_line(err, "interrupted", "interrupted")
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_the_usual_mode(tmp_path, capsys):
    code, out, err = _run_main(["sweep", "--grid", "4", "--out", str(tmp_path / "s.csv")], capsys)
    assert code == 0, err
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "s.csv").stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["s.csv"]


@pytest.mark.parametrize("args", [["check", "--q", "0", "0", "--json"], ["robots"]])
def test_a_full_stdout_is_one_line(args):
    with open("/dev/full", "w") as full:
        proc = subprocess.run(
            [str(SINGSCAN), *args], stdout=full, stderr=subprocess.PIPE, text=True, timeout=60
        )
    assert proc.returncode == 2
    one_line(proc.stderr, "error:", "cannot write to the standard output: No space left")


def test_a_closed_pipe_is_one_line():
    reader, writer = os.pipe()
    os.close(reader)
    try:
        proc = subprocess.run(
            [str(SINGSCAN), "robots"], stdout=writer, stderr=subprocess.PIPE, text=True, timeout=60
        )
    finally:
        os.close(writer)
    assert proc.returncode == 2
    one_line(proc.stderr, "error:", "broken pipe")


# ---------------------------------------------------------------------------
# Internal errors: exit 3, one line; the traceback on request.
# ---------------------------------------------------------------------------
def test_a_bug_is_an_internal_error(monkeypatch, capsys):
    def bug(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(singscan.classify.analysis, "analyze", bug)
    monkeypatch.delenv("SINGSCAN_DEBUG", raising=False)
    code, out, err = _run_main(["check", "--q", "0", "0"], capsys)
    assert code == cli.INTERNAL_ERROR == 3
    line = one_line(err, "internal error:", "ZeroDivisionError: float division by zero")
    assert line.endswith("(run with SINGSCAN_DEBUG=1 for the traceback)")
    monkeypatch.setenv("SINGSCAN_DEBUG", "1")
    code, out, err = _run_main(["check", "--q", "0", "0"], capsys)
    assert code == 3
    assert "Traceback (most recent call last)" in err and "in bug" in err
    assert err.strip().splitlines()[-1].startswith("internal error:")


# ---------------------------------------------------------------------------
# Signals: Ctrl-C and SIGTERM at any time give the partial report or say so.
# ---------------------------------------------------------------------------
def _handlers_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM: singscan's main() installed its handlers."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def _has_children(pid: int) -> bool:
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, IndexError, ProcessLookupError):
            continue
        if int(fields[1]) == pid:
            return True
    return False


def _interrupt(signum: int, delay: float | None, results: list) -> None:
    """Run a long 2-worker sweep, signal its process group, record what it answered.

    delay: seconds after main() set its handlers; None: once the workers run.
    """
    proc = subprocess.Popen(
        [str(SINGSCAN), "sweep", "ur5", "--samples", "100000000", "--json", "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=str(REPO),
        start_new_session=True,  # its own process group, as a terminal's Ctrl-C reaches it
        # A background job's ignored SIGINT would be inherited and kept ignored.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 90
        ready = _handlers_installed if delay is not None else _has_children
        while not ready(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(delay or 0.3)
        os.killpg(proc.pid, signum)
        out, err = proc.communicate(timeout=120)
    except (
        BaseException
    ) as exc:  # a hang (or an early exit) is an answer too: recorded, not retried
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        results.append((signum, delay, f"{type(exc).__name__}: {exc}", out, err))
        return
    results.append((signum, delay, proc.returncode, out, err))


def test_interrupts_at_any_time_answer():
    runs = [(signal.SIGINT, d) for d in (0.0, 0.05, 0.2, 0.6)]
    runs += [(signal.SIGINT, None), (signal.SIGTERM, None), (signal.SIGTERM, 0.1)]
    results: list = []
    # Two at a time: the machine has two cores, and the interrupt races need load.
    for k in range(0, len(runs), 2):
        threads = [threading.Thread(target=_interrupt, args=(*r, results)) for r in runs[k : k + 2]]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert len(results) == len(runs)
    for signum, delay, code, out, err in results:
        where = f"{signal.Signals(signum).name} after {delay}: exit {code}, stderr {err!r}"
        assert code == 128 + signum, where
        assert "Traceback" not in err, where
        assert err.strip().splitlines()[-1] == "interrupted", where
        if delay is None:  # the sweep was running: what it covered is reported
            data = json.loads(out)
            assert data["summary"]["partial"] is True, where
            assert data["summary"]["samples"] < 100_000_000, where
            validate(data)
        elif out:
            data = json.loads(out)
            assert data["summary"]["partial"] is True, where
            validate(data)


@pytest.mark.parametrize("command", [["check", "--q", "0", "0"], ["info"]])
def test_an_interrupted_command_says_so(command, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(singscan.classify.analysis, "analyze", interrupted)
    monkeypatch.setattr(singscan.classify.analysis, "generic_rank", interrupted)
    code, out, err = _run_main(command, capsys)
    assert code == 130 and out == ""
    one_line(err, "interrupted", "interrupted")


# ---------------------------------------------------------------------------
# Ctrl-C while a finished sweep's families are classified, or after the report.
# ---------------------------------------------------------------------------
def _signal_self(signum: int) -> None:
    os.kill(os.getpid(), signum)
    for _ in range(200):  # the handler runs at a bytecode boundary of the main thread
        time.sleep(0.001)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("json_out", [True, False])
def test_an_interrupt_while_classifying_still_prints_the_report(
    signum, code, json_out, monkeypatch, capsys
):
    import singscan._util.signals as signals
    import singscan.singular_set.families
    import singscan.sweep.aggregation

    real_many = singscan.singular_set.families.classify_many
    real_families = singscan.sweep.aggregation.classify_families

    def interrupted_probe(*args, **kwargs):
        _signal_self(signum)  # the first interrupt: every sample is evaluated by now
        return real_many(*args, **kwargs)

    def second_signal(*args, **kwargs):
        if args[-1] == 0:  # the wrap-up after the interrupt: a repeat must not lose it
            _signal_self(signal.SIGINT)
        return real_families(*args, **kwargs)

    monkeypatch.setattr(singscan.singular_set.families, "classify_many", interrupted_probe)
    monkeypatch.setattr(singscan.sweep.aggregation, "classify_families", second_signal)
    monkeypatch.setattr(signals, "GRACE", 0.0)  # a repeat would be raised, not ignored
    argv = ["sweep", "robots/planar_2r.yaml", "--grid", "41"] + (["--json"] if json_out else [])
    monkeypatch.chdir(REPO)
    got, out, err = _run_main(argv, capsys)
    assert got == code
    assert err.strip().splitlines()[-1] == "interrupted"
    if json_out:
        data = json.loads(out)
        validate(data)
        sm = data["summary"]
        assert sm["samples"] == 41 * 41 and sm["partial"] is True
        assert sm["classification_cut"] is True and sm["classified_points"] == 0
        assert sm["counts"]["unclassified"] == sm["singular"] > 0
        assert {f["classification"] for f in data["families"]} == {"unclassified"}
    else:
        assert "[PARTIAL: interrupted]" in out
        assert "interrupted: families not classified" in " ".join(out.split())  # wrapped
        assert "unclassified" in out.split("classes", 1)[1].splitlines()[0]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_after_the_report_keeps_the_exit_code(signum):
    # The signal arrives once the report is out and the exit code decided, as the
    # interpreter shuts down: the run keeps its code, and says nothing more.
    code = (
        "import atexit, os, sys\n"
        f"atexit.register(os.kill, os.getpid(), {int(signum)})\n"
        "sys.argv = ['singscan', 'check', '--q', '0', '0', '--json', '--fail-on', 'singular']\n"
        "from singscan.cli import main\n"
        "main()\n"
    )
    proc = subprocess.run(
        [str(Path(SINGSCAN).parent / "python"), "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert proc.returncode == 1, proc.stderr  # --fail-on singular: the 2R at q = 0 is singular
    assert json.loads(proc.stdout)["rank"] == 1
    assert proc.stderr == ""
