"""``pm2e design``: its JSON, the best model written and mapped again, the report, bad input."""
from __future__ import annotations

import json

import pytest
from conftest import MODELS
from PIL import Image
from support import Case, assert_one_line, run

MECH_I = MODELS / "mechanism_I.urdf"
OVER = "x=0.15:0.21:4,y=0.12:0.17:3"
ARGS = ["--over", OVER, "--fixed", "rz=0"]


def test_the_written_model_mapped_again_gives_the_value_claimed(tmp_path):
    best, plot = tmp_path / "best.urdf", tmp_path / "conv.png"
    out = json.loads(run("design", MECH_I, "--vary", "leg*_p.rest=0.07:0.12", "--vary", "leg1_r1.origin.y=0.17:0.19",
                         *ARGS, "--objective", "min worst cond-trans", "--constraint", "worst kmin-trans >= 150",
                         "--starts", "2", "--out", best, "--plot", plot, "--json").stdout)
    assert set(out) >= {"objective", "parameters", "constraints", "start", "iterations", "evaluations", "status",
                        "written"}
    assert out["status"] == "optimal" and out["written"] == [str(best), str(plot)]
    assert out["objective"]["metric"] == "cond-trans" and out["objective"]["aggregate"] == "worst"
    assert out["objective"]["sense"] == "min" and out["start"]["parameters"]["leg*_p.rest"] == 0.092
    (c,) = out["constraints"]
    assert c["value"] >= 150 * (1 - 1e-6) and isinstance(c["active"], bool)
    again = json.loads(run("map", best, "--grid", OVER, "--fixed", "rz=0", "--metric", "cond-trans,kmin-trans",
                           "--json").stdout)
    assert again["reachable"] == 12
    assert again["metrics"]["cond-trans"]["max"] == pytest.approx(out["objective"]["value"], rel=1e-12)
    assert again["metrics"]["kmin-trans"]["min"] == pytest.approx(c["value"], rel=1e-12)
    # the file is the input with the changed values only
    before, after = MECH_I.read_text().splitlines(), best.read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after) if a != b]
    assert len(before) == len(after)
    assert all("rest=" in b or 'name="mechanism_I"' in b or "<origin" in b for _, b in changed), changed
    assert Image.open(plot).size[0] > 300


def test_the_report_holds_the_maps_before_and_after_and_the_convergence(tmp_path):
    rep = tmp_path / "rep"
    out = run("design", MECH_I, "--vary", "leg*_p.stiffness=50:300", *ARGS, "--objective", "max worst kmin-trans",
              "--starts", "1", "--report", rep).stdout
    assert "objective: max worst kmin-trans: " in out and "leg*_p.stiffness: 114.2 -> 300 N/m" in out
    names = sorted(p.name for p in rep.iterdir())
    assert names == [".pm2e-report", "after.png", "before.png", "convergence.png", "report.json", "report.md"]
    j = json.loads((rep / "report.json").read_text())
    assert j["parameters"]["leg*_p.stiffness"] == pytest.approx(300.0)
    assert "![before](before.png)" in (rep / "report.md").read_text()


def test_two_objectives_give_a_pareto_front(tmp_path):
    table, plot = tmp_path / "front.csv", tmp_path / "front.png"
    out = json.loads(run("design", MECH_I, "--vary", "leg1_p.stiffness=50:300", *ARGS, "--objective",
                         "max worst kmin-trans", "--objective", "min worst cond-trans", "--pareto-points", "3",
                         "--starts", "1", "--csv", table, "--plot", plot, "--json").stdout)
    assert out["written"] == [str(table), str(plot)] and Image.open(plot).size[0] > 300
    front = out["front"]
    assert len(front) == 3 and all(r["status"] == "optimal" for r in front)
    a = [r["objectives"]["max worst kmin-trans"] for r in front]
    b = [r["objectives"]["min worst cond-trans"] for r in front]
    assert a[0] >= a[1] - 1e-9 * abs(a[0]) >= a[2] - 2e-9 * abs(a[0])  # trading the first for the second
    assert b[0] >= b[-1]
    assert len(table.read_text().splitlines()) == 4


def _design(*extra, vary=("leg*_p.stiffness=50:300",), objective="max worst kmin-trans"):
    flags = [a for v in vary for a in ("--vary", v)]
    return lambda t: ["design", MECH_I, *flags, *ARGS, "--objective", objective, *extra]


