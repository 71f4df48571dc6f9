"""Rotations and screws of many configurations at once: arrays with a leading axis of N poses.

The batched forms of what :mod:`.screws` and Pinocchio do for one configuration, for the batched
engine of maps (:mod:`.batched`, :mod:`pm2e_pin.statics.batched`): every function takes arrays
whose first axis runs over the poses and works with one numpy call per operation, whatever N.
Twists stay ``[rotation; translation]`` (thesis order), wrenches ``[m; f]``.
"""
from __future__ import annotations

import bisect
import math
from functools import cache

import numpy as np
import pinocchio as pin

from .screws import ad, to_pinocchio

SMALL_ANGLE = 1e-4  # rad: below it the series of the rotation formulas are used


_SKEW_MAP = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
                      [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
                      [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]]).reshape(3, 9)  # skew(v).ravel() == v @ it


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices of vectors ``v`` (... x 3): ``skew(a) @ b == cross(a, b)`` (... x 3 x 3)."""
    v = np.asarray(v, dtype=float)
    return (v @ _SKEW_MAP).reshape(v.shape[:-1] + (3, 3))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the last axis (broadcasting the others), without np.cross's overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def times(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    """``A @ C`` for a batch A (... x m x k) and one matrix or vector C (k x l or k): a single BLAS call,
    several times faster than numpy's batched matmul."""
    out = A.reshape(-1, A.shape[-1]) @ C
    return out.reshape(A.shape[:-1] + C.shape[1:])


def exp3(phi: np.ndarray) -> np.ndarray:
    """exp of rotation vectors ``phi`` (N x 3), N x 3 x 3 (Pinocchio's exp3)."""
    theta = np.sqrt(np.einsum("ni,ni->n", phi, phi))
    small = theta < SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta ** 2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - theta ** 2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    K = skew(phi)
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of rotations ``R`` (N x 3 x 3), angles in [0, pi] (Pinocchio's log3)."""
    cos = np.clip((np.einsum("nii->n", R) - 1.0) / 2.0, -1.0, 1.0)
    vee = np.stack((R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]), axis=-1)
    theta = np.arctan2(0.5 * np.sqrt(np.einsum("ni,ni->n", vee, vee)), cos)  # accurate at every angle
    small = theta < SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    factor = np.where(small, 0.5 + theta ** 2 / 12.0, t / (2.0 * np.sin(np.where(t > np.pi - 1e-6, 1.0, t))))
    phi = factor[:, None] * vee
    near_pi = theta > np.pi - 1e-3
    if near_pi.any():  # sin(theta) ~ 0: the axis from the symmetric part, its sign from vee
        for n in np.flatnonzero(near_pi):
            S = 0.5 * (R[n] + R[n].T) - cos[n] * np.eye(3)
            k = int(np.argmax(np.diag(S)))
            axis = S[:, k] / np.sqrt(max(S[k, k], 1e-300))
            axis = axis / np.linalg.norm(axis)
            if axis @ vee[n] < 0:
                axis = -axis
            phi[n] = theta[n] * axis
    return phi


def jlog3(phi: np.ndarray) -> np.ndarray:
    """Jacobians of log3 at rotation vectors ``phi`` (N x 3): d log3(R) = Jlog3 R^T dR-world, i.e.
    the inverse of SO(3)'s right Jacobian (Pinocchio's Jlog3), N x 3 x 3."""
    theta = np.sqrt(np.einsum("ni,ni->n", phi, phi))
    small = theta < SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    s = np.sin(np.where(t > np.pi - 1e-6, np.pi - 1e-6, t))
    c = np.cos(t)
    coef = np.where(small, 1.0 / 12.0 + theta ** 2 / 720.0, 1.0 / (t * t) - (1.0 + c) / (2.0 * t * s))
    K = skew(phi)
    return np.eye(3) + 0.5 * K + coef[:, None, None] * (K @ K)


