"""Backend choice of :mod:`singscan.kernels.backend`: the explicit ``backend=``
argument, ``$SINGSCAN_BACKEND`` when it is ``None``, auto without numba, and
``Settings.backend`` reaching the kernels from a sweep and the CLI's errors."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import singscan.kernels as kernels
from conftest import REPO, ROBOTS
from kernels_support import HAVE_NUMBA, TOL, shipped_robots
from singscan.classify.analysis import Settings
from singscan.engines.driver import run_sweep
from singscan.exceptions import OptionError
from singscan.kernels.backend import BACKENDS, resolve_backend
from singscan.sampling.plan import make_plan


def test_explicit_backend(monkeypatch):
    monkeypatch.setenv("SINGSCAN_BACKEND", "pinocchio")  # an explicit argument wins
    assert resolve_backend("numpy") == "numpy"
    assert resolve_backend("pinocchio") == "pinocchio"
    assert resolve_backend("auto") == ("numba" if HAVE_NUMBA else "numpy")
    assert set(BACKENDS) == {"auto", "numba", "numpy", "pinocchio"}


def test_bad_backend_names_the_parameter():
    robot = shipped_robots()["planar_2r"]
    Q = np.zeros((3, 2))
    message = "backend must be one of auto, numba, numpy, pinocchio"
    for call in (
        lambda: resolve_backend("fortran"),
        lambda: kernels.evaluate(robot, Q, 2, TOL, backend="fortran"),
        lambda: kernels.jacobians(robot, Q, backend="NumPy"),
        lambda: kernels.prepare(robot, backend=""),
        lambda: kernels.fast_measures(np.zeros((1, 2, 2)), 2, TOL, backend="fortran"),
    ):
        with pytest.raises(OptionError, match=message):
            call()


def test_none_reads_the_environment(monkeypatch):
    monkeypatch.setenv("SINGSCAN_BACKEND", "fortran")
    with pytest.raises(OptionError, match="SINGSCAN_BACKEND='fortran'"):
        resolve_backend()
    monkeypatch.setenv("SINGSCAN_BACKEND", " Pinocchio ")
    assert resolve_backend(None) == "pinocchio"
    monkeypatch.setenv("SINGSCAN_BACKEND", "numpy")
    assert resolve_backend() == "numpy"
    monkeypatch.setenv("SINGSCAN_BACKEND", "")
    assert resolve_backend() == ("numba" if HAVE_NUMBA else "numpy")
    monkeypatch.delenv("SINGSCAN_BACKEND")
    assert resolve_backend() == ("numba" if HAVE_NUMBA else "numpy")


def test_settings_backend_reaches_the_kernels(monkeypatch):
    monkeypatch.delenv("SINGSCAN_BACKEND", raising=False)
    robot = shipped_robots()["planar_2r"]
    plan = make_plan(robot.limits, "sobol", 256, None, 1)
    with pytest.raises(OptionError, match="backend must be one of"):
        run_sweep(robot, plan, Settings(backend="fortran"))
    run_sweep(robot, plan, Settings(backend="pinocchio"))  # the reference runs a sweep too


def test_cli_reports_a_bad_environment_backend_as_bad_input():
    env = dict(os.environ, SINGSCAN_BACKEND="fortran")
    out = subprocess.run(
        [sys.executable, "-m", "singscan.cli", "sweep", str(ROBOTS / "planar_2r.yaml")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=REPO,
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("error: SINGSCAN_BACKEND=")


def test_without_numba(tmp_path):
    """The default install: numba absent (import blocked) -> auto is numpy, numba
    asked for is a one-line MissingExtraError, results equal the reference."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from singscan import kernels\n"
        "from singscan.exceptions import MissingExtraError\n"
        "from singscan.model.loading import load_robot\n"
        f"r = load_robot({str(ROBOTS / 'ur5.yaml')!r})\n"
        "Q = r.sample(np.random.default_rng(0), 300)\n"
        "ref = kernels.evaluate_reference(r, Q, 6, 1e-6)\n"
        "for backend in (None, 'auto', 'numpy'):\n"
        "    assert kernels.resolve_backend(backend) == 'numpy', backend\n"
        "    b = kernels.evaluate(r, Q, 6, 1e-6, backend=backend)\n"
        "    assert (b.rank == ref.rank).all()\n"
        "    assert np.allclose(b.sigma_min, ref.sigma_min, rtol=1e-6, atol=0)\n"
        "try:\n"
        "    kernels.evaluate(r, Q, 6, 1e-6, backend='numba')\n"
        "except MissingExtraError as exc:\n"
        "    assert 'singscan[fast]' in str(exc), exc\n"
        "else:\n"
        "    raise AssertionError('numba backend without numba')\n"
        "print('ok')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "SINGSCAN_BACKEND"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_small_jobs_skip_numba_start_up(monkeypatch):
    from singscan.kernels.backend import NUMBA_MIN_SAMPLES, backend_for

    monkeypatch.delenv("SINGSCAN_BACKEND", raising=False)
    assert backend_for(None, 1000) == "numpy"
    assert backend_for("auto", NUMBA_MIN_SAMPLES - 1) == "numpy"
    assert backend_for("auto", NUMBA_MIN_SAMPLES) == ("numba" if HAVE_NUMBA else "numpy")
    assert backend_for("pinocchio", 10**7) == "pinocchio"
    if HAVE_NUMBA:
        assert backend_for("numba", 10) == "numba"  # an explicit choice is obeyed
    monkeypatch.setenv("SINGSCAN_BACKEND", "pinocchio")
    assert backend_for(None, 10) == "pinocchio"
    monkeypatch.delenv("SINGSCAN_BACKEND")
    if HAVE_NUMBA:
        kernels.backend.require_numba()  # loaded: a small evaluation may reuse it
        assert backend_for(None, 10, reuse_loaded=True) == "numba"
        assert backend_for(None, 10) == "numpy"  # a sweep's choice ignores what is loaded


def test_a_sweep_uses_one_backend_for_all_its_chunks(monkeypatch):
    robot = shipped_robots()["planar_2r"]
    seen = set()
    real = kernels.evaluate

    def spy(robot, Q, rg, tol, backend=None):
        seen.add(backend)
        return real(robot, Q, rg, tol, backend=backend)

    real_svd = kernels.singular_values

    def svd_spy(robot, Q, backend=None):
        seen.add(backend)
        return real_svd(robot, Q, backend)

    import singscan.singular_set.refinement
    import singscan.sweep.chunk

    monkeypatch.setattr(singscan.sweep.chunk, "evaluate", spy)
    # Refinement takes full SVDs (singscan.kernels.singular_values), with the same backend.
    monkeypatch.setattr(singscan.singular_set.refinement, "singular_values", svd_spy)
    run_sweep(robot, make_plan(robot.limits, "random", 3000, None, 0, chunk=1000))
    assert len(seen) == 1 and seen <= {"numpy", "numba"}
