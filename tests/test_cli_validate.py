"""``pm2e validate``: the summary, the report directory and its JSON contract, bad input."""
from __future__ import annotations

import json

import pytest
from conftest import model_path
from support import run

MODEL = model_path("mechanism_III.urdf")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("v")
    run("simulate-measurements", MODEL, "--truth", "differential", "--noise", "resolution", "--seed", "1",
        "--poses", "III-a,III-b,III-c", "-o", d / "m3.csv")
    return d / "m3.csv"


def test_report_directory_and_json_contract(data, tmp_path):
    out = run("validate", MODEL, data, "--report", tmp_path / "rep", "--ignore", "rz")
    assert "report: " in out.stdout and "normalised errors along the degrees of freedom" in out.stdout
    files = sorted(p.name for p in (tmp_path / "rep").iterdir())
    assert files == [".pm2e-report", "boxplot.png", "report.json", "report.md", "scatter.png"]
    for png in ("boxplot.png", "scatter.png"):
        assert (tmp_path / "rep" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rep = json.loads((tmp_path / "rep/report.json").read_text())
    assert set(rep["models"]) == {"none", "thesis", "exact", "differential"}
    for m in rep["models"].values():
        for pool in ("dof", "constrained"):
            assert {"n", "median", "q1", "q3", "notch"} <= set(m[pool])
    dof = rep["models"]["thesis"]["dof"]
    assert dof["n"] > 0 and dof["q1"] <= dof["median"] <= dof["q3"] and dof["notch"][0] < dof["median"]
    assert rep["models"]["thesis"]["constrained"] == {"n": 0, "median": None, "q1": None, "q3": None,
                                                      "notch": None, "p_zero": None, "median_abs": None}
    assert len(rep["tests"]) == 6 and all({"a", "b", "pool", "p"} <= set(t) for t in rep["tests"])
    assert all(0 < t["p"] <= 1 for t in rep["tests"])
    assert rep["r2"]["differential"]["force.dof"]["r2"] > 0.9
    f = rep["filter"]
    assert f["elements"] == f["kept"] + f["removed"] + f["not_recorded"] + f["ignored"]
    assert f["thresholds"][0]["force"] == pytest.approx(f["k_p_min"] / 2000 + 2 / 100)
    md = (tmp_path / "rep/report.md").read_text()
    assert "**The data are synthetic**" in md and "![Box plots" in md and "![Predicted against measured]" in md
    # strict JSON: the same document on stdout
    assert json.loads(run("validate", MODEL, data, "--json", "--ignore", "rz").stdout)["filter"] == f


def test_a_failed_run_leaves_the_previous_report_whole(data, tmp_path):
    run("validate", MODEL, data, "--report", tmp_path / "rep")
    before = {p.name: p.read_bytes() for p in (tmp_path / "rep").iterdir()}
    bad = tmp_path / "bad.csv"
    bad.write_text(data.read_text().replace("eps_f [N]", "eps_f [N/m]"))
    out = run("validate", MODEL, bad, "--report", tmp_path / "rep", check=False)
    assert out.returncode == 2 and "unit 'N/m' is not a force unit" in out.stderr
    assert {p.name: p.read_bytes() for p in (tmp_path / "rep").iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "rep"]  # no temporary directory left


def test_power_and_frame_options(data):
    out = run("validate", MODEL, data, "--models", "none,thesis", "--power", "--draws", "20", "--ignore", "rz").stdout
    assert "power: records needed to tell two models apart" in out and "dof: none - thesis:" in out
    bad = run("validate", MODEL, data, "--models", "none,bogus", check=False)
    assert bad.returncode == 2 and "unknown model 'bogus'" in bad.stderr
    bad = run("validate", MODEL, data, "--ignore", "q", check=False)
    assert bad.returncode == 2 and "unknown axis 'q'" in bad.stderr
    ee = json.loads(run("validate", MODEL, data, "--frame", "ee", "--json").stdout)
    assert ee["frame"] == "ee"


def test_static_validation_command(tmp_path):
    run("simulate-measurements", model_path("mechanism_IV.urdf"), "--static", "--noise", "resolution", "-o",
        tmp_path / "s.csv")
    out = run("validate", model_path("mechanism_IV.urdf"), tmp_path / "s.csv", "--static", "--report",
              tmp_path / "rep")
    assert "static interaction wrenches (Sect. 5.7)" in out.stdout
    rep = json.loads((tmp_path / "rep/report.json").read_text())
    assert rep["kind"] == "static" and set(rep["models"]) == {"static"} and rep["tests"] == []
    assert set(rep["r2"]["static"]) == {"force.dof", "force.constrained", "moment.constrained"}
    both = run("validate", model_path("mechanism_IV.urdf"), tmp_path / "s.csv", "--static", "--models", "exact",
               check=False)
    assert both.returncode == 2 and "no --models, no --frame" in both.stderr
    wrong = run("validate", model_path("mechanism_IV.urdf"), tmp_path / "s.csv", check=False)
    assert wrong.returncode == 2 and "a static record (w.* columns, zero_pose): validate it with --static" in \
        wrong.stderr