CASES = [
    Case("--vary", "unknown parameter", _design(vary=("leg9_p.stiffness=1:2",)), 2,
         r"^pm2e: error: .*--vary: unknown parameter 'leg9_p.stiffness'"),
    Case("--vary", "LO >= HI", _design(vary=("leg1_p.stiffness=300:50",)), 2,
         r"^pm2e: error: --vary: 'leg1_p.stiffness=300:50': LO = 300 must be less than HI = 50$"),
    Case("--vary", "a parameter varied twice", _design(vary=("leg1_p.stiffness=50:300", "leg*_p.stiffness=50:300")),
         2, r"^pm2e: error: --vary: parameter 'leg1_p.stiffness' is varied twice$"),
    Case("--vary", "no HI", _design(vary=("leg1_p.stiffness=300",)), 2,
         r"^pm2e: error: --vary: 'leg1_p.stiffness=300' is not NAME=LO:HI$"),
    Case("--objective", "unknown metric", _design(objective="max worst kmin-tran"), 2,
         r"^pm2e: error: --metric: unknown metric 'kmin-tran' \(did you mean kmin-trans"),
    Case("--objective", "the wrong way", _design(objective="min worst kmin-trans"), 2,
         r"^pm2e: error: --objective: 'min worst kmin-trans': the worst kmin-trans is its least value"),
    Case("--constraint", "malformed", _design("--constraint", "kmin-trans > 3"), 2,
         r"^pm2e: error: --constraint: 'kmin-trans > 3' is not 'worst\|mean METRIC <=\|>= VALUE'"),
    Case("--starts", "zero", _design("--starts", "0"), 2, r"^pm2e: error: --starts: 0: give at least 1 start$"),
    Case("--out", "over the model", lambda t: _design("--out", str(MECH_I))(t), 2,
         r"^pm2e: error: .*mechanism_I.urdf: --out: is the model file"),
]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)


def test_a_constraint_no_design_meets_is_status_infeasible_and_writes_no_model(tmp_path, capfd):
    from support import pm2e
    best = tmp_path / "best.urdf"
    code, out, err = pm2e(capfd, "design", MECH_I, "--vary", "leg*_p.stiffness=50:300", *ARGS, "--objective",
                          "min mean kmax-trans", "--constraint", "worst kmin-trans >= 1e6", "--starts", "1",
                          "--out", best, "--json")
    assert code == 1 and len(err) == 1 and "status infeasible" in err[0]
    j = json.loads("\n".join(out))
    assert j["status"] == "infeasible" and j["written"] == [] and not best.exists()
    assert j["constraints"][0]["met"] is False


def test_ctrl_c_returns_the_best_design_so_far_marked_stopped(tmp_path):
    """SIGINT once the first of 3 starts is done: exit 130, the JSON of the best design of the starts run
    (status stopped, a start not run is null), and the best model written (it meets every constraint)."""
    from support import interrupt_on_progress
    best = tmp_path / "best.urdf"
    status, out, err = interrupt_on_progress(
        ["design", MECH_I, "--vary", "leg*_p.rest=0.06:0.12", "--vary", "leg1_r1.origin.y=0.17:0.19",
         "--over", "x=0.14:0.22:12,y=0.11:0.19:12", "--fixed", "rz=0", "--objective", "min worst cond-trans",
         "--starts", "3", "--out", best, "--json"], r"\| *1/3 \[")
    assert status == 130, (out, err)
    j = json.loads(out)
    assert j["status"] == "stopped" and j["starts"][0] is not None and j["starts"][-1] is None
    assert j["written"] == [str(best)] and j["objective"]["value"] <= j["start"]["objective"]
    assert "design interrupted" in err


def test_starts_on_dask_give_the_serial_answer():
    import distributed  # noqa: F401  (in the test extras: a missing one fails, not skips)
    from pm2e_pin.formats import load_design
    from pm2e_pin.studies.design import design
    d = load_design(MECH_I)
    args = (["leg1_p.stiffness=50:300", "leg2_p.rest=0.07:0.11"], OVER, "min worst cond-trans")
    serial = design(d, *args, fixed="rz=0", starts=2, progress=False)
    dask = design(d, *args, fixed="rz=0", starts=2, progress=False, workers=2)
    assert serial.status == dask.status == "optimal"
    # the same starts and analyses; the maps agree to round-off (not bit for bit, whichever process runs them)
    assert dask.x == pytest.approx(serial.x, rel=1e-9) and dask.objectives == pytest.approx(serial.objectives,
                                                                                             rel=1e-9)


def test_an_infeasible_start_is_reported_and_left_for_a_feasible_design():
    """The file's design misses the constraint (its worst kmin-trans is below 200 N/m): SLSQP leaves it
    for a design that meets it, and the output says the start was infeasible."""
    out = json.loads(run("design", MECH_I, "--vary", "leg*_p.stiffness=50:300", *ARGS, "--objective",
                         "min mean kmax-trans", "--constraint", "worst kmin-trans >= 200", "--starts", "1",
                         "--json").stdout)
    assert out["start"]["feasible"] is False and out["start"]["parameters"]["leg*_p.stiffness"] == 114.2
    assert out["status"] == "optimal" and out["constraints"][0]["active"]
    assert out["parameters"]["leg*_p.stiffness"] > 114.2


