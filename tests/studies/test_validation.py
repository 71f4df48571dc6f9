"""The validation workflow: measured and predicted wrench changes in the sensor frames, the
filter, the normalised errors, the pools, the differential calculation, the static validation."""
from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import pm2e_pin
from pm2e_pin.statics.frames import wrench_map
from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import simulation as S
from pm2e_pin.studies import validation as V
from pm2e_pin.studies import wrench_changes as W
from pm2e_pin.studies.thresholds import thresholds
from support import validation_record as record

FINE = "eps_dphi=1e-9rad,eps_dp=1e-9m,eps_m=1e-12Nm,eps_f=1e-12N"  # no quantisation to speak of


def dataset(mech, tmp_path, poses, displacements, truth, resolutions=None, name="d.csv", **kw):
    eps = S.parse_resolutions(resolutions)
    sim = S.simulate(mech, S.parse_poses(mech, poses), S.parse_displacements(mech, displacements), truth, eps, **kw)
    M.write_measurements(tmp_path / name, mech, sim.rows, comments=sim.comments, sensor=kw.get("sensor") is not None)
    return M.read_measurements(tmp_path / name, mech), sim


@pytest.mark.parametrize("truth", ["none", "thesis", "exact", "differential"])
def test_a_noise_free_truth_comes_back_in_an_offset_turned_sensor_frame(mech_I, tmp_path, truth):
    """Simulated with h_s = 20 mm and theta = 0.3 rad and no quantisation, the measured changes
    are the true model's predictions and its normalised errors vanish."""
    data, _ = dataset(mech_I, tmp_path, "I-b,I-e", "x=5mm;y=-3mm;rz=0.1rad", truth, FINE, sensor=(0.02, 0.3))
    rep = V.validate(mech_I, data, [truth])
    kept = [e for e in rep.elements if e.kept]
    assert len(rep.elements) == 18 and len(kept) >= 13  # changes that are zero by symmetry are below any threshold
    assert all(e.kept for e in rep.elements if abs(e.measured) > 1e-9)
    assert max(abs(e.error(truth)) for e in kept) < 1e-8


