"""Design sweeps (pm2e_pin.studies.sweeps): one map per design; each metric's worst and mean are
numpy's over that design's map; the best design is the arg-best of the first metric's worst among the
designs that reach the most grid points; the refusals name the option."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import model_path

from pm2e_pin.formats import load_design
from pm2e_pin.model.overrides import ParameterError
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.sweeps import design_sweep, parse_vary

GRID = "x=0.14:0.2:4,y=0.12:0.16:3"


@pytest.fixture(scope="module")
def design():
    return load_design(model_path("mechanism_I.urdf"))


@pytest.fixture(scope="module")
def sweep(design):
    return design_sweep(design, ["leg1_p.stiffness=500:4000:3", "leg2_p.origin.x=-0.01:0.01:2"], GRID,
                        ["kmin-trans", "cond-trans"], fixed="rz=0", progress=False)


def test_worst_and_mean_are_numpys_over_each_designs_map(design, sweep):
    assert len(sweep) == 6 and sweep.points == 12 and sweep.units == {"kmin-trans": "N/m", "cond-trans": "1"}
    for k in range(len(sweep)):
        mech = design.mechanism(sweep.assignments(k))
        m = stiffness_map(mech, make_grid(mech, GRID, "rz=0"), metrics=["kmin-trans", "cond-trans"], progress=False)
        assert sweep.reachable[k] == m.reachable.sum() > 0 and sweep.reason[k] == ""
        kmin, cond = m["kmin-trans"][m.reachable], m["cond-trans"][m.reachable]
        assert np.isclose(sweep.worst["kmin-trans"][k], kmin.min(), rtol=1e-12, atol=0)  # a stiffness: the least
        assert np.isclose(sweep.worst["cond-trans"][k], cond.max(), rtol=1e-12, atol=0)  # a condition: the most
        assert np.isclose(sweep.mean["kmin-trans"][k], kmin.mean(), rtol=1e-12, atol=0)
        assert np.isclose(sweep.mean["cond-trans"][k], cond.mean(), rtol=1e-12, atol=0)
    # the designs differ: the first metric's worst varies by more than round-off
    assert np.ptp(sweep.worst["kmin-trans"]) > 1e-3 * np.abs(sweep.worst["kmin-trans"]).max()


def test_the_best_design_has_the_highest_worst_stiffness_of_those_that_reach_most(sweep):
    most = sweep.reachable == sweep.reachable.max()
    worst = np.where(most, sweep.worst["kmin-trans"], -np.inf)
    assert sweep.best == int(np.argmax(worst))


def test_the_designs_are_the_product_of_the_varied_values_the_last_fastest(sweep):
    k1 = np.linspace(500, 4000, 3)
    x = np.linspace(-0.01, 0.01, 2)
    assert np.allclose(sweep.values["leg1_p.stiffness"], np.repeat(k1, 2), rtol=1e-15)
    assert np.allclose(sweep.values["leg2_p.origin.x"], np.tile(x, 3), rtol=0, atol=1e-17)
    assert sweep.assignments(5) == {"leg1_p.stiffness": 4000.0, "leg2_p.origin.x": 0.01}


def test_a_lower_is_better_first_metric_picks_the_least_worst(design):
    s = design_sweep(design, ["leg1_p.stiffness=500:4000:4"], GRID, ["cond-trans"], fixed="rz=0", progress=False)
    assert s.best == int(np.argmin(s.worst["cond-trans"])) and np.ptp(s.worst["cond-trans"]) > 0


def test_a_pattern_sets_every_matching_parameter_and_the_refusals_name_the_option(design):
    v = parse_vary(design, "leg*_p.stiffness=100:200:3", {})
    assert v.names == ("leg1_p.stiffness", "leg2_p.stiffness", "leg3_p.stiffness") and v.unit == "N/m"
    assert np.allclose(v.values, [100.0, 150.0, 200.0], rtol=1e-15)
    with pytest.raises(ParameterError, match="is not NAME=START:STOP:N") as exc:
        parse_vary(design, "100:200:3", {})
    assert exc.value.element == "--vary"
    with pytest.raises(ParameterError, match="different units"):
        parse_vary(design, "leg1_p.stiffness,leg1_p.rest=0.1:0.2:2", {})
    with pytest.raises(ParameterError, match="also given by --set"):
        parse_vary(design, "leg1_p.stiffness=100:200:2", {"leg1_p.stiffness": 300.0})
    with pytest.raises(ParameterError, match="varied twice"):
        design_sweep(design, ["leg1_p.stiffness=1:2:2", "leg*_p.stiffness=1:2:2"], GRID, ["kmin-trans"],
                     fixed="rz=0", progress=False)
