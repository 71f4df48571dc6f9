"""The closure equations of assembly (pm2e_pin.kinematics.loop_closure): their Jacobian is the
derivative of their residual, and Gauss-Newton closes a perturbed configuration again."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.kinematics.assembly import home_configuration
from pm2e_pin.kinematics.loop_closure import (
    NEWTON_TOL,
    gauss_newton,
    loop_closures,
    residual_and_jacobian,
    unknown_velocities,
)

MODELS = ["mechanism_I.urdf", "mechanism_II.urdf", "mechanism_IV.urdf", "griffis_duffy_6ups.urdf", "delta.urdf",
          "three_rps.urdf", "three_rps.mjcf.xml", "five_bar.urdf", "pm2e_five_legs.urdf"]


@pytest.fixture(scope="module", params=MODELS)
def model(request):
    mech = pm2e_pin.load_mechanism(model_path(request.param))
    return mech, home_configuration(mech)


def test_the_jacobian_is_the_derivative_of_the_residual_at_random_configurations(model):
    mech, cfg = model
    closures, unknown = loop_closures(mech), unknown_velocities(mech)
    data = pin.Data(mech.model)
    rng = np.random.default_rng(4)
    h = 1e-6
    for _ in range(5):
        q = pin.integrate(mech.model, cfg.q, 0.05 * rng.normal(size=mech.model.nv))
        r, A, _ = residual_and_jacobian(mech, data, q, closures, cfg.ee, unknown)
        assert A.shape == (len(r), len(unknown)) and len(r) > 0
        fd = np.zeros_like(A)
        for k, v in enumerate(unknown):
            dv = np.zeros(mech.model.nv)
            dv[v] = h
            plus = residual_and_jacobian(mech, data, pin.integrate(mech.model, q, dv), closures, cfg.ee, unknown)[0]
            minus = residual_and_jacobian(mech, data, pin.integrate(mech.model, q, -dv), closures, cfg.ee, unknown)[0]
            fd[:, k] = (plus - minus) / (2 * h)
        err = np.abs(A - fd).max() / max(1.0, np.abs(A).max())
        assert err <= 1e-8  # central differences, h = 1e-6: round-off ~1e-10 (measured 2e-10 at most)


def test_gauss_newton_closes_a_perturbed_home_configuration_again(model):
    mech, cfg = model
    closures, unknown = loop_closures(mech), unknown_velocities(mech)
    data = pin.Data(mech.model)
    r0 = residual_and_jacobian(mech, data, cfg.q, closures, cfg.ee, unknown)[0]
    assert np.abs(r0).max() < 1e-9  # the home configuration closes every loop
    rng = np.random.default_rng(5)
    for _ in range(5):
        dv = np.zeros(mech.model.nv)
        dv[unknown] = 1e-3 * rng.normal(size=len(unknown))
        q0 = pin.integrate(mech.model, cfg.q, dv)
        assert np.abs(residual_and_jacobian(mech, data, q0, closures, cfg.ee, unknown)[0]).max() > 1e-6
        q, res = gauss_newton(mech, q0, cfg.ee, closures, unknown)
        assert res < NEWTON_TOL
        assert np.abs(residual_and_jacobian(mech, data, q, closures, cfg.ee, unknown)[0]).max() == pytest.approx(
            res, abs=1e-15)
