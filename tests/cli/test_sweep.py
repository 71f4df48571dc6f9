"""``pm2e sweep`` and ``--set``: designs of a model, their table, plot and best design."""
from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from conftest import MODELS
from PIL import Image
from support import copy_model, interrupt_on_progress, run, set_joint_stiffness

import pm2e_pin
from pm2e_pin.formats import load_design
from pm2e_pin.studies import map_plots as plots
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.sweeps import design_sweep


def test_set_on_stiffness_is_the_edited_model_file(tmp_path):
    model = copy_model(tmp_path, with_expectations=False)
    k = set_joint_stiffness(model, "leg2_p", 1.5)
    edited = json.loads(run("stiffness", model, "--pose", "I-d", "--json").stdout)
    changed = json.loads(run("stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-d", "--set",
                             f"leg2_p.stiffness={k!r}", "--json").stdout)
    assert changed["K"] == edited["K"] and changed["wrench"] == edited["wrench"]


def test_a_sweep_reports_worst_and_mean_per_design_and_the_best(tmp_path):
    table, plot = tmp_path / "s.csv", tmp_path / "s.png"
    out = run("sweep", MODELS / "mechanism_I.urdf", "--vary", "leg*_p.stiffness=100:400:4", "--over",
              "x=0.15:0.21:4,y=0.12:0.17:3", "--fixed", "rz=0", "--metric", "kmin-trans,cond", "--csv", table,
              "--plot", plot).stdout
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    assert list(rows[0]) == ["leg*_p.stiffness", "worst:kmin-trans", "mean:kmin-trans", "worst:cond", "mean:cond",
                             "reachable", "points", "reason"]
    assert [float(r["leg*_p.stiffness"]) for r in rows] == [100, 200, 300, 400]
    # every spring scaled by s: tau = -k (q - q0) and K_q scale with it, so both terms of K do (the joints
    # depend on the pose only): kmin scales with s and the condition number stays
    worst = [float(r["worst:kmin-trans"]) for r in rows]
    assert worst == pytest.approx([worst[0] * s for s in (1, 2, 3, 4)], rel=1e-9)
    assert [float(r["worst:cond"]) for r in rows] == pytest.approx([float(rows[0]["worst:cond"])] * 4, rel=1e-9)
    assert "best design" in out and "leg*_p.stiffness=400" in out
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf", overrides=[("leg*_p.stiffness", 200.0)])
    m = stiffness_map(mech, make_grid(mech, "x=0.15:0.21:4,y=0.12:0.17:3", "rz=0"), metrics=["kmin-trans"],
                      progress=False)
    assert float(rows[1]["worst:kmin-trans"]) == pytest.approx(np.nanmin(m["kmin-trans"]), rel=1e-9)
    assert float(rows[1]["mean:kmin-trans"]) == pytest.approx(np.nanmean(m["kmin-trans"]), rel=1e-9)
    image = Image.open(plot)
    assert image.size == plots.figure_size(1, 1) and np.asarray(image.convert("L")).std() > 20


def test_a_two_parameter_sweep_with_dimensions_on_dask(tmp_path):
    import distributed  # noqa: F401  (in the test extras: a missing one fails, not skips)
    design = load_design(MODELS / "mechanism_I.urdf")
    args = (["leg1_r1.origin.y=0.175:0.185:2", "leg2_p.stiffness=100:200:2"], "x=0.16:0.2:3,y=0.13:0.16:2",
            ["kmin-trans", "compliance-along=fy"])
    serial = design_sweep(design, *args, fixed="rz=0", progress=False)
    dask = design_sweep(design, *args, fixed="rz=0", progress=False, workers=2)
    assert len(serial) == 4 and serial.best is not None
    for name in serial.metric_names:
        assert np.array_equal(serial.worst[name], dask.worst[name]) and np.array_equal(serial.mean[name],
                                                                                        dask.mean[name])
    plot = tmp_path / "s.png"
    plots.plot_sweep(serial, str(plot), "mechanism_I")
    assert Image.open(plot).size == plots.figure_size(1, 1)


def test_the_parameters_are_listed_with_values_and_units():
    out = run("sweep", MODELS / "mechanism_IV.urdf", "--parameters").stdout
    assert "leg1_flexure.t = 0.002 m" in out and "loop12_link_beam.E = 1.95e+09 Pa" in out
    assert "leg1_r2.rest = 4.71239 rad" in out and "leg1_r1.origin.x =" in out


def test_ctrl_c_stops_the_sweep_and_writes_the_designs_done_marked_partial(tmp_path):
    """SIGINT once the first design is done: the sweep stops (no design after the one it cut), writes
    the designs mapped whole, marks the others and the outputs partial, and exits 130. A design whose
    map was cut short is never written as if it were done (it would show fewer reachable poses)."""
    table, npz = tmp_path / "s.csv", tmp_path / "s.npz"
    D = 6  # designs of 1600 poses of the exact route each: the signal comes during design 2's map
    status, out, err = interrupt_on_progress(
        ["sweep", MODELS / "mechanism_I.urdf", "--vary", f"leg*_p.stiffness=100:400:{D}", "--over",
         "x=0.12:0.24:40,y=0.10:0.20:40", "--fixed", "rz=0", "--metric", "kmin-trans", "--loading", "exact",
         "--csv", table, "--out", npz], rf"\| *[1-9]\d*/{D} \[")
    assert status == 130, (out, err)
    assert "sweep interrupted" in err and "marked partial" in err
    assert "partial: interrupted after" in out
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    assert len(rows) == D
    done = [r["reason"] != "not computed (interrupted)" for r in rows]
    assert 0 < sum(done) < D and done == sorted(done, reverse=True)  # the designs done, then none
    for r, whole in zip(rows, done):
        if whole:  # every pose of this grid is reachable
            assert r["reachable"] == r["points"] == "1600" and r["reason"] == "" and float(r["worst:kmin-trans"]) > 0
        else:
            assert r["reachable"] == "0" and r["worst:kmin-trans"] == r["mean:kmin-trans"] == ""
    npz_data = np.load(npz)
    assert json.loads(str(npz_data["meta"]))["partial"]
    assert list(npz_data["reason"]) == [r["reason"] for r in rows]


def test_ctrl_c_in_the_terminal_stops_a_sweep_on_dask_without_a_word_from_its_workers(tmp_path):
    """SIGINT to the whole process group (the workers get it too, as from a terminal) once a design
    is done: exit 130, the designs done written, the others marked, and one line on stderr (no traceback
    or log of a worker, no warning of a port taken by another cluster)."""
    import distributed  # noqa: F401  (in the test extras: a missing one fails, not skips)
    table = tmp_path / "s.csv"
    status, out, err = interrupt_on_progress(
        ["sweep", MODELS / "mechanism_I.urdf", "--vary", "leg*_p.stiffness=100:400:8", "--over",
         "x=0.12:0.24:20,y=0.10:0.20:20", "--fixed", "rz=0", "--metric", "kmin-trans", "--loading", "exact",
         "--workers", "2", "--csv", table], r"\| *[1-9]\d*/8 \[", group=True)
    assert status == 130, (out, err)
    said = [line for line in err.replace("\r", "\n").splitlines() if line.strip() and "/8 [" not in line]  # no bar
    assert len(said) == 1 and said[0].startswith("pm2e: sweep interrupted: ") and "marked partial" in said[0], err
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    done = [r for r in rows if r["reason"] != "not computed (interrupted)"]
    assert 0 < len(done) < 8 and all(r["reachable"] == r["points"] == "400" for r in done)
