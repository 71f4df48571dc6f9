"""Batched screws (pm2e_pin.kinematics.batched_screws) for the elastic model: the right Jacobian of SE(3)'s
exponential and its derivative, adjoints and inverses of many placements at once."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from pm2e_pin.kinematics import batched_screws
from pm2e_pin.kinematics.screws import ad, adjoint, from_pinocchio, to_pinocchio
from pm2e_pin.kinematics.batched_screws import (adjoint_to, right_jacobian_form_derivatives, right_jacobians,
                                               se3_inverses)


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


def test_batched_adjoints_and_inverses_are_those_of_each_placement():
    rng = np.random.default_rng(5)
    placements = [pin.SE3.Random() for _ in range(4)]
    H = np.array([M.homogeneous for M in placements])
    Ad = adjoint_to(H[:, :3, :3], H[:, :3, 3], np.zeros(3))
    assert np.abs(Ad - np.array([adjoint(M) for M in placements])).max() < 1e-15
    assert np.abs(se3_inverses(H) - np.array([M.inverse().homogeneous for M in placements])).max() < 1e-15
    xi = rng.normal(size=6)
    M = placements[0]
    assert np.allclose(adjoint(M) @ xi, from_pinocchio(M.act(pin.Motion(to_pinocchio(xi))).vector), atol=1e-15)


def random_rotations(rng, n):
    return np.array([pin.exp3(rng.normal(size=3) * s) for s in np.geomspace(1e-7, 3.1, n)])


def test_batched_rotations_match_pinocchio():
    rng = np.random.default_rng(0)
    R = random_rotations(rng, 40)
    phi = batched_screws.log3(R)
    assert np.abs(batched_screws.exp3(phi) - R).max() < 1e-14
    assert np.abs(phi - np.array([pin.log3(r) for r in R])).max() < 1e-11
    small = phi[np.linalg.norm(phi, axis=1) < 3.0]
    J = batched_screws.jlog3(small)
    assert np.abs(J - np.array([pin.Jlog3(pin.exp3(p)) for p in small])).max() < 1e-8
    q = batched_screws.quaternions(R)
    ref = np.array([pin.SE3ToXYZQUAT(pin.SE3(r, np.zeros(3)))[3:] for r in R])
    ref = np.where(ref[:, 3:] < 0, -ref, ref)
    assert np.abs(q - ref).max() < 1e-15
    rpy = rng.normal(size=(30, 3)) * 2
    M = batched_screws.rpy_matrices(*rpy.T)
    assert np.abs(M - np.array([pin.rpy.rpyToMatrix(*r) for r in rpy])).max() < 1e-15