def test_an_mjcf_design_is_written_as_mjcf_and_maps_to_the_value_claimed(tmp_path):
    """An MJCF model: the design is the MJCF file with the joints' stiffness changed, and maps to the value claimed."""
    best = tmp_path / "best.xml"
    grid = ["--over", "z=0.25:0.27:2", "--no-structural"]
    out = json.loads(run("design", MODELS / "three_rps.mjcf.xml", "--vary", "leg*_p.stiffness=2000:8000", *grid,
                         "--objective", "min mean kmax-trans", "--constraint", "worst kmin-trans >= 300",
                         "--starts", "1", "--out", best, "--json").stdout)
    assert out["status"] == "optimal" and out["constraints"][0]["active"] and out["written"] == [str(best)]
    k = out["parameters"]["leg*_p.stiffness"]
    assert best.read_text().count(f'stiffness="{k!r}"') == 3 and "<mujoco" in best.read_text()
    again = json.loads(run("map", best, "--grid", "z=0.25:0.27:2", "--no-structural", "--metric",
                           "kmin-trans,kmax-trans", "--json").stdout)
    assert again["metrics"]["kmin-trans"]["min"] == pytest.approx(out["constraints"][0]["value"], rel=1e-12)
    assert again["metrics"]["kmax-trans"]["mean"] == pytest.approx(out["objective"]["value"], rel=1e-12)


def test_a_sidecar_design_is_written_as_a_sidecar_and_maps_to_the_value_claimed(tmp_path):
    """Gepetto's URDF + YAML with a sidecar: a changed origin writes the sidecar, the URDF and the YAML."""
    best = tmp_path / "best.pm2e.xml"
    grid = ["--over", "z=0.25:0.27:2", "--no-structural"]
    out = json.loads(run("design", MODELS / "three_rps_gepetto.pm2e.xml", "--vary", "leg*_p.stiffness=2000:8000",
                         "--vary", "leg1_r.origin.z=-0.002:0.002", *grid, "--objective", "max worst kmin-trans",
                         "--starts", "1", "--out", best, "--json").stdout)
    assert out["status"] == "optimal"
    assert out["written"] == [str(best), str(tmp_path / "best.urdf"), str(tmp_path / "best.yaml")]
    again = json.loads(run("map", best, "--grid", "z=0.25:0.27:2", "--no-structural", "--metric", "kmin-trans",
                           "--json").stdout)
    assert again["metrics"]["kmin-trans"]["min"] == pytest.approx(out["objective"]["value"], rel=1e-12)


XACRO = """<?xml version="1.0"?>
<robot name="x_mech_I" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="{urdf}"/>
</robot>
"""


def test_a_xacro_design_is_written_as_its_expanded_pm2e_urdf_and_says_so(tmp_path):
    model = tmp_path / "mech.urdf.xacro"
    model.write_text(XACRO.format(urdf=MECH_I))
    best = tmp_path / "best.urdf"
    args = ["design", model, "--vary", "leg*_p.stiffness=50:300", *ARGS, "--objective", "max worst kmin-trans",
            "--starts", "1", "--out", best]
    out = json.loads(run(*args, "--json").stdout)
    (note,) = [n for n in out["notes"] if "xacro" in n]
    assert note.startswith(f"{best}: the xacro model mech.urdf.xacro is written as its expanded pm2e URDF")
    assert "Exported by pm2e export" in best.read_text()
    assert f"note: {note}" in run(*args).stdout
    again = json.loads(run("map", best, "--grid", OVER, "--fixed", "rz=0", "--metric", "kmin-trans", "--json").stdout)
    assert again["metrics"]["kmin-trans"]["min"] == pytest.approx(out["objective"]["value"], rel=1e-12)


def test_a_design_its_format_cannot_carry_is_shown_before_the_one_line_error(tmp_path):
    """three_rps.mjcf.xml derives its connects' platform points from the drawing: a design that moves a leg's
    base cannot be written as that MJCF (formats/edit.py). The design found is printed all the same, then
    the error, exit 2, nothing written."""
    best = tmp_path / "best.xml"
    res = run("design", MODELS / "three_rps.mjcf.xml", "--vary", "leg1_r.origin.x=0.14:0.16", "--over",
              "z=0.25:0.27:2", "--no-structural", "--objective", "max worst kmin-trans", "--starts", "1",
              "--out", best, "--json", check=False)
    assert res.returncode == 2 and not best.exists()
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("pm2e: error: ") and "--out" in res.stderr
    out = json.loads(res.stdout)
    assert out["status"] == "optimal" and out["written"] == [] and "leg1_r.origin.x" in out["parameters"]
