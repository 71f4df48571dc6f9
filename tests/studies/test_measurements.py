"""The measurement data format: CSV and JSON lines, units, and errors that name file, line and column."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from conftest import model_path
from support import run

from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import simulation as S


def simulated(mech, path, poses="I-a,I-d", displacements="x=5mm;rz=0.125rad", truth="exact", **kw):
    eps = S.parse_resolutions(None)
    sim = S.simulate(mech, S.parse_poses(mech, poses), S.parse_displacements(mech, displacements), truth, eps, **kw)
    M.write_measurements(path, mech, sim.rows, comments=sim.comments, sensor=kw.get("sensor") is not None)
    return sim


def rows_of(path):
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    return list(csv.reader(lines))


def write_rows(path, rows, comments=("SYNTHETIC",)):
    """The rows as CSV after the comments: with one comment, the header is line 2, rows[1] line 3."""
    with open(path, "w", newline="") as f:
        for c in comments:
            f.write(f"# {c}\n")
        csv.writer(f, lineterminator="\n").writerows(rows)


def test_csv_and_json_lines_hold_the_same_records(mech_I, tmp_path):
    simulated(mech_I, tmp_path / "d.csv")
    simulated(mech_I, tmp_path / "d.jsonl")
    a = M.read_measurements(tmp_path / "d.csv", mech_I)
    b = M.read_measurements(tmp_path / "d.jsonl", mech_I)
    assert len(a.records) == len(b.records) == 4
    for ra, rb in zip(a.records, b.records):
        assert ra.id == rb.id and ra.pose.name == rb.pose.name and ra.ee == rb.ee == "ee"
        assert np.array_equal(ra.displacement, rb.displacement) and np.array_equal(ra.after, rb.after)
        assert ra.eps == rb.eps
    assert a.comments[0].startswith("SYNTHETIC DATA")
    for line in (tmp_path / "d.jsonl").read_text().splitlines():
        obj = json.loads(line)
        assert obj["source"].startswith("synthetic:") and "dx.x [m]" in obj


def test_units_are_converted_to_SI(mech_I, tmp_path):
    simulated(mech_I, tmp_path / "si.csv")
    rows = rows_of(tmp_path / "si.csv")
    header = rows[0]
    scale = {"dx.x [m]": ("dx.x [mm]", 1e3), "dx.rz [rad]": ("dx.rz [deg]", 180 / math.pi),
             "before.rz [N m]": ("before.rz [N mm]", 1e3), "after.x [N]": ("after.x [mN]", 1e3),
             "eps_dp [m]": ("eps_dp [um]", 1e6)}
    for k, (new, f) in scale.items():
        i = header.index(k)
        header[i] = new
        for r in rows[1:]:
            r[i] = repr(float(r[i]) * f)
    write_rows(tmp_path / "units.csv", rows)
    a = M.read_measurements(tmp_path / "si.csv", mech_I)
    b = M.read_measurements(tmp_path / "units.csv", mech_I)
    for ra, rb in zip(a.records, b.records):
        assert np.allclose(ra.displacement, rb.displacement, rtol=1e-14, atol=0)
        assert np.allclose(ra.before, rb.before, rtol=1e-14) and np.allclose(ra.after, rb.after, rtol=1e-14)
        assert ra.eps["eps_dp"] == pytest.approx(rb.eps["eps_dp"], rel=1e-14)


def test_an_empty_reading_is_a_component_not_recorded(mech_I, tmp_path):
    simulated(mech_I, tmp_path / "d.csv")
    rows = rows_of(tmp_path / "d.csv")
    rows[1][rows[0].index("after.y [N]")] = ""
    write_rows(tmp_path / "gap.csv", rows)
    r = M.read_measurements(tmp_path / "gap.csv", mech_I).records[0]
    assert list(r.recorded) == [True, True, False]


def edited(mech, tmp_path, edit, name="bad.csv"):
    simulated(mech, tmp_path / "d.csv")
    rows = rows_of(tmp_path / "d.csv")
    edit(rows)
    write_rows(tmp_path / name, rows)
    return tmp_path / name


def col(rows, name):
    return rows[0].index(name)


def drop(rows, name):
    i = col(rows, name)
    for r in rows:
        del r[i]


BAD = {
    "missing column": (lambda rows: drop(rows, "after.x [N]"), r"line 3: missing column 'after.x'"),
    "missing resolution": (lambda rows: drop(rows, "eps_f [N]"), r"line 3: missing column 'eps_f'"),
    "unit that does not parse": (lambda rows: rows[0].__setitem__(col(rows, "dx.x [m]"), "dx.x [mmm]"),
                                 r"line 3, column 'dx.x \[mmm\]': unit 'mmm' is not a length unit"),
    "unit of the wrong kind": (lambda rows: rows[0].__setitem__(col(rows, "before.x [N]"), "before.x [N m]"),
                               r"column 'before.x \[N m\]': unit 'N m' is not a force unit"),
    "no unit": (lambda rows: rows[0].__setitem__(col(rows, "dx.y [m]"), "dx.y"),
                r"column 'dx.y': no unit: write the length's unit in brackets"),
    "zero resolution": (lambda rows: rows[2].__setitem__(col(rows, "eps_m [N m]"), "0"),
                        r"line 4, column 'eps_m \[N m\]': a resolution must be positive, not 0"),
    "not a number": (lambda rows: rows[3].__setitem__(col(rows, "after.rz [N m]"), "abc"),
                     r"line 5, column 'after.rz \[N m\]': 'abc' is not a number"),
    "not finite": (lambda rows: rows[3].__setitem__(col(rows, "dx.x [m]"), "nan"),
                   r"line 5, column 'dx.x \[m\]': 'nan' is not finite"),
    "unknown end-effector": (lambda rows: rows[1].__setitem__(col(rows, "ee"), "ee2"),
                             r"line 3, column 'ee': the model has no end-effector 'ee2' \(end-effectors: ee\)"),
    "unknown pose": (lambda rows: rows[1].__setitem__(col(rows, "pose"), "I-z"),
                     r"line 3, column 'pose': unknown pose name \(known: I-a"),
    "bad coordinates": (lambda rows: rows[1].__setitem__(col(rows, "pose"), "x=0.1,q=2"),
                        r"line 3, column 'pose': unknown coordinate 'q'"),
    "another model": (lambda rows: rows[2].__setitem__(col(rows, "model"), "mechanism_II"),
                      r"line 4, column 'model': the record is for model 'mechanism_II', not 'mechanism_I'"),
    "unknown column": (lambda rows: rows[0].__setitem__(col(rows, "source"), "sauce"),
                       r"line 3, column 'sauce': unknown column 'sauce'"),
    "bad displacement kind": (lambda rows: rows[1].__setitem__(col(rows, "displacement"), "guessed"),
                              r"column 'displacement': 'guessed' is not one of imposed, measured"),
    "short line": (lambda rows: rows[2].pop(), r"line 4: 18 values for the 19 columns of the header"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_line_and_column(mech_I, tmp_path, case):
    edit, message = BAD[case]
    f = edited(mech_I, tmp_path, edit)
    with pytest.raises(M.MeasurementError, match=message) as exc:
        M.read_measurements(f, mech_I)
    assert str(exc.value).startswith(str(f) + ": ")


def test_the_sensor_frame_needs_both_h_s_and_theta(mech_I, tmp_path):
    f = edited(mech_I, tmp_path, lambda rows: [r.append(v) for r, v in zip(rows, ["h_s [mm]"] + ["0"] * 4)])
    with pytest.raises(M.MeasurementError, match="line 3: give both 'h_s' and 'theta'"):
        M.read_measurements(f, mech_I)


def test_a_model_without_measurement_frames_needs_h_s_and_theta(gd_3rpr, tmp_path):
    eps = S.parse_resolutions(None)
    sim = S.simulate(gd_3rpr, S.parse_poses(gd_3rpr, "GD"), S.parse_displacements(gd_3rpr, "x=1mm"), "exact", eps,
                     sensor=(0.0, 0.0))
    M.write_measurements(tmp_path / "gd.csv", gd_3rpr, sim.rows, comments=sim.comments, sensor=True)
    assert M.read_measurements(tmp_path / "gd.csv", gd_3rpr).records[0].sensor == (0.0, 0.0)
    rows = rows_of(tmp_path / "gd.csv")
    drop(rows, "h_s [m]")
    drop(rows, "theta [rad]")
    write_rows(tmp_path / "bad.csv", rows)
    with pytest.raises(M.MeasurementError, match="no 'h_s' and 'theta' columns .* has no <pm2e:measurement> frame"):
        M.read_measurements(tmp_path / "bad.csv", gd_3rpr)


def test_json_lines_errors(mech_I, tmp_path):
    simulated(mech_I, tmp_path / "d.jsonl")
    lines = (tmp_path / "d.jsonl").read_text().splitlines()
    obj = json.loads(lines[1])
    obj["dx.x [m]"] = "five"
    (tmp_path / "bad.jsonl").write_text("\n".join([lines[0], json.dumps(obj)]) + "\n")
    with pytest.raises(M.MeasurementError, match=r"line 2, column 'dx.x \[m\]': 'five' is not a number"):
        M.read_measurements(tmp_path / "bad.jsonl", mech_I)
    (tmp_path / "bad.jsonl").write_text(lines[0] + "\n{not json\n")
    with pytest.raises(M.MeasurementError, match=r"line 2: not JSON"):
        M.read_measurements(tmp_path / "bad.jsonl", mech_I)


def test_an_empty_file_and_a_missing_file(mech_I, tmp_path):
    (tmp_path / "e.csv").write_text("# only a comment\n")
    with pytest.raises(M.MeasurementError, match="has no header line"):
        M.read_measurements(tmp_path / "e.csv", mech_I)
    with pytest.raises(M.MeasurementError, match="none.csv: file not found$"):
        M.read_measurements(tmp_path / "none.csv", mech_I)


def test_pm2e_records_need_the_end_effector_and_take_coordinates(mech_III, tmp_path):
    eps = S.parse_resolutions(None)
    pose = "ee1: x=0.1,y=0.18; ee2: x=0.26,y=0.18"
    sim = S.simulate(mech_III, S.parse_poses(mech_III, pose), S.parse_displacements(mech_III, "e1.x=1mm"),
                     "exact", eps)
    M.write_measurements(tmp_path / "c.csv", mech_III, sim.rows, comments=sim.comments)
    data = M.read_measurements(tmp_path / "c.csv", mech_III)
    assert [r.ee for r in data.records] == ["ee1", "ee2"]
    assert np.allclose(data.records[0].pose.ee["ee2"].translation, [0.26, 0.18, 0.0])
    rows = rows_of(tmp_path / "c.csv")
    drop(rows, "ee")
    write_rows(tmp_path / "bad.csv", rows)
    with pytest.raises(M.MeasurementError, match="missing column 'ee'"):
        M.read_measurements(tmp_path / "bad.csv", mech_III)


def test_cli_bad_data_is_one_line_with_exit_2(mech_I, tmp_path):
    f = edited(mech_I, tmp_path, BAD["unit that does not parse"][0])
    out = run("validate", model_path("mechanism_I.urdf"), f, check=False)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert out.stderr.startswith(f"pm2e: error: {f}: line 3, column 'dx.x [mmm]': unit 'mmm'")
