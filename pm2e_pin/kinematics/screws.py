"""Screws in the thesis's convention, and the one conversion from Pinocchio's.

Inside pm2e-pin every twist is ``[dphi; dp]`` (rotation first, then the velocity of a
named point) and every wrench is ``[m; f]`` (moment about that point first, then force),
as in Sect. 2.2 of the thesis. Pinocchio orders motions ``[linear; angular]``;
:func:`from_pinocchio` is the only place where that order is converted.

The reciprocal product of a wrench ``w`` and a twist ``t`` is ``w @ t`` (work), so a
matrix whose rows are wrenches reciprocal to the columns of a twist matrix is simply its
inverse (Eqs. 2.4-2.6).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pinocchio as pin

_THESIS_ORDER = np.array([3, 4, 5, 0, 1, 2])


def from_pinocchio(motion: np.ndarray, columns=None) -> np.ndarray:
    """Reorder Pinocchio ``[linear; angular]`` rows (first axis) into ``[angular; linear]``.

    ``columns`` optionally selects the same indices along every further axis (the chain's
    velocity indices of a Jacobian, or of both derivative axes of a kinematic Hessian).
    """
    motion = np.asarray(motion)
    if columns is None:
        return motion[_THESIS_ORDER]
    if motion.ndim == 2:
        return motion[:, columns][_THESIS_ORDER]
    return motion[np.ix_(_THESIS_ORDER, *[columns] * (motion.ndim - 1))]


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def twist_shift(d: np.ndarray) -> np.ndarray:
    """6x6 map of a twist at point A to the same twist at point A + d.

    ``v(A + d) = v(A) + w x d``; world axes are kept.
    """
    X = np.eye(6)
    X[3:, :3] = -skew(d)
    return X


def wrench_shift(d: np.ndarray) -> np.ndarray:
    """6x6 map of a wrench about point A to the same wrench about A + d: ``m' = m - d x f``.

    It is ``inv(twist_shift(d)).T``, so work is unchanged.
    """
    X = np.eye(6)
    X[:3, 3:] = -skew(d)
    return X


def twists_at(twists: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Twists (thesis order, 6 x ...) given at a point A, expressed at A + d.

    The same as ``twist_shift(d) @ twists`` for a matrix, and works on any trailing shape.
    """
    out = np.array(twists, dtype=float)
    w = out[:3].reshape(3, -1)
    out[3:] -= (skew(d) @ w).reshape(out[3:].shape)  # v += w x d = -d x w
    return out


