"""`singscan report`: one self-contained HTML file, checked as text and in headless Chromium."""

from __future__ import annotations

import base64
import html
import json
import re
import shutil
import subprocess

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
WINDOW = (1280, 1400)
# Injected into a copy of the report (the report itself has no script): records
# load errors, console errors, how every image decoded and where the family table is.
PROBE = """<script>
window.__errors = [];
window.addEventListener('error',
  e => __errors.push(String(e.message || (e.target && e.target.tagName))), true);
const __ce = console.error; console.error = (...a) => { __errors.push(a.join(' ')); __ce(...a); };
window.addEventListener('load', () => {
  const t = document.getElementById('family-table');
  document.documentElement.setAttribute('data-check', JSON.stringify({
    errors: __errors,
    images: [...document.images].map(i => [i.complete, i.naturalWidth, i.naturalHeight]),
    table_top: t ? t.getBoundingClientRect().top : null,
    rows: t ? t.rows.length : 0}));
});
</script>"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The 2R report, made by the installed command."""
    from conftest import run_cli

    path = tmp_path_factory.mktemp("report") / "planar_2r.html"
    proc = run_cli("report", "--out", path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"wrote {path} (2 families")
    return path


def test_self_contained(report):
    text = report.read_text()
    assert text.startswith("<!DOCTYPE html>")
    # Nothing to fetch: every src/href is an embedded image or an anchor in the page.
    refs = re.findall(r'(?:src|href)="([^"]*)"', text)
    assert refs and all(r.startswith(("data:image/png;base64,", "#")) for r in refs)
    assert "<script" not in text and "http://" not in text and "https://" not in text
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    assert len(images) == 6  # three pictures (plane, workspace, posture) for each of two families
    for b64 in images:
        assert base64.b64decode(b64)[:8] == b"\x89PNG\r\n\x1a\n"


def test_family_catalogue_is_the_2r(report):
    text = html.unescape(report.read_text())
    table = text[
        text.index('id="family-table"') : text.index("</table>", text.index("family-table"))
    ]
    # θ2 = 0 (arm stretched, boundary) and θ2 = ±π (folded; equal links: interior).
    assert re.search(r"joint2 = 0\.000</a></td><td class=\"boundary\">boundary", table)
    assert re.search(r"joint2 = ±π</a></td><td class=\"interior\">interior", table)
    assert "singscan report --out" in text and "Lipschitz bound L</th><td>0.7071" in text


def test_one_limb_of_a_legged_robot(cli, tmp_path):
    # A quadruped needs --limb (the error says so): the report takes it.
    path = tmp_path / "a1.html"
    proc = cli("report", "a1", "--limb", "FL_foot", "--samples", "300", "--out", path)
    assert proc.returncode == 0, proc.stderr
    assert path.read_text().startswith("<!DOCTYPE html>")
    assert not [p for p in tmp_path.iterdir() if p != path]  # no temporary file left


def test_bad_out(cli):
    proc = cli("report", "--out", "report.pdf")
    assert proc.returncode == 2 and "--out must end in .html" in proc.stderr


