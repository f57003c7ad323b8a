"""Maps: files of the requested size that show where the singular sets are.

The pixel checks read the written PNG back and locate the axes from
matplotlib's own layout (the axes box in pixels and its data limits), never
from what singscan says it drew: the θ2 = 0 row of the 2R joint map, the
circles r = 0.5 and r = 1.5 of the unequal 2R workspace, are computed here.
"""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
from matplotlib import colormaps  # noqa: E402
from matplotlib.image import imread  # noqa: E402

import singscan.plot.draw as plot  # noqa: E402
from singscan import load_robot  # noqa: E402
from singscan.cli import main  # noqa: E402
from singscan.engines.driver import run_sweep  # noqa: E402
from singscan.exceptions import MissingExtraError, SingscanError  # noqa: E402
from singscan.report import write_samples  # noqa: E402
from singscan.sampling.plan import make_plan  # noqa: E402
from singscan.sweep.result import SweepSettings  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
ROBOTS = REPO / "robots"
VIRIDIS = colormaps["viridis"](np.linspace(0.0, 1.0, 256))[:, :3]
#: Joint-map grid: coarse cells (≈ 11 px) so a row is well inside one cell.
GRID = 41


def sweep(robot, grid=None, method="grid", samples=None):
    res = run_sweep(
        robot,
        make_plan(robot.limits, method, samples, grid, 0),
        sweep=SweepSettings(keep_samples=True),
    )
    return res, plot.sweep_arrays(res)


@pytest.fixture(scope="module")
def r2():
    return load_robot(None)


@pytest.fixture(scope="module")
def r2_sweep(r2):
    return sweep(r2, [GRID])


@pytest.fixture(scope="module")
def unequal_data():
    # Fine grid: consecutive singular samples on r = 1.5 are ≈ 7 px apart.
    return sweep(load_robot(ROBOTS / "planar_2r_unequal.yaml"), [201])[1]