def test_filter_and_normalised_errors_by_hand(mech_I, tmp_path):
    """One record at I-a, 5 mm along x, readings chosen so that the measured change is [0.001 N m,
    1.0 N, 0.05 N]: the moment and f_y are below the thresholds (Eqs. 3.24-3.25 with I-a's K), f_x
    is kept and its error is (pred - meas) / meas."""
    r, cfg = record(mech_I, "I-a", "ee", "x=5mm", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    F = W.comparison_frame(mech_I, cfg, r, "measurement")
    after = wrench_map(mech_I, [F], [M.sensor_frame(mech_I, cfg, r, W.displaced_placements(
        mech_I, cfg, r.displacement)["ee"])]) @ np.array([0.001, 1.0, 0.05])
    rows = [{"id": "one", "pose": "I-a", "ee": "ee", "dx.rz": 0.0, "dx.x": 0.005, "dx.y": 0.0,
             "before.rz": 0.0, "before.x": 0.0, "before.y": 0.0, "after.rz": after[0], "after.x": after[1],
             "after.y": after[2], **S.parse_resolutions(None)}]
    M.write_measurements(tmp_path / "one.csv", mech_I, rows)
    rep = V.validate(mech_I, M.read_measurements(tmp_path / "one.csv", mech_I), ["none", "thesis"])
    K = {m: pm2e_pin.stiffness(mech_I, cfg, m, frame="measurement").K for m in ("none", "thesis")}
    dm, df = thresholds(K["thesis"]["rz", "rz"], min(K["thesis"]["x", "x"], K["thesis"]["y", "y"]),
                        S.parse_resolutions(None))
    assert [e.status for e in rep.elements] == ["below threshold", "kept", "below threshold"]
    assert (rep.elements[0].threshold, rep.elements[1].threshold) == (pytest.approx(dm), pytest.approx(df))
    fx = rep.elements[1]
    assert fx.measured == pytest.approx(1.0, abs=1e-12)
    for m in ("none", "thesis"):
        pred = -K[m]["x", "x"] * 0.005
        assert fx.predicted[m] == pytest.approx(pred, rel=1e-12)
        assert fx.error(m) == pytest.approx((pred - 1.0) / 1.0, rel=1e-12)
    f = rep.as_json()["filter"]
    assert (f["elements"], f["kept"], f["removed"], f["not_recorded"]) == (3, 1, 2, 0)


def test_degrees_of_freedom_and_constrained_directions(mech_II, mech_IV, tmp_path):
    data, _ = dataset(mech_II, tmp_path, "II-a", "x=5mm;z=5mm;rz=0.125rad", "exact")
    assert [r["pools"] for r in [V.validate(mech_II, data, ["none"]).as_json()]] == [{"dof": 1, "constrained": 2}]
    pools = {e.record.split("/")[1]: e.pool for e in V.validate(mech_II, data, ["none"]).elements}
    assert pools == {"d1": "constrained", "d2": "dof", "d3": "constrained"}
    plan = S.default_plan(mech_IV)
    data, _ = dataset(mech_IV, tmp_path, "IV-a", ";".join(plan["displacements"]), "exact", name="iv.csv")
    pools = {e.record.split("/")[1]: e.pool for e in V.validate(mech_IV, data, ["none"]).elements}
    assert pools == {"d1": "dof", "d2": "dof", **{f"d{k}": "constrained" for k in range(3, 10)}}


def test_the_differential_model_says_which_records_it_cannot_reassemble(mech_IV, tmp_path):
    """Mechanism IV's constrained directions are reached only by deformation: no differential value
    for them, each record listed with the reason, the others compared."""
    plan = S.default_plan(mech_IV)
    data, _ = dataset(mech_IV, tmp_path, "IV-a,IV-b", ";".join(plan["displacements"]), "exact")
    rep = V.validate(mech_IV, data)
    missing = rep.unavailable["differential"]
    assert len(missing) == 2 * 7 * 2 and len(data.records) == 2 * 9 * 2
    assert all("cannot be re-assembled" in m["reason"] and m["line"] > 0 for m in missing)
    assert {m["record"].split("/")[1] for m in missing} == {f"d{k}" for k in range(3, 10)}
    assert rep.stats("differential", "dof").n > 0 and rep.stats("differential", "constrained").n == 0
    text = json.dumps(rep.as_json(), allow_nan=False)
    assert '"unavailable"' in text


def test_an_unreachable_pose_names_the_line_and_the_column(mech_I, tmp_path):
    data, _ = dataset(mech_I, tmp_path, "I-a", "x=5mm", "exact")
    text = (tmp_path / "d.csv").read_text().replace(",I-a,", ',"x=0.6,y=0.147,rz=0",')
    (tmp_path / "far.csv").write_text(text)
    with pytest.raises(M.MeasurementError, match=r"far.csv: line 6, column 'pose': unreachable"):
        V.validate(mech_I, M.read_measurements(tmp_path / "far.csv", mech_I))


def test_static_validation_pools_the_axes_as_table_5_2(mech_IV, tmp_path):
    """Sect. 5.7: f_x and f_z lie along the DoFs (gripping, lifting), f_y and the moments are
    constrained; noise-free data of the static analysis come back with zero error."""
    eps = S.parse_resolutions(FINE)
    poses = S.parse_poses(mech_IV, "b0,c1,f2")
    sim = S.simulate_static(mech_IV, poses, eps, S.parse_poses(mech_IV, "a0")[0])
    M.write_measurements(tmp_path / "s.csv", mech_IV, sim.rows, static=True, comments=sim.comments)
    data = M.read_measurements(tmp_path / "s.csv", mech_IV, static=True)
    rep = V.validate_static(mech_IV, data)
    pools = {(e.ee, e.axis): e.pool for e in rep.elements}
    for ee in ("ee1", "ee2"):
        assert [pools[ee, a] for a in ("rx", "ry", "rz", "x", "y", "z")] == ["constrained"] * 3 + \
            ["dof", "constrained", "dof"]
    assert max(abs(e.error("static")) for e in rep.elements if e.kept) < 1e-7
    assert set(rep.r2()["static"]) == {"force.dof", "force.constrained", "moment.constrained"}
    zero = next(r for r in data.records)
    assert zero.zero_pose.name == "a0"
    with pytest.raises(pm2e_pin.Pm2eError, match="holds static records"):
        V.validate(mech_IV, data)


def test_the_power_of_an_experiment(mech_III, tmp_path):
    """Two models that predict the same are never told apart; the thesis's loading term and the
    unloaded K of Mechanism III are, with a handful of records."""
    data, _ = dataset(mech_III, tmp_path, "III-a,III-b,III-c", "e1.x=5mm;e2.x=5mm;e1.y=5mm;e2.y=5mm", "exact")
    rep = V.validate(mech_III, data, ["none", "thesis", "exact", "exact-rigid"], ignore=("rz",))
    out = {(p["a"], p["b"]): p for p in V.power(rep, draws=40, sizes=(2, 4, 8, 16, 32))}
    same = out["exact", "exact-rigid"]  # Mechanism III has no structural elements
    assert same["records_needed"] is None and max(same["power"].values()) == 0.0
    far = out["none", "exact"]
    assert far["records_needed"] is not None and far["records_needed"] <= 8
    assert far["power"]["32"] == 1.0


def test_model_names():
    assert V.model_names(None) == ["none", "thesis", "exact", "differential"]
    assert V.model_names("thesis,exact-rigid") == ["thesis", "exact-rigid"]
    assert W.variant("exact-rigid") == pm2e_pin.AnalysisOptions(loading="exact", structural=False)
    assert W.variant("thesis") == pm2e_pin.AnalysisOptions(loading="thesis", structural=True)
    with pytest.raises(pm2e_pin.Pm2eError, match="unknown model 'exactt'"):
        V.model_names("exactt")


def test_frames_are_fixed_in_space():
    """A frame map leaves the same wrench: the moment about a point 1 m along x of a force along y."""
    from pm2e_pin.statics.frames import wrench_map
    mech = pm2e_pin.load_mechanism(pm2e_pin.__path__[0] + "/../models/mechanism_I.urdf")
    w = wrench_map(mech, [pin.SE3.Identity()], [pin.SE3(np.eye(3), np.array([1.0, 0, 0]))]) @ np.array([0, 0, 1.0])
    assert np.allclose(w, [-1.0, 0, 1.0])


@pytest.mark.parametrize("name, frame", [("mechanism_I", "ee"), ("mechanism_II", "ee"),
                                         ("mechanism_III", "measurement"), ("mechanism_IV", "measurement")])
def test_validate_finds_the_printed_thresholds_from_the_data_of_the_plan(tmp_path, name, frame):
    """The thresholds validate derives from the data's poses are those of Sects. 3.3.1, 3.3.2
    (with K in the frame E of Eq. 3.22), 6.4.1 and 6.4.2 (in the measurement frames), and the
    same as pm2e reproduce's (where 6.4.2's 0.0135 N m is a documented difference)."""
    from conftest import model_path

    from pm2e_pin.studies.published import THRESHOLDS, agrees
    mech = pm2e_pin.load_mechanism(model_path(f"{name}.urdf"))
    plan = S.default_plan(mech)
    data, _ = dataset(mech, tmp_path, ",".join(plan["poses"]), ";".join(plan["displacements"]), "none")
    f = V.validate(mech, data, ["none"], frame=frame).filter_json()
    (t,) = f["thresholds"]
    pt = next(p for p in THRESHOLDS if p.model == f"{name}.urdf")
    assert pt.frame == frame and agrees(t["force"], pt.df)
    if pt.dm is not None:
        assert agrees(t["moment"], pt.dm) or pt.documented["dm"].holds(t["moment"])


def test_a_component_not_recorded_is_counted_and_the_json_stays_strict(mech_I, tmp_path):
    data, _ = dataset(mech_I, tmp_path, "I-a", "x=5mm;y=5mm", "exact")
    text = (tmp_path / "d.csv").read_text().splitlines()
    head = next(i for i, line in enumerate(text) if not line.startswith("#"))
    k = text[head].split(",").index("after.y [N]")
    cells = text[head + 1].split(",")
    cells[k] = ""
    text[head + 1] = ",".join(cells)
    (tmp_path / "gap.csv").write_text("\n".join(text) + "\n")
    rep = V.validate(mech_I, M.read_measurements(tmp_path / "gap.csv", mech_I))
    # f_y after the displacement is missing: the change of f_y and of the moment about the moved
    # point (which needs f_y) are not known; f_x is (the sensor frame only moved, it did not turn)
    assert [e.status for e in rep.elements[:3]] == ["not recorded", "kept", "not recorded"]
    assert rep.filter_json()["not_recorded"] == 2
    assert all(e.measured is None for e in rep.elements if e.status == "not recorded")
    json.dumps(rep.as_json(), allow_nan=False)