def chromium(tmp_path, *args):
    profile = tmp_path / "profile"
    profile.mkdir(exist_ok=True)
    return subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=90,
    )


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")
def test_in_headless_chromium(report, tmp_path):
    probe = tmp_path / "probed.html"
    text = report.read_text()
    probe.write_text(text.replace("<head>", "<head>" + PROBE, 1))
    proc = chromium(
        tmp_path,
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        "--virtual-time-budget=5000",
        "--dump-dom",
        probe.as_uri(),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    found = re.search(r'data-check="([^"]*)"', proc.stdout)
    assert found, proc.stdout[:500]
    check = json.loads(html.unescape(found.group(1)))
    assert check["errors"] == []
    assert len(check["images"]) == 6  # plane, workspace and posture of each of two families
    assert all(done and w > 100 and h > 100 for done, w, h in check["images"])
    # The family table (header + two families) is on the first screen.
    assert check["rows"] == 3 and 0 < check["table_top"] < WINDOW[1] - 200

    # The report as shipped: no console message from the page, a screenshot.
    shot = tmp_path / "report.png"
    proc = chromium(
        tmp_path,
        "--enable-logging=stderr",
        "--v=0",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        f"--screenshot={shot}",
        report.as_uri(),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "CONSOLE" not in proc.stderr and "Uncaught" not in proc.stderr
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000


def test_aspects_section_only_when_asked(report, tmp_path):
    """``report --aspects`` adds the section; the 2R's det J = l1 l2 sin θ2 cuts its
    full-turn θ2 circle at 0 and π into 2 aspects (by hand)."""
    from conftest import run_cli

    assert 'id="aspects"' not in report.read_text(encoding="utf-8")
    path = tmp_path / "with_aspects.html"
    proc = run_cli("report", "--out", path, "--aspects", "--samples", "400")
    assert proc.returncode == 0, proc.stderr
    text = path.read_text(encoding="utf-8")
    assert re.search(r'<h2 id="aspects">Aspects \(2[,)]', text), text[-3000:]


def test_views_of_helpers_forked_before_the_sweep(monkeypatch):
    """``build_report`` forks its drawing helpers before it sweeps (they import
    matplotlib meanwhile): the views they draw are those of one process."""
    import numpy as np

    import singscan.report.html as html_report
    from singscan.engines.driver import run_sweep
    from singscan.engines.workers import start_method
    from singscan.kernels.backend import numba_module
    from singscan.model.loading import load_robot
    from singscan.report.drawers import Drawers
    from singscan.sampling.plan import make_plan

    if start_method() != "fork":
        pytest.skip("helpers need fork")
    robot = load_robot("planar_3r")
    with Drawers(robot, 2) as helpers:
        data = run_sweep(robot, make_plan(robot.limits, None, 4000, None, 0)).to_json()
        # This process now holds what the helpers do not (numba, when installed):
        # the pictures must not depend on it.
        numba_module()
        early = html_report.family_views(robot, data, helpers=helpers)
        assert helpers._helpers is not None  # the jobs went to the helpers
    monkeypatch.setattr(html_report, "cores", lambda: 1)
    alone = html_report.family_views(robot, data)
    for a, b in zip(early, alone, strict=True):
        assert (a.plane, a.workspace, a.posture) == (b.plane, b.workspace, b.posture)
        assert all(np.array_equal(x, y) for x, y in zip(a.examples, b.examples, strict=True))


def test_views_drawn_in_helpers_are_those_of_one_process(monkeypatch):
    """The pictures shared out among forked helpers, and the projections run in
    step, give the views one process drawing family by family gives: the same
    PNG bytes, examples and points (the 3R arm: four families)."""
    import numpy as np

    import singscan.report.html as html_report
    from singscan.classify.analysis import Settings, generic_rank
    from singscan.clearance.distance import project_to_singular
    from singscan.engines.driver import run_sweep
    from singscan.model.loading import load_robot
    from singscan.sampling.plan import make_plan

    robot = load_robot("planar_3r")
    data = run_sweep(robot, make_plan(robot.limits, None, 4000, None, 0)).to_json()
    assert len(data["families"]) >= 2
    shared = html_report.family_views(robot, data)
    monkeypatch.setattr(html_report, "cores", lambda: 1)
    alone = html_report.family_views(robot, data)
    for a, b in zip(shared, alone, strict=True):
        assert (a.plane, a.workspace, a.posture) == (b.plane, b.workspace, b.posture)
        assert a.posture.startswith(b"\x89PNG")
        assert all(np.array_equal(x, y) for x, y in zip(a.examples, b.examples, strict=True))
    # The projections in step are those of one call per start.
    s = Settings()
    rng = np.random.default_rng(3)
    starts = [robot.clip(rng.uniform(-3, 3, robot.n)) for _ in range(12)]
    together = html_report._projections(robot, starts, generic_rank(robot, s.tol), s.tol)
    assert sum(x is not None for x in together) >= 6
    for q, got in zip(starts, together, strict=True):
        one = project_to_singular(robot, q, s)
        assert (one is None and got is None) or np.array_equal(one, got)
