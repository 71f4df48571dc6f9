"""studies/design_plots.py: the convergence plot draws each start's SLSQP history and the answer, the
Pareto plot and table the front's rows, the report folder the result's numbers (the figures read
through their matplotlib artists, not their pixels)."""
from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin as pm
from pm2e_pin.formats import load_design
from pm2e_pin.studies import design_plots as DP
from pm2e_pin.studies.design import make_problem
from pm2e_pin.studies.pareto import pareto

OVER, FIXED = "x=0.15:0.21:3,y=0.12:0.17:2", "rz=0"
VARY = "leg*_p.stiffness=20:600"


@pytest.fixture(scope="module")
def result():
    """Mechanism I's springs, the least mean kmax-trans with worst kmin-trans >= 300 N/m: the file's design
    (114.2 N/m springs, too soft) is infeasible, every start ends feasible."""
    mech = pm.load_mechanism(MODELS / "mechanism_I.urdf")
    return mech, pm.design(mech, vary=[VARY], over=OVER, fixed=FIXED, objective="min mean kmax-trans",
                           constraints=["worst kmin-trans >= 300"], starts=2, progress=False)


@pytest.fixture(scope="module")
def front():
    problem = make_problem(load_design(MODELS / "mechanism_I.urdf"), [VARY], "x=0.15:0.21:2,y=0.12:0.17:2",
                           ["max worst kmin-trans", "min mean kmax-trans"], fixed=FIXED)
    return pareto(problem, points=3, starts=1, progress=False)


def test_the_convergence_plot_draws_each_starts_history(result, drawn, tmp_path):
    mech, r = result
    assert r.status == "optimal" and all(s is not None and len(s.history) >= 2 for s in r.starts)
    DP.plot_convergence(r, str(tmp_path / "c.png"), mech.name)
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
    (fig,) = drawn
    (ax,) = fig.axes
    lines = ax.get_lines()
    for k, s in enumerate(r.starts):
        values = np.array([h[0] for h in s.history])
        feasible = np.array([h[1] == 0 for h in s.history])
        assert feasible[-1] and (k or not feasible[0])  # the premise: the file's design is infeasible
        path, ok, bad = lines[3 * k:3 * k + 3]
        assert path.get_label().startswith(f"start {k + 1}")
        np.testing.assert_array_equal(path.get_xdata(), np.arange(len(values)))
        np.testing.assert_allclose(path.get_ydata(), values, rtol=1e-15)
        np.testing.assert_allclose(ok.get_ydata(), values[feasible], rtol=1e-15)
        np.testing.assert_array_equal(ok.get_xdata(), np.flatnonzero(feasible))
        np.testing.assert_array_equal(bad.get_xdata(), np.flatnonzero(~feasible))
        assert (ok.get_marker(), bad.get_marker()) == ("o", "x")
    answer = lines[-1]
    assert answer.get_label() == "answer (optimal)"
    np.testing.assert_allclose(answer.get_ydata(), [r.objectives[0]] * 2, rtol=1e-15)
    assert ax.get_xlabel() == "SLSQP iteration" and ax.get_ylabel() == "mean kmax-trans (N/m)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == \
        ["start 1 (the file's design)", "start 2", "answer (optimal)"]


def test_the_report_folder_holds_the_results_numbers(result, drawn, tmp_path):
    mech, r = result
    names = DP.write_report(str(tmp_path / "rep"), r, mech, load_design(MODELS / "mechanism_I.urdf"), "pm2e design")
    assert names == ["after.png", "before.png", "convergence.png", "report.json", "report.md"]
    j = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert j["parameters"]["leg*_p.stiffness"] == pytest.approx(r.parameters["leg*_p.stiffness"], rel=1e-15)
    assert j["objective"]["value"] == pytest.approx(r.objectives[0], rel=1e-15)
    md = (tmp_path / "rep" / "report.md").read_text()
    assert md == DP.report_markdown(j, {"before": "before.png", "after": "after.png",
                                        "convergence": "convergence.png"}, mech.name)
    row = next(line for line in md.splitlines() if line.startswith("| `leg*_p.stiffness`"))
    assert row == f"| `leg*_p.stiffness` | N/m | {114.2:.6g} | {r.parameters['leg*_p.stiffness']:.6g} |"
    # the maps before and after: the metrics of the file's design and of the answer, on the problem's grid
    before, after = drawn[0], drawn[1]
    for fig, x in ((before, r.start_x), (after, r.x)):
        d = r.problem.design.mechanism(r.problem.assignments(x))
        m = pm.stiffness_map(d, r.problem.make_grid(d), metrics=list(r.problem.metric_names), progress=False)
        meshes = [c for ax in fig.axes if ax.get_xlabel() == "x (m)" for c in ax.collections
                  if type(c).__name__ == "QuadMesh"]  # not the colour bars
        assert [ax.get_ylabel() for ax in fig.axes if ax.get_xlabel() == "x (m)"] == ["y (m)"] * 2
        assert len(meshes) == len(r.problem.metric_names)
        for mesh, name in zip(meshes, r.problem.metric_names):
            np.testing.assert_allclose(mesh.get_array().reshape(2, 3), m.metrics[name].reshape(3, 2).T, rtol=1e-12)


def test_the_pareto_plot_and_table_are_the_fronts_rows(front, drawn, tmp_path):
    rows = front.rows()
    f1, f2 = (g.text for g in front.problem.objectives)
    DP.plot_front(front, str(tmp_path / "front.png"), "mechanism_I")
    (ax,) = drawn[0].axes
    (line,) = ax.get_lines()
    np.testing.assert_allclose(line.get_xdata(), [r["objectives"][f2] for r in rows], rtol=1e-15)
    np.testing.assert_allclose(line.get_ydata(), [r["objectives"][f1] for r in rows], rtol=1e-15)
    assert (ax.get_xlabel(), ax.get_ylabel()) == (f"{f2} (N/m)", f"{f1} (N/m)")
    DP.write_front_csv(front, str(tmp_path / "front.csv"))
    table = list(csv.reader(io.StringIO((tmp_path / "front.csv").read_text())))
    assert table[0] == [f1, f2, "leg*_p.stiffness", "status"] and len(table) == len(rows) + 1
    for got, r in zip(table[1:], rows):
        assert float(got[0]) == r["objectives"][f1] and float(got[1]) == r["objectives"][f2]  # repr: round trip
        assert float(got[2]) == r["parameters"]["leg*_p.stiffness"] and got[3] == r["status"]
