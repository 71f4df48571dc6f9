"""The screw conventions and the Pinocchio layer they rest on."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

import pm2e_pin
from pm2e_pin.kinematics.jacobians import spatial_twists
from pm2e_pin.kinematics.screws import (
    bracket_form,
    from_pinocchio,
    lie_bracket,
    serial_loading_form,
    serial_twist_derivatives,
    twist_shift,
    twists_at,
    wrench_shift,
)


def test_from_pinocchio_puts_rotation_first():
    m = np.arange(6.0)
    assert list(from_pinocchio(m)) == [3, 4, 5, 0, 1, 2]


def test_shifts_preserve_work():
    rng = np.random.default_rng(0)
    t, w, d = rng.normal(size=6), rng.normal(size=6), rng.normal(size=3)
    assert np.isclose(w @ t, (wrench_shift(d) @ w) @ (twist_shift(d) @ t))
    assert np.allclose(wrench_shift(d), np.linalg.inv(twist_shift(d)).T)


def test_twist_at_a_point_is_the_velocity_of_that_point():
    w, v0 = np.array([0.0, 0.0, 2.0]), np.array([1.0, 0.0, 0.0])
    p = np.array([0.0, 1.0, 0.0])
    t = twists_at(np.concatenate((w, v0))[:, None], p)[:, 0]
    assert np.allclose(t[3:], v0 + np.cross(w, p))


def test_world_twists_at_the_tip_equal_pinocchio_local_world_aligned_frame_jacobian(gd_6ups):
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    for chain in gd_6ups.chains:
        S = spatial_twists(gd_6ups, cfg, chain)
        tip = cfg.data.oMf[chain.tip_frame].translation
        J = pin.getFrameJacobian(gd_6ups.model, cfg.data, chain.tip_frame, pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(twists_at(S, tip), from_pinocchio(J[:, chain.idx_v]), atol=1e-12)


def test_pinocchio_kinematic_hessian_is_the_lie_bracket(gd_6ups):
    """serial_twist_derivatives (dS_j/dq_k = [S_k, S_j], k < j) equals Pinocchio's WORLD
    kinematic Hessian: the derivative the loading term uses, checked on Pinocchio."""
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    model, data = gd_6ups.model, cfg.data
    pin.computeJointKinematicHessians(model, data, cfg.q)
    for chain in gd_6ups.chains:
        H = np.asarray(pin.getJointKinematicHessian(model, data, chain.tip_joint, pin.WORLD))
        H = H.ravel("C").reshape((6, model.nv, model.nv), order="F")  # the binding's strides are scrambled
        S = spatial_twists(gd_6ups, cfg, chain)
        assert np.allclose(serial_twist_derivatives(S), from_pinocchio(H, chain.idx_v), atol=1e-12)
        for j in range(chain.connectivity):
            for k in range(chain.connectivity):
                expected = lie_bracket(S[:, k], S[:, j]) if k < j else np.zeros(6)
                assert np.allclose(serial_twist_derivatives(S)[:, j, k], expected, atol=1e-12)


def test_twists_at_equals_the_shift_matrix_on_any_shape():
    rng = np.random.default_rng(3)
    T, d = rng.normal(size=(6, 4, 2)), rng.normal(size=3)
    assert np.allclose(twists_at(T, d), np.einsum("ab,bjk->ajk", twist_shift(d), T))


def test_bracket_form_is_the_work_of_a_wrench_on_a_lie_bracket():
    rng = np.random.default_rng(5)
    W, a, b = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    assert np.isclose(W @ lie_bracket(a, b), a @ bracket_form(W) @ b)
    assert np.allclose(bracket_form(W), -bracket_form(W).T)


def test_serial_loading_form_is_the_wrench_contracted_with_the_twist_derivatives():
    """The closed form the loading term uses equals W . dS_j/dq_k of the tensor Pinocchio checks."""
    rng = np.random.default_rng(6)
    S, W = rng.normal(size=(6, 5)), rng.normal(size=6)
    assert np.allclose(serial_loading_form(S, W), np.einsum("ajk,a->jk", serial_twist_derivatives(S), W))
