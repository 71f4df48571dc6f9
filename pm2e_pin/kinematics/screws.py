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