# -- pixel helpers --------------------------------------------------------------
def png_size(path: Path) -> tuple[int, int]:
    """Width and height from the PNG signature and IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    assert head[12:16] == b"IHDR"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def rgb(path: Path) -> np.ndarray:
    img = imread(str(path))
    return img[..., :3].astype(float)


def to_pixel(ax, x: float, y: float, height: int) -> tuple[int, int]:
    """Image (row, column) of data point (x, y): display pixels count from the
    bottom-left corner, image rows from the top."""
    px, py = ax.transData.transform((x, y))
    return int(round(height - py - 0.5)), int(round(px - 0.5))


def scale_position(colours: np.ndarray) -> np.ndarray:
    """Position on the viridis scale (0 = low end) of the nearest colour map entry,
    and +inf for colours that are not on the scale."""
    d = np.linalg.norm(colours[..., None, :] - VIRIDIS, axis=-1)
    t = np.argmin(d, axis=-1) / 255.0
    return np.where(d.min(axis=-1) < 0.03, t, np.inf)


def joint_row(img: np.ndarray, ax, theta2: float) -> np.ndarray:
    """The pixels of the heatmap along θ2 = theta2, spines excluded."""
    (x0, x1), H = ax.get_xlim(), img.shape[0]
    row, c0 = to_pixel(ax, x0, theta2, H)
    _, c1 = to_pixel(ax, x1, theta2, H)
    return img[row, c0 + 3 : c1 - 2]


# -- files ------------------------------------------------------------------------
def test_png_has_the_requested_size(r2_sweep, tmp_path):
    _, data = r2_sweep
    for size in ((720, 540), (1001, 333)):
        path = tmp_path / f"m{size[0]}.png"
        plot.plot_maps(data, path, size=size)
        assert png_size(path) == size
        assert rgb(path).shape[:2] == (size[1], size[0])


def test_dpi_scales_the_default_size(r2_sweep, tmp_path):
    _, data = r2_sweep
    plot.plot_maps(data, tmp_path / "a.png", kind="joint")
    plot.plot_maps(data, tmp_path / "b.png", kind="joint", dpi=150)
    (w, h), (w2, h2) = png_size(tmp_path / "a.png"), png_size(tmp_path / "b.png")
    assert (w2, h2) == (round(1.5 * w), round(1.5 * h))


def test_svg_is_xml_of_the_requested_size(r2_sweep, tmp_path):
    _, data = r2_sweep
    path = tmp_path / "m.svg"
    plot.plot_maps(data, path, size=(640, 480))
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    assert (root.get("width"), root.get("height")) == ("640px", "480px")
    _, _, vw, vh = (float(v) for v in root.get("viewBox").split())
    assert vw / vh == pytest.approx(640 / 480, rel=1e-3)
    # The heatmap and the sample clouds are embedded bitmaps, so the file stays small.
    assert any(True for _ in root.iter("{http://www.w3.org/2000/svg}image"))
    assert path.stat().st_size < 2_000_000


# -- the joint map shows the singular set -------------------------------------------
@pytest.mark.parametrize("metric", ["ratio", "manipulability", "condition"])
def test_2r_joint_map_is_dark_on_the_singular_lines(r2_sweep, tmp_path, metric):
    _, data = r2_sweep
    path = tmp_path / f"{metric}.png"
    fig = plot.plot_maps(data, path, kind="joint", metric=metric, size=(800, 600))
    img = rgb(path)
    ax = fig.axes[0]
    # The axes span the joint ranges exactly: rows are derived from them.
    assert ax.get_xlim() == pytest.approx((-math.pi, math.pi))
    assert ax.get_ylim() == pytest.approx((-math.pi, math.pi))
    cell = 2 * math.pi / (GRID - 1)
    for theta2 in (0.0, math.pi - cell / 4, -math.pi + cell / 4):  # θ2 = 0 and ±π
        t = scale_position(joint_row(img, ax, theta2))
        assert np.mean(t <= 0.02) > 0.6, (theta2, np.round(t[:40], 2))
    for theta2 in (math.pi / 2, -math.pi / 2 + 0.1):  # regular
        t = scale_position(joint_row(img, ax, theta2))
        assert np.mean(t <= 0.2) == 0.0 and np.all(np.isfinite(t)), theta2


def test_joint_map_marks_families_by_class_and_labels_axes(r2_sweep, tmp_path):
    _, data = r2_sweep
    path = tmp_path / "deg.png"
    fig = plot.plot_maps(data, path, kind="joint", deg=True, size=(800, 600))
    ax = fig.axes[0]
    assert ax.get_ylim() == pytest.approx((-180.0, 180.0))
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("joint1 (deg)", "joint2 (deg)")
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "joint2 = 0.000: boundary" in legend and "joint2 = ±π: interior" in legend
    assert fig.get_suptitle() == "planar-2r · frame ee · task x y"
    assert "sigma_{\\min}" in fig.axes[-1].get_ylabel()  # the colour bar
    # Boundary markers (red) sit on θ2 = 0, none on the regular θ2 = π/2 row.
    img = rgb(path)
    red = np.array(matplotlib.colors.to_rgb(plot.CLASS_COLOURS["boundary"]))

    def reds(theta2):
        return np.sum(np.linalg.norm(joint_row(img, ax, theta2) - red, axis=-1) < 0.15)

    assert reds(0.0) > 20 and reds(90.0) == 0
    assert (
        plot.plot_maps(data, tmp_path / "rad.png", kind="joint").axes[0].get_xlabel()
        == "joint1 (rad)"
    )


def test_random_samples_are_drawn_as_points(r2, tmp_path):
    _, data = sweep(r2, method="sobol", samples=2048)
    path = tmp_path / "sobol.png"
    fig = plot.plot_maps(data, path, kind="joint", size=(800, 600))
    img, ax = rgb(path), fig.axes[0]
    near = scale_position(joint_row(img, ax, 0.0))
    regular = scale_position(joint_row(img, ax, math.pi / 2))
    # Square markers about a sample apart: the θ2 = 0 row shows the darkest samples
    # beside it (|θ2| ≲ 0.05), the θ2 = π/2 row the best conditioned ones.
    assert np.median(near[np.isfinite(near)]) < 0.5
    assert np.median(regular[np.isfinite(regular)]) > 0.8


def test_gimbal_lock_is_outlined(tmp_path):
    # R = Rz(q1) Rx(π/2) Rz(q2): the ZYX pitch is -q2, gimbal lock at q2 = ±π/2.
    spec = tmp_path / "wrist.yaml"
    spec.write_text(
        "name: wrist\ntype: dh\ndh:\n  - {a: 0.0, alpha: 1.5707963267948966}\n"
        "  - {a: 1.0}\nlimits: [[-3.141592653589793, 3.141592653589793], "
        "[-3.141592653589793, 3.141592653589793]]\n"
    )
    _, data = sweep(load_robot(spec), [GRID])
    path = tmp_path / "g.png"
    fig = plot.plot_maps(data, path, kind="joint", size=(800, 600))
    img, ax = rgb(path), fig.axes[0]
    orange = np.array(matplotlib.colors.to_rgb(plot.GIMBAL_COLOUR))

    def share(theta2):
        return np.mean(np.linalg.norm(joint_row(img, ax, theta2) - orange, axis=-1) < 0.2)

    assert share(math.pi / 2) > 0.5 and share(-math.pi / 2) > 0.5
    assert share(math.pi / 4) == 0.0 and share(0.3) == 0.0
    assert any("gimbal lock" in t.get_text() for t in fig.legends[0].get_texts())


# -- the workspace map shows the boundary circles -------------------------------------
def test_unequal_2r_workspace_shows_both_circles(unequal_data, tmp_path):
    path = tmp_path / "ws.png"
    fig = plot.plot_maps(unequal_data, path, kind="workspace", size=(700, 700))
    img, ax = rgb(path), fig.axes[0]
    H = img.shape[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    red = np.array(matplotlib.colors.to_rgb(plot.CLASS_COLOURS["boundary"]))
    (x0, _), (y0, _) = ax.get_xlim(), ax.get_ylim()
    r_corner, c_corner = to_pixel(ax, x0, y0, H)
    background = img[r_corner - 4, c_corner + 4]  # an axes corner: nothing reaches it

    def window(x, y, k=2):
        r, c = to_pixel(ax, x, y, H)
        return img[r - k : r + k + 1, c - k : c + k + 1].reshape(-1, 3)

    def boundary_marker_near(x, y):
        return bool(np.any(np.linalg.norm(window(x, y) - red, axis=-1) < 0.15))

    def lowest_metric_near(x, y):
        t = scale_position(window(x, y, k=4))
        return float(t.min())

    angles = np.linspace(0, 2 * math.pi, 90, endpoint=False)
    for radius in (0.5, 1.5):
        # Both circles are drawn as boundary singular samples...
        hits = [boundary_marker_near(radius * math.cos(a), radius * math.sin(a)) for a in angles]
        assert np.mean(hits) > 0.95, radius
    # ... and the regular samples in between are neither marked nor dark.
    assert not any(boundary_marker_near(math.cos(a), math.sin(a)) for a in angles)
    assert min(lowest_metric_near(math.cos(a), math.sin(a)) for a in angles) > 0.5
    # Inside the inner circle nothing is reachable: the axes background shows.
    for radius in (0.0, 0.2, 0.35):
        for a in angles[::9]:
            w = window(radius * math.cos(a), radius * math.sin(a), k=1)
            assert np.allclose(w, background, atol=1e-6), (radius, a)
    assert not np.allclose(window(1.0, 0.0), background, atol=0.05)


def test_projections(tmp_path):
    # A spatial arm draws the three projections; planar positions give one panel.
    robot = load_robot(
        ROBOTS / "puma560_dh.yaml", joints=["joint2", "joint3"], limits=[[-math.pi, math.pi]] * 2
    )
    _, data = sweep(robot, [21])
    fig = plot.plot_maps(data, tmp_path / "p.png", kind="workspace", projection="all")
    assert [ax.get_xlabel() for ax in fig.axes[:3]] == ["x (m)", "x (m)", "y (m)"]
    assert plot.resolve_projection(None, np.c_[np.ones(5), np.arange(5), np.arange(5.0)]) == [
        (1, 2)
    ]
    assert plot.resolve_projection(None, np.random.default_rng(0).random((5, 3))) == [
        (0, 1),
        (0, 2),
        (1, 2),
    ]


# -- one data path: live sweep and saved file -------------------------------------------
def test_sweep_arrays_are_what_the_npz_holds(r2_sweep, tmp_path):
    res, data = r2_sweep
    path = tmp_path / "s.npz"
    write_samples(res, str(path))
    loaded = plot.load_arrays(path)
    assert sorted(loaded) == sorted(data)
    for key in data:
        assert np.array_equal(loaded[key], data[key]), key


def cli(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    captured = capsys.readouterr()
    return exc.value.code, captured.out, captured.err


def test_from_npz_round_trip(capsys, tmp_path):
    npz, live, saved = tmp_path / "s.npz", tmp_path / "live.png", tmp_path / "saved.png"
    code, _, err = cli(capsys, "sweep", "--grid", GRID, "--out", npz, "--plot", live, "--quiet")
    assert code == 0, err
    code, out, err = cli(capsys, "plot", "--from", npz, "--out", saved)
    assert code == 0, err
    assert out.strip().startswith(f"wrote {saved} (")
    assert png_size(live) == png_size(saved)
    assert np.array_equal(imread(str(live)), imread(str(saved)))


def test_cli_plot_for_a_chosen_joint_pair(capsys, tmp_path):
    out_file = tmp_path / "3r.svg"
    code, out, err = cli(
        capsys,
        "plot",
        ROBOTS / "planar_3r.yaml",
        "--joints",
        "joint2",
        "joint3",
        "--q",
        "30",
        "0",
        "0",
        "--deg",
        "--grid",
        "21",
        "--size",
        "900x400",
        "--out",
        out_file,
    )
    assert code == 0, err
    assert "joint, workspace xy" in out
    root = ET.parse(out_file).getroot()
    assert (root.get("width"), root.get("height")) == ("900px", "400px")


@pytest.mark.parametrize(
    "args, words",
    [
        (["plot", ROBOTS / "planar_3r.yaml", "--kind", "joint"], "--joints A B"),
        (["plot", ROBOTS / "planar_3r.yaml", "--kind", "both", "--joints", "joint1"], "--joints"),
        (["plot", "--out", "map.jpg"], ".png or .svg"),
        (["plot", "--metric", "speed"], "--metric"),
        (["plot", "--kind", "3d"], "--kind"),
        (["plot", "--projection", "xw"], "--projection"),
        (["plot", "--size", "80x60"], "--size"),
        (["plot", "--size", "big"], "--size"),
        (["plot", "--from", "sweep.csv"], "--from"),
        (["plot", "--from", "missing.npz"], "not found"),
        (["plot", ROBOTS / "planar_2r.yaml", "--from", "x.npz"], "give one or the other"),
        (["plot", "--out", "/nonexistent-singscan-dir/m.png"], "does not exist"),
        (["sweep", "--grid", "5", "--plot", "m.pdf"], ".png or .svg"),
    ],
)
def test_cli_errors_are_one_line(capsys, tmp_path, args, words):
    code, out, err = cli(capsys, *args)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and words in err, err


def test_from_rejects_other_files(capsys, tmp_path):
    bogus = tmp_path / "other.npz"
    np.savez(bogus, x=np.zeros(3))
    code, _, err = cli(capsys, "plot", "--from", bogus)
    assert code == 2 and "not a singscan sweep file" in err
    (tmp_path / "text.npz").write_text("not a zip\n")
    code, _, err = cli(capsys, "plot", "--from", tmp_path / "text.npz")
    assert code == 2 and "not a readable .npz file" in err


def test_default_file_is_named_after_the_robot(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(capsys, "plot", "--grid", "11", "--kind", "joint")
    assert code == 0, err
    assert out == "wrote planar-2r_map.png (700×580 px: joint)\n"
    assert png_size(tmp_path / "planar-2r_map.png") == (700, 580)


# -- matplotlib is optional ---------------------------------------------------------------
def test_require_matplotlib_without_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'singscan\[plot\]'"):
        plot.require_matplotlib()
    with pytest.raises(MissingExtraError):
        plot.render({})
    assert issubclass(MissingExtraError, SingscanError)  # the CLI's exit code 2


@pytest.mark.parametrize(
    "command, feature",
    [
        (["plot", "--out"], "singscan plot needs matplotlib"),
        (["sweep", "--grid", "5", "--plot"], "sweep --plot needs matplotlib"),
        (["report", "--out"], "singscan report (its pictures) needs matplotlib"),
        (["servo-thresholds", "--plot"], "servo-thresholds --plot needs matplotlib"),
    ],
)
def test_cli_without_matplotlib_exits_2(tmp_path, command, feature):
    # The error names the command's own feature, not another one's.
    target = tmp_path / ("m.html" if command[0] == "report" else "m.png")
    argv = command + [str(target)]
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        f"from singscan.cli import main\nmain({argv!r})"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "pip install 'singscan[plot]'" in lines[0]
    assert feature in lines[0]
    assert not target.exists()
