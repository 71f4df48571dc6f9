"""Central differences of a whole analysis (pm2e_pin.studies.gradients) on a model whose K is known
in the parameters: Griffis-Duffy's 3-RPR with the loading term left out is K = J^T diag(k) J, linear
and homogeneous in its three leg stiffnesses, so sum_i k_i dK/dk_i = K (Euler) and dK/dk_i does not
depend on k; the one-sided and failed-side branches give the same derivative of a linear function."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.formats import load_design
from pm2e_pin.studies.gradients import central_differences

NAMES = ["leg1_p.stiffness", "leg2_p.stiffness", "leg3_p.stiffness"]


@pytest.fixture(scope="module")
def K_of():
    design = load_design(model_path("griffis_duffy_3rpr.urdf"))

    def K(k):
        mech = design.mechanism(dict(zip(NAMES, k)))
        return pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "GD"), "none", structural=False).K.values.ravel()
    return K


def test_the_derivatives_in_the_joint_stiffnesses_satisfy_euler_and_do_not_depend_on_k(K_of):
    k = np.array([1000.0, 1000.0, 1000.0])
    J, count = central_differences(K_of, k, 1e-3 * k)
    assert count == 1 + 2 * len(k)
    K = K_of(k)
    # measured: |J k - K| / |K| 4.9e-14, |J(k2) - J(k)| / |J| 5.5e-13 (K's round-off over the steps)
    assert np.abs(J @ k - K).max() < 5e-12 * np.abs(K).max()
    k2 = np.array([500.0, 1500.0, 3000.0])
    J2, _ = central_differences(K_of, k2, 1e-3 * k2)
    assert np.abs(J2 - J).max() < 5e-11 * np.abs(J).max()
    assert np.abs(J2 @ k2 - K_of(k2)).max() < 5e-12 * np.abs(K_of(k2)).max()
    assert all(np.abs(J[:, i]).max() > 1e-3 * np.abs(J).max() for i in range(3))  # every leg counts


def test_one_sided_differences_at_a_bound_and_a_lost_side_agree_with_the_central_ones(K_of):
    k = np.array([800.0, 1200.0, 1000.0])
    steps = 1e-3 * k
    central, _ = central_differences(K_of, k, steps)
    lower = np.array([k[0] - 0.5 * steps[0], 0.0, 0.0])  # k_1 - h under the lower bound: forward
    upper = np.array([1e9, k[1] + 0.5 * steps[1], 1e9])  # k_2 + h over the upper one: backward
    sided, _ = central_differences(K_of, k, steps, lower=lower, upper=upper)
    # measured: 4.6e-13 of max |dK/dk| (one-sided), 2.8e-13 (first order from f(x))
    assert np.abs(sided - central).max() < 5e-11 * np.abs(central).max()

    def lost_below(x):  # the analysis fails under k = 1000 (as a pose that no longer assembles)
        return None if x[2] < k[2] else K_of(x)
    lost, _ = central_differences(lost_below, k, steps)
    assert np.abs(lost - central).max() < 3e-11 * np.abs(central).max()

    def never(x):
        return None if x[2] != k[2] else K_of(x)
    nan, _ = central_differences(never, k, steps)
    assert np.isnan(nan[:, 2]).all() and not np.isnan(nan[:, :2]).any()


def test_many_evaluates_the_same_points_and_gives_the_same_numbers(K_of):
    k = np.array([900.0, 1000.0, 1100.0])
    seen = []

    def many(points):
        seen.append(len(points))
        return [K_of(p) for p in points]
    a, _ = central_differences(K_of, k, 1e-3 * k)
    b, _ = central_differences(K_of, k, 1e-3 * k, many=many)
    assert seen == [6]
    assert np.allclose(a, b, rtol=1e-14, atol=1e-14 * np.abs(a).max())


def test_an_analysis_that_fails_at_x_itself_is_refused():
    with pytest.raises(ValueError, match="at x itself"):
        central_differences(lambda x: None, np.ones(2), [0.1, 0.1])
