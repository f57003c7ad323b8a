"""The wheel users install: built with ``python -m build`` (as .ci/run does), it holds
every shipped schema and robot spec and the PyPI metadata.  The truth is the source
tree's own list of files."""

from __future__ import annotations

import email
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import REPO

pytest.importorskip("build")
PACKAGE = REPO / "src" / "singscan"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", str(out), str(REPO)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    (path,) = out.glob("singscan-*.whl")
    return path


def test_wheel_holds_the_package_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for sub, pattern in (("schemas", "*.json"), ("robots", "*.yaml")):
        shipped = sorted(p.name for p in (PACKAGE / sub).glob(pattern))
        assert shipped, sub
        for name in shipped:
            assert f"singscan/{sub}/{name}" in names
    assert "singscan/py.typed" in names
    modules = {p.relative_to(PACKAGE.parent).as_posix() for p in PACKAGE.rglob("*.py")}
    assert modules <= names


def test_wheel_metadata(wheel):
    with zipfile.ZipFile(wheel) as z:
        (meta_name,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        meta = email.message_from_bytes(z.read(meta_name))
        entry = z.read(meta_name.replace("METADATA", "entry_points.txt")).decode()
    assert meta["License-Expression"] == "BSD-3-Clause"
    assert meta["Description-Content-Type"] == "text/markdown"
    assert len(meta.get_payload()) > 1000  # the README
    assert any(c.startswith("Topic :: Scientific/Engineering") for c in meta.get_all("Classifier"))
    assert meta.get_all("Project-URL")
    extras = set(meta.get_all("Provides-Extra"))
    assert {"plot", "ros", "test"} <= extras
    assert "singscan = singscan.cli:main" in entry
