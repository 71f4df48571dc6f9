"""The screw conventions and the Pinocchio layer they rest on."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

import pm2e_pin
from pm2e_pin.kinematics.jacobians import spatial_twists
from pm2e_pin.kinematics.screws import (
    ad,
    adjoint,
    adjoints,
    bracket_form,
    from_pinocchio,
    lie_bracket,
    right_jacobian_form_derivatives,
    right_jacobians,
    serial_loading_form,
    serial_twist_derivatives,
    twist_shift,
    to_pinocchio,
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


def _series_by_fractions(xi: np.ndarray, terms: int = 12) -> np.ndarray:
    """J_r(xi) = sum_k (-ad xi)^k / (k+1)! in exact rational arithmetic (the reference)."""
    from fractions import Fraction
    A = [[Fraction(v) for v in row] for row in -ad(xi)]
    J = [[Fraction(int(i == j)) for j in range(6)] for i in range(6)]
    P = [row[:] for row in J]
    factorial = 1
    for k in range(1, terms):
        P = [[sum(P[i][r] * A[r][j] for r in range(6)) for j in range(6)] for i in range(6)]
        factorial *= k + 1
        J = [[J[i][j] + P[i][j] / factorial for j in range(6)] for i in range(6)]
    return np.array([[float(v) for v in row] for row in J])


def test_right_jacobians_are_the_series_to_round_off_and_pinocchios_jexp6():
    """Batched J_r (the elastic model's element twists) against the exact series for deformations
    of the size elements have (where Pinocchio's Jexp6 takes its small-angle branch, 1e-11 off),
    and against Jexp6 for large ones."""
    rng = np.random.default_rng(3)
    small = rng.normal(size=(4, 6)) * np.array([[1e-6], [1e-4], [1e-3], [1e-2]])
    exact = np.array([_series_by_fractions(x) for x in small])
    assert np.abs(right_jacobians(small) - exact).max() < 1e-16
    large = rng.normal(size=(5, 6)) * 0.8
    jexp6 = np.array([pin.Jexp6(pin.Motion(to_pinocchio(x))) for x in large])
    order = [3, 4, 5, 0, 1, 2]
    assert np.abs(right_jacobians(large) - jexp6[:, order][:, :, order]).max() < 3e-15  # measured: 2.8e-16
    assert np.array_equal(right_jacobians(np.zeros((2, 6))), np.broadcast_to(np.eye(6), (2, 6, 6)))
    # an argument the series cannot sum in SERIES_TERMS terms (a diverging Newton step) is refused as NaN
    huge = np.array([[30.0, -20.0, 10.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 50.0, 0.0, 0.0]])
    assert np.isnan(right_jacobians(huge)).all()
    assert np.isnan(right_jacobian_form_derivatives(huge, np.ones((2, 6)))).all()


def test_right_jacobian_form_derivatives_equal_central_differences():
    """N[i, c, j] = d (mu_i . J_r(xi_i))_j / d xi_c against central differences of right_jacobians."""
    rng = np.random.default_rng(4)
    for size in (1e-4, 1e-2, 0.5):
        xis, mus = rng.normal(size=(6, 6)) * size, rng.normal(size=(6, 6)) * 50.0
        N = right_jacobian_form_derivatives(xis, mus)
        h = 1e-6
        for c in range(6):
            e = np.zeros(6)
            e[c] = h
            fd = (np.einsum("ni,nij->nj", mus, right_jacobians(xis + e))
                  - np.einsum("ni,nij->nj", mus, right_jacobians(xis - e))) / (2 * h)
            assert np.abs(N[:, c] - fd).max() < 2e-9 * np.abs(mus).max()  # measured: 1.4e-10


def test_batched_adjoints_are_the_adjoint_of_each_placement():
    rng = np.random.default_rng(5)
    placements = [pin.SE3.Random() for _ in range(4)]
    H = np.array([M.homogeneous for M in placements])
    assert np.abs(adjoints(H) - np.array([adjoint(M) for M in placements])).max() < 1e-15
    xi = rng.normal(size=6)
    M = placements[0]
    assert np.allclose(adjoint(M) @ xi, from_pinocchio(M.act(pin.Motion(to_pinocchio(xi))).vector), atol=1e-15)
