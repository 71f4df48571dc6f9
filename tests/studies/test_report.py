"""studies/report.py: the validation report folder written whole, its tables the report's own statistics
(to their printed precision), its JSON strict, no value that does not exist printed as a number."""
from __future__ import annotations

import json
import re

import pytest
from conftest import model_path

from support import markdown_rows

import pm2e_pin
from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import plots
from pm2e_pin.studies import report as R
from pm2e_pin.studies import simulation as S
from pm2e_pin.studies import validation as V

MODELS = ["none", "thesis", "exact"]
NON_FINITE = re.compile(r"\b(nan|inf|infinity)\b", re.I)


def _report(tmp_path, poses: str, displacements: str, models=MODELS):
    """Mechanism I's simulated data (the thesis loading term the truth, the default resolutions) validated."""
    mech = pm2e_pin.load_mechanism(model_path("mechanism_I.urdf"))
    sim = S.simulate(mech, S.parse_poses(mech, poses), S.parse_displacements(mech, displacements), "thesis",
                     S.parse_resolutions(None))
    M.write_measurements(tmp_path / "d.csv", mech, sim.rows, comments=sim.comments)
    return V.validate(mech, M.read_measurements(tmp_path / "d.csv", mech), models)


@pytest.fixture(scope="module")
def rep(tmp_path_factory):
    return _report(tmp_path_factory.mktemp("data"), "I-b,I-e", "x=5mm;y=-3mm;rz=0.1rad")


def _pct(cell: str) -> float:
    assert cell.endswith(" %"), cell
    return float(cell[:-2]) / 100


def _same_stats(cells: list[str], s) -> None:
    """A row of the table of normalised errors against BoxStats: to the printed 0.1 % (half a unit: 5e-4)."""
    n, median, q1, q3, notch, p_zero, median_abs = cells
    assert int(n) == s.n
    for cell, v in ((median, s.median), (q1, s.q1), (q3, s.q3), (median_abs, s.median_abs)):
        assert abs((_pct(cell) if cell.startswith(("+", "-")) else float(cell[:-2]) / 100) - v) <= 5e-4 + 1e-12
    lo, hi = notch.split(" .. ")
    assert abs(_pct(lo) - s.notch[0]) <= 5e-4 + 1e-12 and abs(_pct(hi) - s.notch[1]) <= 5e-4 + 1e-12
    assert float(p_zero) == pytest.approx(s.p_zero, rel=0.05)  # two significant digits


def test_the_markdown_tables_are_the_reports_statistics(rep):
    md = R.report_markdown(rep, {})
    rows = markdown_rows(md, "| model | n | median |")
    assert [r[0] for r in rows] == MODELS
    for r in rows:
        _same_stats(r[1:], rep.stats(r[0], "dof"))
    tests = markdown_rows(md, "| pool | a | b | p | p_abs |")
    assert [(t[0], t[1], t[2]) for t in tests] == [(t["pool"], t["a"], t["b"]) for t in rep.tests()]
    for cells, t in zip(tests, rep.tests()):
        for cell, p in zip(cells[3:], (t["p"], t["p_abs"])):
            assert float(cell.rstrip(" *")) == pytest.approx(p, rel=0.05)
            assert cell.endswith(" *") == (p < 0.05)
    assert f"- dof: {', '.join(rep.ranking()['dof'])}" in md.splitlines()
    r2 = rep.r2()
    for cells in markdown_rows(md, "| set |"):
        for m, cell in zip(MODELS, cells[1:]):
            got = re.fullmatch(r"(\S+) \(slope (\S+), n (\d+)\)", cell)
            want = r2[m][cells[0]]
            assert float(got[1]) == pytest.approx(want["r2"], abs=5e-4 + 1e-12)
            assert float(got[2]) == pytest.approx(want["slope"], abs=5e-3 + 1e-12) and int(got[3]) == want["n"]


def test_the_text_table_is_the_same_statistics(rep):
    lines = R.report_text(rep).splitlines()
    start = next(k for k, line in enumerate(lines) if line.split()[:3] == ["model", "n", "median"])
    for line, m in zip(lines[start + 1:start + 1 + len(MODELS)], MODELS):
        name, n, median, _, q1, _, q3, _, lo, _, _, hi, _, p, median_abs, _ = line.split()
        assert name == m
        _same_stats([n, median + " %", q1 + " %", q3 + " %", f"{lo} % .. {hi} %", p, median_abs + " %"],
                    rep.stats(m, "dof"))


def test_write_report_writes_every_file_of_the_folder(rep, tmp_path):
    names = R.write_report(tmp_path / "rep", rep)
    assert names == ["boxplot.png", "report.json", "report.md", "scatter.png"]
    folder = tmp_path / "rep"
    assert sorted(p.name for p in folder.iterdir()) == [".pm2e-report"] + names
    j = json.loads((folder / "report.json").read_text())
    assert (folder / "report.json").read_text() == R.report_json_text(rep)
    for m in MODELS:
        s = rep.stats(m, "dof")
        got = j["models"][m]["dof"]
        assert got["n"] == s.n
        for k in ("median", "q1", "q3", "median_abs", "p_zero"):
            assert got[k] == pytest.approx(getattr(s, k), rel=1e-15)
    md = (folder / "report.md").read_text()
    assert md == R.report_markdown(rep, {"Box plots of the normalised errors": "boxplot.png",
                                         "Predicted against measured": "scatter.png"})
    for png in ("boxplot.png", "scatter.png"):
        assert f"]({png})" in md and (folder / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_failure_while_writing_leaves_the_earlier_report_as_it_was(rep, tmp_path, monkeypatch):
    folder = tmp_path / "rep"
    R.write_report(folder, rep)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}

    def broken(*args):
        raise RuntimeError("a plot that fails")
    monkeypatch.setattr(plots, "scatter_plot", broken)
    with pytest.raises(RuntimeError, match="a plot that fails"):
        R.write_report(folder, _report(tmp_path, "I-a", "x=5mm"))
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv", "rep"]  # no temporary folder left


def test_a_folder_that_is_no_report_is_refused_and_left_alone(rep, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("my notes\n")
    with pytest.raises(pm2e_pin.Pm2eError, match="mine"):
        R.write_report(folder, rep)
    assert [p.name for p in folder.iterdir()] == ["notes.txt"] and (folder / "notes.txt").read_text() == "my notes\n"


def test_a_value_that_does_not_exist_is_printed_n_a_and_is_null_in_the_json(tmp_path):
    """One record: a trend through two points has no R^2 and the constrained pool no statistics."""
    one = _report(tmp_path, "I-b", "x=5mm", ["none", "thesis"])
    r2 = one.r2()
    assert all(v["r2"] is None and v["slope"] is None for m in r2 for v in r2[m].values())
    assert one.stats("thesis", "constrained").median is None
    text, md, js = R.report_text(one), R.report_markdown(one, {}), R.report_json_text(one)
    for printed in (text, md, js):
        assert not NON_FINITE.search(printed)
    assert "thesis n/a (slope n/a)" in text and "| n/a (slope n/a, n 2) |" in md
    j = json.loads(js)
    assert j["r2"]["thesis"]["force.dof"]["r2"] is None and j["models"]["thesis"]["constrained"]["median"] is None
    # the constrained pool has no errors: no table for it
    assert "constrained directions (Eqs." not in md and "along the degrees of freedom (Eqs." in md