def lie_bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Lie bracket ``[a, b]`` of two twists at the same point, thesis order."""
    wa, va = a[:3], a[3:]
    wb, vb = b[:3], b[3:]
    return np.concatenate((np.cross(wa, wb), np.cross(wa, vb) - np.cross(wb, va)))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the first axis, broadcasting the others (faster than np.cross here)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


def brackets(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """All Lie brackets [a_i, b_j] of two twist matrices (6 x n, 6 x m): result[:, j, i] (6 x m x n)."""
    wa, va = a[:3, None, :], a[3:, None, :]
    wb, vb = b[:3, :, None], b[3:, :, None]
    return np.concatenate((cross(wa, wb), cross(wa, vb) - cross(wb, va)))


def bracket_form(wrench: np.ndarray) -> np.ndarray:
    """6x6 matrix M with ``wrench . [a, b] == a @ M @ b`` for twists a, b at the wrench's point.

    With wrench = [m; f]: m . (wa x wb) + f . (wa x vb - wb x va), so
    M = [[-[m]x, -[f]x], [-[f]x, 0]] (antisymmetric, as the bracket is). It turns the loading
    term's contraction W . d t_j / d q_k of a serial chain into one matrix product.
    """
    m, f = wrench[:3], wrench[3:]
    return np.array([[0.0, m[2], -m[1], 0.0, f[2], -f[1]],
                     [-m[2], 0.0, m[0], -f[2], 0.0, f[0]],
                     [m[1], -m[0], 0.0, f[1], -f[0], 0.0],
                     [0.0, f[2], -f[1], 0.0, 0.0, 0.0],
                     [-f[2], 0.0, f[0], 0.0, 0.0, 0.0],
                     [f[1], -f[0], 0.0, 0.0, 0.0, 0.0]])


@lru_cache
def _strictly_lower(C: int) -> np.ndarray:
    """0/1 mask of (j, k) with k before j in a chain of C joints."""
    return np.tril(np.ones((C, C)), -1)


def serial_loading_form(S: np.ndarray, wrench0: np.ndarray) -> np.ndarray:
    """``G[j, k] = wrench0 . d S_j / d q_k`` for world-origin twists S of a serial chain (C x C).

    The same contraction as with :func:`serial_twist_derivatives`, in closed form:
    wrench0 . [S_k, S_j] = S_k^T M S_j (:func:`bracket_form`) for k before j; ``wrench0`` is at
    the world origin.
    """
    return (S.T @ bracket_form(wrench0) @ S) * -_strictly_lower(S.shape[1])  # [j, k] = S_k M S_j = -S_j M S_k


def serial_twist_derivatives(S: np.ndarray) -> np.ndarray:
    """``D[:, j, i] = d S_j / d q_i`` for the world-origin twists of a serial chain (6 x C x C).

    For joint twists ordered from the chain's base, a joint moves every joint after it:
    d S_j / d q_i = [S_i, S_j] for i < j, and 0 otherwise (product of exponentials). A test
    checks it against Pinocchio's kinematic Hessian.
    """
    D = brackets(S, S)
    D *= _strictly_lower(S.shape[1])  # joint j is not moved by joint k at or after it
    return D


def adjoint_to(M: pin.SE3, r: np.ndarray) -> np.ndarray:
    """6x6 map of twists in frame M (at its origin, its axes) to twists at world point r, world
    axes, thesis order: the Ad of Eq. 2.37."""
    R, p = M.rotation, M.translation
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[3:, 3:] = R
    Ad[3:, :3] = -skew(r - p) @ R  # v(r) = v(p) + w x (r - p)
    return Ad


def ad(xi: np.ndarray) -> np.ndarray:
    """6x6 matrix of the Lie bracket with the twist ``xi`` (thesis order): ``ad(a) @ b == lie_bracket(a, b)``."""
    A = np.zeros((6, 6))
    A[:3, :3] = A[3:, 3:] = skew(xi[:3])
    A[3:, :3] = skew(xi[3:])
    return A


_PIN = np.array([3, 4, 5, 0, 1, 2])  # thesis order from Pinocchio's, and back (the permutation is its own inverse)


def to_pinocchio(xi: np.ndarray) -> np.ndarray:
    """A twist or wrench in thesis order as Pinocchio's ``[linear; angular]`` (the inverse of from_pinocchio)."""
    return np.asarray(xi)[_PIN]


def exp_twist(xi: np.ndarray) -> pin.SE3:
    """The placement exp(xi) of a twist ``[phi; rho]`` (thesis order), Pinocchio's exp6."""
    return pin.exp6(pin.Motion(np.asarray(xi, dtype=float)[_PIN]))


def log_twist(M: pin.SE3) -> np.ndarray:
    """The twist ``[phi; rho]`` (thesis order) with exp_twist(xi) == M, Pinocchio's log6."""
    return pin.log6(M).vector[_PIN]


def adjoint(M: pin.SE3) -> np.ndarray:
    """6x6 map of twists in the frame M (at its origin, its axes) to twists at the world origin
    (Pinocchio's action matrix, reordered)."""
    return M.action[_PIN][:, _PIN]


_SKEW_MAP = np.array([skew(e).ravel() for e in np.eye(3)])  # skew(v).ravel() == v @ _SKEW_MAP


def skews(vs: np.ndarray) -> np.ndarray:
    """skew(v) of each row of ``vs`` (n x 3): n x 3 x 3."""
    return (vs @ _SKEW_MAP).reshape(-1, 3, 3)


def adjoints(H: np.ndarray) -> np.ndarray:
    """:func:`adjoint` of each placement (n x 4 x 4 homogeneous matrices): n x 6 x 6, thesis order,
    [[R, 0], [[p]x R, R]]."""
    R, p = H[:, :3, :3], H[:, :3, 3]
    Ad = np.zeros((H.shape[0], 6, 6))
    Ad[:, :3, :3] = Ad[:, 3:, 3:] = R
    Ad[:, 3:, :3] = skews(p) @ R
    return Ad


