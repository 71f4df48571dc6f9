"""One named pose under check (pm2e_pin.check.pose_analysis): the steps run in order, a step whose
prerequisite failed does not run, and every quantity an expectation names is the package's own number
with its unit."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.check.expectations import DEFAULTS, ExpectationError, Quantity
from pm2e_pin.check.pose_analysis import POSE_CHECKS, all_quantities, analyse_pose, measure, unit
from pm2e_pin.kinematics.jacobians import mobility


def settings(**changes) -> dict:
    return {**DEFAULTS, **changes}


@pytest.mark.parametrize("pose", ["I-a", "I-e"])
def test_the_quantities_are_the_packages_numbers(mech_I, pose):
    s = settings(load={"x": 2.0, "rz": 0.01})
    a = analyse_pose(mech_I, pose, s, 1e-9)
    assert set(a.results) == set(POSE_CHECKS) and not a.errors
    cfg = pm2e_pin.assemble(mech_I, pose)
    res = pm2e_pin.stiffness(mech_I, cfg, s["loading"], structural=s["structural"])
    K = res.K
    assert measure(a, Quantity("K", ("x", "y"))) == pytest.approx(K["x", "y"], rel=1e-12)
    assert measure(a, Quantity("wrench", ("rz",))) == pytest.approx(res.wrench["rz"], rel=1e-12, abs=1e-15)
    m = mobility(mech_I, cfg)
    assert measure(a, Quantity("mobility")) == m.dof == 3 and measure(a, Quantity("overconstraint")) == m.redundant
    T = K.values[1:, 1:]  # the x, y block
    eig = np.linalg.eigvalsh((T + T.T) / 2)
    assert np.allclose(measure(a, Quantity("eigenvalues", ("translation",))), eig, rtol=1e-12, atol=0)
    assert measure(a, Quantity("min_translational_stiffness")) == pytest.approx(eig[0], rel=1e-12)
    assert measure(a, Quantity("min_rotational_stiffness")) == pytest.approx(K["rz", "rz"], rel=1e-12)
    dx = np.linalg.solve(K.values, [0.01, 2.0, 0.0])
    assert [measure(a, Quantity("deflection", (ax,))) for ax in K.rows] == pytest.approx(list(dx), rel=1e-9)
    assert measure(a, Quantity("condition_number")) >= 1.0
    assert measure(a, Quantity("singular")) is False
    assert np.all(a.results["unloaded K"] >= 0)


def test_units_travel_with_every_quantity(mech_I):
    qs = {q.key: unit(q) for q in all_quantities(("rz", "x", "y"), with_load=True)}
    assert qs["K[x,x]"] == "N/m" and qs["K[rz,rz]"] == "N m/rad" and qs["K[rz,x]"] == "N m/m"
    assert qs["K[x,rz]"] == "N/rad"
    assert qs["wrench[x]"] == "N" and qs["wrench[rz]"] == "N m"
    assert qs["deflection[x]"] == "m" and qs["deflection[rz]"] == "rad"
    assert qs["min_translational_stiffness"] == "N/m" and qs["mobility"] == ""
    assert len([k for k in qs if k.startswith("K[")]) == 9
    assert not any(k.startswith("deflection") for k in (q.key for q in all_quantities(("rz", "x", "y"), False)))


def test_a_failed_assembly_stops_the_steps_that_need_it(mech_I):
    """A residual tolerance below what any assembly reaches: the assembly fails with the residual
    it reached, and no later step runs."""
    a = analyse_pose(mech_I, "I-a", settings(), 1e-300)
    assert set(a.errors) == {"assembly"} and a.results == {}
    assert isinstance(a.errors["assembly"], pm2e_pin.PoseError)
    assert "above the tolerance 1e-300" in a.errors["assembly"].problem


def test_a_deflection_needs_a_load_and_known_axes(mech_I):
    a = analyse_pose(mech_I, "I-a", settings(), 1e-9)
    with pytest.raises(ExpectationError, match="a deflection needs a load"):
        measure(a, Quantity("deflection", ("x",)))
    with pytest.raises(ExpectationError, match=r"unknown axis 'z' \(axes: rz x y\)"):
        measure(a, Quantity("K", ("z", "x")))


def test_a_singular_pose_is_measured_as_singular(ur10):
    a = analyse_pose(ur10, "wrist-singular", settings(), 1e-9)
    assert "assembly" in a.results and isinstance(a.errors["stiffness"], pm2e_pin.SingularityError)
    assert measure(a, Quantity("singular")) is True and "unloaded K" not in a.results
