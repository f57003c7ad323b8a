"""Interrupted runs never leave a file that looks complete (issue 24, defect 1).

* ``report``: an interrupted sweep makes no page (it used to write a complete
  looking one, every family "unclassified", and say ``wrote r.html``);
* ``sweep --out FILE.npz|csv``, ``--plot FILE`` and ``plot --out FILE``: what
  was covered goes to ``FILE.partial.EXT`` (the ``.npz`` also says ``partial``
  inside), never under the name asked for;
* a shard part keeps its name and says ``"partial": true`` (merge refuses it).

The interrupt is a ``KeyboardInterrupt`` raised by the chunk evaluation itself
after ``CUT`` chunks (what the signal handler raises on Ctrl-C), in-process and
deterministic; the exit code is then the interrupt's, 130."""

from __future__ import annotations

import json

import pytest

import singscan.sweep.chunk as sweep_module
import singscan.sweep.tasks as tasks_module
from singscan.cli import main
from singscan.sweep.samples_file import load_arrays

#: Chunks evaluated before the interrupt.
CUT = 2
#: 2R arm on a 300 x 300 grid: 90 000 samples in 6 chunks of 16 384.
GRID = ["planar_2r", "--grid", "300"]
TOTAL, CHUNK = 90_000, 16_384


@pytest.fixture
def interrupt_after_cut(monkeypatch):
    real = sweep_module.run_chunk
    calls = []

    def run_chunk(*args, **kwargs):
        if len(calls) >= CUT:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(sweep_module, "run_chunk", run_chunk)
    # Engine runs (shards) evaluate chunks through singscan.sweep.tasks' own reference.
    monkeypatch.setattr(tasks_module, "run_chunk", run_chunk)


def run(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def test_interrupted_report_writes_no_page(capsys, tmp_path, interrupt_after_cut):
    page = tmp_path / "r.html"
    code, out, err = run(capsys, "report", *GRID[:1], "--samples", TOTAL, "--out", page)
    assert code == 130, err
    assert "wrote" not in out and out == ""
    assert not page.exists() and list(tmp_path.iterdir()) == []
    assert "r.html is not written" in err and err.endswith("interrupted\n")


def test_interrupted_report_keeps_the_previous_page(capsys, tmp_path, interrupt_after_cut):
    page = tmp_path / "r.html"
    page.write_text("the last whole report")
    code, _, _ = run(capsys, "report", *GRID[:1], "--samples", TOTAL, "--out", page)
    assert code == 130 and page.read_text() == "the last whole report"


def test_interrupt_while_the_page_is_drawn_writes_no_page(capsys, tmp_path, monkeypatch):
    import singscan.report.html as html_report

    def drawing(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(html_report, "family_views", drawing)
    page = tmp_path / "r.html"
    code, out, err = run(capsys, "report", "planar_2r", "--samples", "4000", "--out", page)
    assert code == 130 and out == "" and not page.exists(), err


def test_build_report_of_an_interrupted_sweep_raises(interrupt_after_cut):
    from singscan.model.loading import load_robot
    from singscan.report.html import build_report

    with pytest.raises(KeyboardInterrupt):
        build_report(load_robot("planar_2r"), samples=TOTAL)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_interrupted_sweep_out_goes_to_a_partial_name(
    capsys, tmp_path, interrupt_after_cut, suffix
):
    asked = tmp_path / f"s{suffix}"
    code, out, err = run(capsys, "sweep", *GRID, "--out", asked, "--json")
    assert code == 130, err
    assert json.loads(out)["summary"]["partial"] is True
    written = tmp_path / f"s.partial{suffix}"
    assert not asked.exists() and written.is_file()
    assert f"wrote {written}" in err and f"{asked} is not written" in err
    assert f"{CUT * CHUNK:,} of {TOTAL:,} samples" in err
    if suffix == ".npz":
        data = load_arrays(written)
        assert bool(data["partial"]) and int(data["samples_planned"]) == TOTAL
        assert len(data["q"]) == CUT * CHUNK
    else:
        rows = written.read_text().splitlines()
        assert len(rows) == 1 + CUT * CHUNK  # header and the covered samples


def test_whole_sweep_out_says_it_is_whole(capsys, tmp_path):
    asked = tmp_path / "s.npz"
    code, _, err = run(capsys, "sweep", "planar_2r", "--grid", "40", "--out", asked)
    assert code == 0, err
    data = load_arrays(asked)
    assert not bool(data["partial"]) and int(data["samples_planned"]) == len(data["q"]) == 1600


def test_interrupted_sweep_plot_goes_to_a_partial_name(capsys, tmp_path, interrupt_after_cut):
    pytest.importorskip("matplotlib")
    asked = tmp_path / "m.png"
    code, _, err = run(capsys, "sweep", *GRID, "--plot", asked)
    assert code == 130, err
    assert not asked.exists() and (tmp_path / "m.partial.png").is_file()
    assert "m.png is not written" in err


def test_interrupted_plot_goes_to_a_partial_name(capsys, tmp_path, interrupt_after_cut):
    pytest.importorskip("matplotlib")
    asked = tmp_path / "m.png"
    code, out, err = run(capsys, "plot", *GRID, "--out", asked)
    assert code == 130, err
    assert not asked.exists() and (tmp_path / "m.partial.png").is_file()
    assert "m.partial.png" in out and "m.png is not written" in err


def test_interrupted_shard_part_says_partial_and_merge_refuses_it(
    capsys, tmp_path, interrupt_after_cut
):
    part = tmp_path / "p0.json"
    code, _, err = run(capsys, "sweep", *GRID, "--shard", "0/2", "--out", part)
    assert code == 130, err
    obj = json.loads(part.read_text())
    assert obj["partial"] is True and len(obj["tally"]["chunks"]) < 3
    code, _, err = run(capsys, "merge", part, part)
    assert code == 2 and err.count("\n") == 1
