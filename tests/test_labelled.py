"""labelled.py: axis labels and SI units travel with every matrix and vector, on a bundled model's K."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.labelled import (LabelledMatrix, LabelledVector, analysis_rows, axes_for, compliance_unit, ee_axes,
                               is_rotational, unit_of)


@pytest.fixture(scope="module")
def mech_I_K():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    return mech, pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-a"))


def test_axes_and_rows():
    assert axes_for(True) == ("rz", "x", "y") and axes_for(False) == ("rx", "ry", "rz", "x", "y", "z")
    assert ee_axes(True, 2) == ("e1.rz", "e1.x", "e1.y", "e2.rz", "e2.x", "e2.y")
    assert ee_axes(False, 1) == axes_for(False)
    # the planar rows are the spatial screw's rz, x, y
    assert [axes_for(False)[i] for i in analysis_rows(True)] == list(axes_for(True))
    assert is_rotational("e2.rz") and not is_rotational("e2.x")


@pytest.mark.parametrize("row, col, k, c", [
    ("rz", "rz", "N m/rad", "rad/(N m)"), ("rz", "x", "N m/m", "rad/N"),
    ("x", "rz", "N/rad", "m/(N m)"), ("e1.x", "e2.y", "N/m", "m/N")])
def test_units_follow_the_labels(row, col, k, c):
    assert unit_of(row, col) == k and compliance_unit(row, col) == c


def test_a_models_stiffness_text_carries_labels_and_units(mech_I_K):
    mech, res = mech_I_K
    K = res.K
    assert K.rows == K.cols == mech.axes == ("rz", "x", "y")
    lines = K.to_text(title="K").splitlines()
    assert lines[0] == "K" and lines[1].split() == ["rz", "x", "y"]
    assert [ln.split()[0] for ln in lines[2:5]] == ["rz", "x", "y"]
    assert lines[5] == ("units: rotation rows x rotation columns: N m/rad; "
                        "rotation rows x translation columns: N m/m; "
                        "translation rows x rotation columns: N/rad; "
                        "translation rows x translation columns: N/m")
    # the printed entries are the matrix's to 4 digits
    for i, row in enumerate(lines[2:5]):
        for j, cell in enumerate(row.split()[1:]):
            v = K.values[i, j]
            assert float(cell) == pytest.approx(v, rel=1e-3, abs=1e-10 * np.abs(K.values).max())
    assert K["x", "rz"] == K.values[1, 0]


def test_compliance_units_and_transpose(mech_I_K):
    _, res = mech_I_K
    K = res.K
    C = LabelledMatrix(np.linalg.inv(K.values), K.cols, K.rows, "compliance")
    assert C.units()[0] == ["rad/(N m)", "rad/N", "rad/N"]
    assert "translation rows x rotation columns: m/(N m)" in C.to_text()
    A = LabelledMatrix(np.arange(6.0).reshape(2, 3), ("rz", "x"), ("rz", "x", "y"))
    assert A.T.rows == ("rz", "x", "y") and A.T["y", "x"] == A["x", "y"] == 5.0


def test_labels_must_match_the_shape():
    with pytest.raises(ValueError, match="does not match the labels"):
        LabelledMatrix(np.zeros((3, 3)), ("rz", "x"), ("rz", "x", "y"))


def test_non_finite_entries_are_not_printed_as_numbers():
    M = LabelledMatrix(np.array([[np.inf, 1.0], [np.nan, 1e-14]]), ("rz", "x"), ("rz", "x"))
    cells = [ln.split()[1:] for ln in M.to_text().splitlines()[1:3]]
    assert cells == [["inf", "1"], ["nan", "0"]]  # 1e-14 of the largest finite: round-off


def test_vector_text_has_axis_units(mech_I_K):
    mech, res = mech_I_K
    w = LabelledVector(np.array([0.5, -2.0, 3.0]), mech.axes)
    assert w.to_text("w") == "w rz=0.5 N m  x=-2 N  y=3 N"
    assert w.to_text(units="twist") == "rz=0.5 rad  x=-2 m  y=3 m"
    assert w.as_dict() == {"rz": 0.5, "x": -2.0, "y": 3.0} and w["y"] == 3.0