def inverses(H: np.ndarray) -> np.ndarray:
    """The inverse of each placement (n x 4 x 4 homogeneous matrices)."""
    Rt = np.swapaxes(H[:, :3, :3], 1, 2)
    out = np.zeros_like(H)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, H[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


_AD_MAP = np.array([ad(e).ravel() for e in np.eye(6)])  # ad(xi).ravel() == xi @ _AD_MAP


def ads(xis: np.ndarray) -> np.ndarray:
    """ad(xi) of each row of ``xis`` (n x 6): n x 6 x 6 (:func:`ad`, batched)."""
    return (xis @ _AD_MAP).reshape(-1, 6, 6)


#: -ad(e_c) of the unit twists e_c (the derivative of -ad(xi) along xi_c), as a 6 x 36 map:
#: (p @ _MINUS_AD_ROWS)[n].reshape(6, 6)[c] == p[n] @ -ad(e_c)
_MINUS_AD_ROWS = np.transpose(-ads(np.eye(6)), (1, 0, 2)).reshape(6, 36)
SERIES_TOL = 1e-17  # what the terms left out of a power series may add up to, relative
SERIES_TERMS = 60  # at most: enough for a row-sum norm of ad(xi) up to about 13 (elements deform far less)


def _series_terms(A: np.ndarray, series: str) -> int | None:
    """How many terms of a power series in A leave out less than SERIES_TOL (None: more than
    SERIES_TERMS): with a = max |A| (the row-sum norm, submultiplicative), the terms after K add up
    to at most a^(K+1) e^a / (K+2)! for ``jr`` (sum A^k / (k+1)!) and (K+1) a^K e^a / (K+2)! for
    its derivative ``djr``."""
    a = float(np.abs(A).sum(axis=-1).max(initial=0.0))
    if not a < 20.0:  # far past what SERIES_TERMS can sum (or not finite)
        return None
    limit = SERIES_TOL / math.exp(a)
    for K in range(SERIES_TERMS):
        if series == "jr":
            tail = a ** (K + 1) / math.factorial(K + 2)
        else:
            tail = (K + 1) * a ** K / math.factorial(K + 2)
        if tail < limit:
            return K
    return None


def right_jacobians(xis: np.ndarray) -> np.ndarray:
    """J_r(xi) of each row of ``xis`` (n x 6, thesis order): n x 6 x 6, with
    exp(xi + d) = exp(xi) exp(J_r(xi) d).

    J_r(xi) = sum_k A^k / (k+1)!, A = -ad(xi) (Pinocchio's Jexp6, reordered, to round-off; a test
    compares them), by Horner's rule to as many terms as :func:`_series_terms` asks, for all the
    elements of a mechanism at once (the elastic model evaluates them in every Newton step). An
    argument too large for SERIES_TERMS terms (a diverging Newton step, not a deformation) gives
    NaN, which the solve refuses, rather than a truncated sum.
    """
    A = -ads(np.asarray(xis, dtype=float))
    terms = _series_terms(A, "jr")
    if terms is None:
        return np.full(A.shape, np.nan)
    eye = np.eye(6)
    J = np.broadcast_to(eye, A.shape)
    for k in range(terms, 0, -1):  # I + A/2 (I + A/3 (I + ...))
        J = eye + (A @ J) / (k + 1)
    return np.array(J)


def right_jacobian_form_derivatives(xis: np.ndarray, mus: np.ndarray) -> np.ndarray:
    """N[i, c, j] = d (mu_i . J_r(xi_i))_j / d xi_c for each row of ``xis`` and ``mus`` (n x 6):
    the derivative of the work of the wrench mu_i (the element's frame) on J_r(xi_i), n x 6 x 6.

    With A = -ad(xi) and E_c = -ad(e_c), d J_r / d xi_c = sum_k S_k(E_c) / (k+1)!, S_k the
    upper-right block of [[A, E_c], [0, A]]^k: S_1 = E_c, S_(k+1) = S_k A + A^k E_c. Contracted with
    mu from the left, mu S_(k+1) = (mu S_k) A + (mu A^k) E_c needs row vectors only.
    """
    A = -ads(np.asarray(xis, dtype=float))
    terms = _series_terms(A, "djr")
    if terms is None:  # too large an argument (as in right_jacobians)
        return np.full(A.shape, np.nan)
    p = np.asarray(mus, dtype=float)[:, None, :]  # mu A^(k-1), as rows
    s = (p[:, 0] @ _MINUS_AD_ROWS).reshape(-1, 6, 6)  # mu S_1: [n, c] = mu E_c
    total = s / 2.0
    scale = 2.0
    for k in range(2, terms + 1):
        p = p @ A
        s = s @ A + (p[:, 0] @ _MINUS_AD_ROWS).reshape(-1, 6, 6)
        scale *= k + 1
        total += s / scale
    return total
