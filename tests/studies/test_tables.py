"""A map's and a sweep's tables (pm2e_pin.studies.tables): the CSV and the NPZ read back to the map
(the CSV to its 10 significant digits, the NPZ exactly as stored), empty cells and no non-finite
number written, and files written atomically (a failure leaves the old file)."""
from __future__ import annotations

import csv
import json
import os

import numpy as np
import pytest
from conftest import model_path

from pm2e_pin import Pm2eError
from pm2e_pin.formats import load_design
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.sweeps import design_sweep
from pm2e_pin.studies.tables import write_map_csv, write_map_npz, write_sweep_csv, write_sweep_npz

METRICS = ["kmin-trans", "cond", "K[x,y]"]


@pytest.fixture(scope="module")
def the_map(mech_I):
    """A grid that leaves the workspace: reachable and unreachable poses."""
    return stiffness_map(mech_I, make_grid(mech_I, "x=0.05:0.31:6,y=0.147:0.5:3", "rz=0"), metrics=METRICS,
                         progress=False)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_the_map_csv_reads_back_to_the_map(the_map, tmp_path):
    m = the_map
    assert 0 < m.reachable.sum() < len(m)
    path = tmp_path / "map.csv"
    write_map_csv(m, METRICS, str(path))
    rows = read_csv(path)
    assert list(rows[0]) == ["x", "y", "rz"] + METRICS + ["reachable", "reason"] and len(rows) == len(m)
    for k, row in enumerate(rows):
        for c in ("x", "y", "rz"):
            assert np.isclose(float(row[c]), m.coordinates[c][k], rtol=1e-10, atol=1e-15)
        assert row["reachable"] == ("1" if m.reachable[k] else "0") and row["reason"] == m.reason[k]
        for name in METRICS:
            if m.reachable[k]:
                assert np.isclose(float(row[name]), m[name][k], rtol=1e-9, atol=0)  # 10 significant digits
            else:
                assert row[name] == ""  # not a NaN written as a number
    assert not any(w in path.read_text().lower() for w in ("nan", "inf"))


def test_the_map_npz_holds_every_array_and_its_meta(the_map, tmp_path):
    m = the_map
    path = tmp_path / "map.npz"
    write_map_npz(m, str(path), "mechanism_I", "x, y, rz")
    with np.load(path) as z:
        for name in ("K", "wrench", "q", "residual"):
            assert np.array_equal(z[name], getattr(m, name), equal_nan=True), name
        assert np.array_equal(z["reachable"], m.reachable) and np.array_equal(z["routes"], m.routes)
        assert list(z["reason"]) == list(m.reason) and tuple(z["axes"]) == m.axes
        for name in METRICS:
            assert np.array_equal(z[f"metric:{name}"], m[name], equal_nan=True)
        assert np.array_equal(z["coord:x"], m.coordinates["x"])
        meta = json.loads(str(z["meta"]))
    assert meta["name"] == "mechanism_I" and meta["shape"] == list(m.shape) and meta["units"]["kmin-trans"] == "N/m"
    assert meta["summary"]["reachable"] == int(m.reachable.sum())


def test_the_sweep_tables_read_back_to_the_sweep(tmp_path):
    s = design_sweep(load_design(model_path("mechanism_I.urdf")), ["leg1_p.stiffness=500:4000:3"],
                     "x=0.14:0.2:3,y=0.12:0.16:2", ["kmin-trans"], fixed="rz=0", progress=False)
    write_sweep_csv(s, str(tmp_path / "s.csv"))
    rows = read_csv(tmp_path / "s.csv")
    assert list(rows[0]) == ["leg1_p.stiffness", "worst:kmin-trans", "mean:kmin-trans", "reachable", "points", "reason"]
    for k, row in enumerate(rows):
        assert np.isclose(float(row["worst:kmin-trans"]), s.worst["kmin-trans"][k], rtol=1e-9, atol=0)
        assert np.isclose(float(row["mean:kmin-trans"]), s.mean["kmin-trans"][k], rtol=1e-9, atol=0)
        assert int(row["reachable"]) == s.reachable[k] and int(row["points"]) == 6
    write_sweep_npz(s, str(tmp_path / "s.npz"))
    with np.load(tmp_path / "s.npz") as z:
        assert np.array_equal(z["worst:kmin-trans"], s.worst["kmin-trans"])
        assert np.array_equal(z["param:leg1_p.stiffness"], s.values["leg1_p.stiffness"])
        assert json.loads(str(z["meta"]))["best"] == s.best


@pytest.mark.parametrize("write", ["csv", "npz"])
def test_a_failed_write_leaves_the_old_file(the_map, tmp_path, monkeypatch, write):
    path = tmp_path / f"map.{write}"
    path.write_bytes(b"the old table\n")

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(Pm2eError, match="No space left on device.*the old file is unchanged"):
        if write == "csv":
            write_map_csv(the_map, METRICS, str(path))
        else:
            write_map_npz(the_map, str(path), "mechanism_I", "x, y, rz")
    assert path.read_bytes() == b"the old table\n" and [p.name for p in tmp_path.iterdir()] == [path.name]