def twists_at(S: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Twists ``S`` (N x 6 x C) given at a point A, expressed at A + d (d: N x 3): v' = v - d x w
    (:func:`pm2e_pin.kinematics.screws.twists_at`, batched)."""
    out = S.copy()
    out[:, 3:] -= np.einsum("nab,nbc->nac", skew(d), S[:, :3])
    return out


def bracket_form(W: np.ndarray) -> np.ndarray:
    """6x6 matrices M with W . [a, b] = a^T M b for wrenches ``W`` (N x 6)
    (:func:`pm2e_pin.kinematics.screws.bracket_form`, batched)."""
    M = np.zeros((len(W), 6, 6))
    M[:, :3, :3] = -skew(W[:, :3])
    M[:, :3, 3:] = M[:, 3:, :3] = -skew(W[:, 3:])
    return M


def adjoint_to(R: np.ndarray, p: np.ndarray, r: np.ndarray) -> np.ndarray:
    """6x6 maps of twists in frames (R, p) (their origin, their axes) to twists at the world points
    ``r``, world axes (:func:`pm2e_pin.kinematics.screws.adjoint_to`, batched): N x 6 x 6."""
    Ad = np.zeros((len(R), 6, 6))
    Ad[:, :3, :3] = Ad[:, 3:, 3:] = R
    Ad[:, 3:, :3] = skew(p - r) @ R
    return Ad


def quaternions(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) of rotations ``R`` (N x 3 x 3), w >= 0 (Pinocchio's XYZQUAT order).

    Shepperd's method: of the four formulas, each pose takes the one whose divisor (trace or
    diagonal entry) is largest, so that no component comes from the square root of a small number.
    """
    d0, d1, d2 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    a = np.stack((d0 + d1 + d2, d0, d1, d2), axis=-1)
    branch = np.argmax(a, axis=1)
    s = 2.0 * np.sqrt(np.maximum(1.0 + 2.0 * a[np.arange(len(R)), branch] - (d0 + d1 + d2), 1e-300))
    r21, r12, r02, r20, r10, r01 = R[:, 2, 1], R[:, 1, 2], R[:, 0, 2], R[:, 2, 0], R[:, 1, 0], R[:, 0, 1]
    candidates = np.stack((
        np.stack(((r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s), axis=-1),  # trace largest
        np.stack((0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s), axis=-1),  # R00
        np.stack(((r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s), axis=-1),  # R11
        np.stack(((r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s), axis=-1),  # R22
    ), axis=1)
    q = candidates[np.arange(len(R)), branch]
    return np.where(q[:, 3:] < 0, -q, q)


def rpy_matrices(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw rotations R = Rz(yaw) Ry(pitch) Rx(roll) (N each), N x 3 x 3 (Pinocchio's rpyToMatrix)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    R = np.empty(np.shape(roll) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -sp, cp * sr, cp * cr
    return R


def se3_inverses(H: np.ndarray) -> np.ndarray:
    """The inverse of each placement (N x 4 x 4 homogeneous matrices)."""
    Rt = np.swapaxes(H[:, :3, :3], 1, 2)
    out = np.zeros_like(H)
    out[:, :3, :3] = Rt
    out[:, :3, 3:] = -(Rt @ H[:, :3, 3:])
    out[:, 3, 3] = 1.0
    return out


def exps(xis: np.ndarray) -> np.ndarray:
    """exp of each twist of ``xis`` (N x 6, thesis order) as a homogeneous matrix (N x 4 x 4): Pinocchio's
    exp6, row by row (it is faster than a batched formula for the few elements of a mechanism)."""
    motions = to_pinocchio(np.asarray(xis, dtype=float).T).T
    return np.array([pin.exp6(x).homogeneous for x in motions]).reshape(-1, 4, 4)


_AD_MAP = np.array([ad(e).ravel() for e in np.eye(6)])  # ad(xi).ravel() == xi @ _AD_MAP


def ads(xis: np.ndarray) -> np.ndarray:
    """ad(xi) of each row of ``xis`` (N x 6): N x 6 x 6 (:func:`pm2e_pin.kinematics.screws.ad`, batched)."""
    return (xis @ _AD_MAP).reshape(-1, 6, 6)


#: -ad(e_c) of the unit twists e_c (the derivative of -ad(xi) along xi_c), as a 6 x 36 map:
#: (p @ _MINUS_AD_ROWS)[n].reshape(6, 6)[c] == p[n] @ -ad(e_c)
_MINUS_AD_ROWS = np.transpose(-ads(np.eye(6)), (1, 0, 2)).reshape(6, 36)
SERIES_TOL = 1e-17  # what the terms left out of a power series may add up to, relative
SERIES_TERMS = 60  # at most: enough for a row-sum norm of ad(xi) up to about 13 (elements deform far less)


def _tail(a: float, K: int, series: str) -> float:
    """A bound on what the terms of :func:`_series_terms`'s series after K add up to, times e^-a."""
    if series == "jr":
        return a ** (K + 1) / math.factorial(K + 2)
    return (K + 1) * a ** K / math.factorial(K + 2)


@cache
def _largest_arguments(series: str) -> list:
    """For K = 0 .. SERIES_TERMS - 1, the largest a whose series K terms sum to SERIES_TOL (by 60
    halvings of [0, 20], so from below to about 2e-17): the tail bound grows with a, so a table
    lookup gives the terms."""
    out = []
    for K in range(SERIES_TERMS):
        lo, hi = 0.0, 20.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _tail(mid, K, series) < SERIES_TOL / math.exp(mid) else (lo, mid)
        out.append(lo)
    return out


def _series_terms(A: np.ndarray, series: str) -> int | None:
    """How many terms of a power series in A leave out less than SERIES_TOL (None: more than
    SERIES_TERMS): with a = max |A| (the row-sum norm, submultiplicative), the terms after K add up
    to at most a^(K+1) e^a / (K+2)! for ``jr`` (sum A^k / (k+1)!) and (K+1) a^K e^a / (K+2)! for
    its derivative ``djr``."""
    a = float(np.abs(A).sum(axis=-1).max(initial=0.0))
    if not a < 20.0:  # far past what SERIES_TERMS can sum (or not finite)
        return None
    K = bisect.bisect_right(_largest_arguments(series), a)  # the first K whose largest argument exceeds a
    return K if K < SERIES_TERMS else None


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
    J = A * (1.0 / (terms + 1)) if terms else np.zeros_like(A)  # the innermost bracket, less its I
    J += eye
    for k in range(terms - 1, 0, -1):  # I + A/2 (I + A/3 (I + ...))
        J = A @ J
        J *= 1.0 / (k + 1)
        J += eye
    return J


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
        s = s @ A
        s += (p[:, 0] @ _MINUS_AD_ROWS).reshape(-1, 6, 6)
        scale *= k + 1
        total += s * (1.0 / scale)
    return total
