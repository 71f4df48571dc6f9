"""``pm2e_pin.sensitivity``: dK/dp against K's linearity in a spring, elasticities of known value,
tolerances' first-order spread against the Monte-Carlo run, bad input."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from support import pm2e

import pm2e_pin as pm
from pm2e_pin.model.overrides import ParameterError

MECH_I = MODELS / "mechanism_I.urdf"
POSES = ["I-a", "I-d", "I-e", "I-g"]


def _K(overrides, pose):
    mech = pm.load_mechanism(MECH_I, overrides=overrides)
    return pm.stiffness(mech, pm.assemble(mech, pose)).K.values


@pytest.mark.parametrize("pose", POSES)
def test_dK_of_one_spring_is_the_difference_of_K_across_a_finite_change(pose):
    """K is linear in each spring of Mechanism I (the joints depend on the pose only; both terms of Eq.
    2.43 carry k_i once), so dK/dk_1 = (K(k_1 + D) - K(k_1)) / D for any D."""
    s = pm.sensitivity(MECH_I, "leg1_p.stiffness", pose=pose)
    D = 50.0
    want = (_K([("leg1_p.stiffness", 114.2 + D)], pose) - _K([], pose)) / D
    assert np.abs(s.dK[0] - want).max() < 1e-6 * np.abs(want).max()
    assert np.allclose(s.K, _K([], pose), rtol=0, atol=1e-12 * np.abs(s.K).max())


@pytest.mark.parametrize("pose", POSES)
def test_every_spring_together_has_elasticity_one(pose):
    """All springs scaled by s scale K by s: the elasticities of K and of kmin-trans are 1."""
    s = pm.sensitivity(MECH_I, ["leg*_p.stiffness"], pose=pose, metric="kmin-trans")
    assert s.params[0].names == ("leg1_p.stiffness", "leg2_p.stiffness", "leg3_p.stiffness")
    assert s.elasticity(0) == pytest.approx(1.0, abs=1e-6)
    assert s.elasticity_K(0) == pytest.approx(1.0, abs=1e-6)


def test_over_a_grid_the_worst_value_has_elasticity_one_in_every_spring():
    s = pm.sensitivity(MECH_I, "leg*_p.stiffness", over="x=0.15:0.21:3,y=0.12:0.17:3", fixed="rz=0",
                       metric="kmin-trans", aggregate="worst")
    assert s.K is None and s.metric == "worst kmin-trans"
    assert s.elasticity(0) == pytest.approx(1.0, abs=1e-6)


def test_first_order_spread_agrees_with_the_monte_carlo_run():
    """Tolerances of 1 % (rest) and 0.3 % (an attachment): the first-order standard deviation of kmin-trans
    and of K's diagonal against 400 seeded Monte-Carlo designs. The sample standard deviation of 400
    draws of a near-uniform spread has a relative standard error of sqrt((kurtosis - 1) / 4n) <= 2.3 %:
    they agree within 4 of those."""
    s = pm.sensitivity(MECH_I, "leg1_r1.origin.y,leg*_p.rest", pose="I-a", metric="kmin-trans",
                       tolerance=["leg1_r1.origin.y=+-0.0005", "leg*_p.rest=+-0.001"], samples=400, seed=3)
    fo, mc = s.first_order, s.monte_carlo
    assert mc["metric_std"] == pytest.approx(fo["metric_std"], rel=0.09)
    for k in range(3):
        assert mc["K_std"][k][k] == pytest.approx(fo["K_std"][k][k], rel=0.09)
    assert mc["metric_max_deviation"] <= fo["metric_bound"] * 1.001  # the linear bound holds (1 % tolerances)
    assert fo["share"]["leg*_p.rest"] > 0.9  # the rest length is the dimension to make precise


def test_bad_input():
    with pytest.raises(ParameterError, match="unknown parameter 'leg9_p.rest'"):
        pm.sensitivity(MECH_I, "leg9_p.rest", pose="I-a")
    with pytest.raises(ParameterError, match="is not one of --params"):
        pm.sensitivity(MECH_I, "leg1_p.rest", pose="I-a", tolerance=["leg2_p.rest=+-0.001"])
    with pytest.raises(ParameterError, match="is not NAME=\\+-T"):
        pm.sensitivity(MECH_I, "leg1_p.rest", pose="I-a", tolerance=["leg1_p.rest=+-x"])


def test_the_command_prints_each_derivative_with_units_and_one_line_errors(capfd):
    code, out, err = pm2e(capfd, "sensitivity", MECH_I, "--pose", "I-d", "--params", "leg2_p.rest", "--metric",
                          "kmin-trans", "--tolerance", "leg2_p.rest=+-0.0005", "--samples", "20")
    assert code == 0, err
    text = "\n".join(out)
    assert "dK/dleg2_p.rest, per m" in text and "d kmin-trans / d leg2_p.rest = " in text
    assert "share of the variance" in text and "units: rotation rows" in text
    code, out, err = pm2e(capfd, "sensitivity", MECH_I, "--pose", "I-d", "--params", "leg2_p.rest", "--json")
    import json
    j = json.loads("\n".join(out))
    assert j["axes"] == ["rz", "x", "y"] and j["K_units"][1] == ["N/rad", "N/m", "N/m"]
    assert set(j["parameters"]["leg2_p.rest"]) >= {"value", "unit", "step", "dK", "elasticity_K"}
    code, out, err = pm2e(capfd, "sensitivity", MECH_I, "--pose", "I-d", "--params", "leg2_p.rst")
    assert code == 2 and len(err) == 1 and err[0].startswith("pm2e: error: ") and "leg2_p.rst" in err[0]
