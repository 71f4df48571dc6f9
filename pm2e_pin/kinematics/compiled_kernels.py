"""The compiled kernels of :mod:`.compiled` (numba): imported only where they are used.

Each kernel is the pose-by-pose loop of one numpy method of :class:`.batched.BatchedMechanism`, the
same equations in the same order of operations (the numpy methods are the reference):

- :func:`placements`: :meth:`~.batched.BatchedMechanism.placements` (each joint from its parent,
  Rodrigues for a revolute joint, a translation along the axis for a prismatic one);
- :func:`closure_errors`: :meth:`~.batched.BatchedMechanism.closure_errors` (the closures' frames,
  ``[p1 - p2; log3(R1 R2^T)]``, :func:`.batched_screws.log3` with its branch near pi);
- :func:`jacobian_parts`: the joint columns and the body blocks of
  :meth:`~.batched.BatchedMechanism.jacobian` (``Jlog3 R^T``, :func:`.batched_screws.jlog3`).

``cache=True``: numba writes the compiled code beside this file (or in its user cache), so it is
compiled once per installation, not once per process.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

SMALL_ANGLE = 1e-4  # as batched_screws.SMALL_ANGLE


@njit(cache=True)
def placements(qj, Rb, pb, ids, parents, revolute, columns, R0, p0, axes, body_ids, body_index, njoints):
    """World placements (N x njoints x 3 x 3, N x njoints x 3) of every joint, the joints in
    ``ids`` in tree order (a parent before its children)."""
    N = qj.shape[0]
    R = np.empty((N, njoints, 3, 3))
    p = np.empty((N, njoints, 3))
    L = np.empty((3, 3))
    M = np.empty((3, 3))
    for n in range(N):
        for a in range(3):
            for b in range(3):
                R[n, 0, a, b] = 1.0 if a == b else 0.0
            p[n, 0, a] = 0.0
        for k in range(len(body_ids)):
            R[n, body_ids[k]] = Rb[n, body_index[k]]
            p[n, body_ids[k]] = pb[n, body_index[k]]
        for k in range(len(ids)):
            i, parent = ids[k], parents[k]
            q = qj[n, columns[k]]
            x, y, z = axes[k, 0], axes[k, 1], axes[k, 2]
            if revolute[k]:  # R0 Rot(axis, q), Rodrigues
                c, s = math.cos(q), math.sin(q)
                t = 1.0 - c
                L[0, 0], L[0, 1], L[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
                L[1, 0], L[1, 1], L[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
                L[2, 0], L[2, 1], L[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t
                for a in range(3):
                    for b in range(3):
                        M[a, b] = R0[k, a, 0] * L[0, b] + R0[k, a, 1] * L[1, b] + R0[k, a, 2] * L[2, b]
                o0, o1, o2 = p0[k, 0], p0[k, 1], p0[k, 2]
            else:  # R0, and p0 + R0 axis q
                for a in range(3):
                    for b in range(3):
                        M[a, b] = R0[k, a, b]
                o0 = p0[k, 0] + (R0[k, 0, 0] * x + R0[k, 0, 1] * y + R0[k, 0, 2] * z) * q
                o1 = p0[k, 1] + (R0[k, 1, 0] * x + R0[k, 1, 1] * y + R0[k, 1, 2] * z) * q
                o2 = p0[k, 2] + (R0[k, 2, 0] * x + R0[k, 2, 1] * y + R0[k, 2, 2] * z) * q
            for a in range(3):
                for b in range(3):
                    R[n, i, a, b] = R[n, parent, a, 0] * M[0, b] + R[n, parent, a, 1] * M[1, b] + \
                        R[n, parent, a, 2] * M[2, b]
                p[n, i, a] = p[n, parent, a] + R[n, parent, a, 0] * o0 + R[n, parent, a, 1] * o1 + \
                    R[n, parent, a, 2] * o2
    return R, p


@njit(cache=True)
def _log3(Rr, out):
    """log3 of one rotation into ``out`` (3): batched_screws.log3 for one pose."""
    cos = (Rr[0, 0] + Rr[1, 1] + Rr[2, 2] - 1.0) / 2.0
    cos = min(1.0, max(-1.0, cos))
    v0, v1, v2 = Rr[2, 1] - Rr[1, 2], Rr[0, 2] - Rr[2, 0], Rr[1, 0] - Rr[0, 1]
    theta = math.atan2(0.5 * math.sqrt(v0 * v0 + v1 * v1 + v2 * v2), cos)
    if theta > math.pi - 1e-3:  # sin(theta) ~ 0: the axis from the symmetric part, its sign from vee
        k, best = 0, -np.inf
        for d in range(3):
            if Rr[d, d] - cos > best:
                k, best = d, Rr[d, d] - cos
        scale = math.sqrt(max(best, 1e-300))
        a = np.empty(3)
        for d in range(3):
            a[d] = (0.5 * (Rr[d, k] + Rr[k, d]) - (cos if d == k else 0.0)) / scale
        norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        sign = 1.0 if a[0] * v0 + a[1] * v1 + a[2] * v2 >= 0 else -1.0
        for d in range(3):
            out[d] = theta * sign * a[d] / norm
        return
    if theta < SMALL_ANGLE:
        factor = 0.5 + theta ** 2 / 12.0
    else:
        factor = theta / (2.0 * math.sin(theta))
    out[0], out[1], out[2] = factor * v0, factor * v1, factor * v2


@njit(cache=True)
def _placed(Rj, pj, fR, fp, R_out, p_out):
    """A frame fixed in a joint's frame, in the world: R_out = Rj fR, p_out = pj + Rj fp."""
    for a in range(3):
        for b in range(3):
            R_out[a, b] = Rj[a, 0] * fR[0, b] + Rj[a, 1] * fR[1, b] + Rj[a, 2] * fR[2, b]
        p_out[a] = pj[a] + Rj[a, 0] * fp[0] + Rj[a, 1] * fp[1] + Rj[a, 2] * fp[2]


@njit(cache=True)
def closure_errors(R, p, tip_joint, tip_R, tip_p, to_joint, to_R, to_p, target_of, TR, Tp):
    """p1, p2 (N x m x 3), R1 R2^T (N x m x 3 x 3) and the errors [p1 - p2; log3(R1 R2^T)] (N x m x 6)
    of every closure: its chain's tip frame, and what it meets (a joint's frame, or the end-effector
    target ``target_of[i]`` >= 0 of TR, Tp)."""
    N, m = R.shape[0], len(tip_joint)
    p1 = np.empty((N, m, 3))
    p2 = np.empty((N, m, 3))
    Rrel = np.empty((N, m, 3, 3))
    e = np.empty((N, m, 6))
    R1 = np.empty((3, 3))
    R2 = np.empty((3, 3))
    for n in range(N):
        for i in range(m):
            _placed(R[n, tip_joint[i]], p[n, tip_joint[i]], tip_R[i], tip_p[i], R1, p1[n, i])
            if target_of[i] >= 0:
                for a in range(3):
                    for b in range(3):
                        R2[a, b] = TR[n, target_of[i], a, b]
                    p2[n, i, a] = Tp[n, target_of[i], a]
            else:
                _placed(R[n, to_joint[i]], p[n, to_joint[i]], to_R[i], to_p[i], R2, p2[n, i])
            for a in range(3):
                for b in range(3):
                    Rrel[n, i, a, b] = R1[a, 0] * R2[b, 0] + R1[a, 1] * R2[b, 1] + R1[a, 2] * R2[b, 2]
                e[n, i, a] = p1[n, i, a] - p2[n, i, a]
            _log3(Rrel[n, i], e[n, i, 3:])
    return p1, p2, Rrel, e


@njit(cache=True)
def _jl(phi, Rr, out):
    """Jlog3(phi) R^T into ``out`` (3 x 3): batched_screws.jlog3 for one pose, times R^T."""
    theta = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    if theta < SMALL_ANGLE:
        coef = 1.0 / 12.0 + theta ** 2 / 720.0
    else:
        s = math.sin(min(theta, math.pi - 1e-6))
        coef = 1.0 / (theta * theta) - (1.0 + math.cos(theta)) / (2.0 * theta * s)
    K = np.zeros((3, 3))
    K[0, 1], K[0, 2], K[1, 2] = -phi[2], phi[1], -phi[0]
    K[1, 0], K[2, 0], K[2, 1] = phi[2], -phi[1], phi[0]
    J = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            J[a, b] = (1.0 if a == b else 0.0) + 0.5 * K[a, b] + coef * (K[a, 0] * K[0, b] + K[a, 1] * K[1, b] +
                                                                     K[a, 2] * K[2, b])
    for a in range(3):
        for b in range(3):
            out[a, b] = J[a, 0] * Rr[b, 0] + J[a, 1] * Rr[b, 1] + J[a, 2] * Rr[b, 2]


@njit(cache=True)
def jacobian_parts(R, p, p1, p2, Rrel, e, joints, axes, revolute, start_sel, start_bodies, end_sel, end_bodies,
                   pb):
    """The closures' joint columns (N x m x 6 x C: [w x (p1 - p); Jl w] of a revolute joint, [axis; 0]
    of a prismatic one, twists at the world origin) and the blocks of the bodies the chains start
    (+) or end (-) on (N x s x 6 x 6: [I, -[point - p_b]x; 0, Jl] and [.., Jl R1 R2^T]), Jl = Jlog3 R^T."""
    N, m, C = R.shape[0], joints.shape[0], joints.shape[1]
    JB = np.zeros((N, m, 6, C))
    start = np.zeros((N, len(start_sel), 6, 6))
    end = np.zeros((N, len(end_sel), 6, 6))
    Jl = np.empty((m, 3, 3))
    for n in range(N):
        for i in range(m):
            _jl(e[n, i, 3:], Rrel[n, i], Jl[i])
            for c in range(C):
                j = joints[i, c]
                d0 = R[n, j, 0, 0] * axes[i, c, 0] + R[n, j, 0, 1] * axes[i, c, 1] + R[n, j, 0, 2] * axes[i, c, 2]
                d1 = R[n, j, 1, 0] * axes[i, c, 0] + R[n, j, 1, 1] * axes[i, c, 1] + R[n, j, 1, 2] * axes[i, c, 2]
                d2 = R[n, j, 2, 0] * axes[i, c, 0] + R[n, j, 2, 1] * axes[i, c, 1] + R[n, j, 2, 2] * axes[i, c, 2]
                if revolute[i, c]:
                    r0, r1, r2 = p1[n, i, 0] - p[n, j, 0], p1[n, i, 1] - p[n, j, 1], p1[n, i, 2] - p[n, j, 2]
                    JB[n, i, 0, c] = d1 * r2 - d2 * r1
                    JB[n, i, 1, c] = d2 * r0 - d0 * r2
                    JB[n, i, 2, c] = d0 * r1 - d1 * r0
                    for a in range(3):
                        JB[n, i, 3 + a, c] = Jl[i, a, 0] * d0 + Jl[i, a, 1] * d1 + Jl[i, a, 2] * d2
                else:
                    JB[n, i, 0, c], JB[n, i, 1, c], JB[n, i, 2, c] = d0, d1, d2
        for k in range(len(start_sel)):
            i, b = start_sel[k], start_bodies[k]
            _body_block(start[n, k], p1[n, i], pb[n, b], Jl[i], 1.0)
        for k in range(len(end_sel)):
            i, b = end_sel[k], end_bodies[k]
            JR = np.empty((3, 3))
            for a in range(3):
                for c in range(3):
                    JR[a, c] = Jl[i, a, 0] * Rrel[n, i, 0, c] + Jl[i, a, 1] * Rrel[n, i, 1, c] + \
                        Jl[i, a, 2] * Rrel[n, i, 2, c]
            _body_block(end[n, k], p2[n, i], pb[n, b], JR, -1.0)
    return JB, start, end


@njit(cache=True)
def _body_block(out, point, p_body, J, sign):
    """sign [I, -[point - p_body]x; 0, J] into ``out`` (6 x 6): a body's twist [v_b; w_b] moving a point."""
    d0, d1, d2 = point[0] - p_body[0], point[1] - p_body[1], point[2] - p_body[2]
    for a in range(3):
        out[a, a] = sign
    out[0, 4], out[0, 5] = sign * d2, -sign * d1  # -skew(d)
    out[1, 3], out[1, 5] = -sign * d2, sign * d0
    out[2, 3], out[2, 4] = sign * d1, -sign * d0
    for a in range(3):
        for b in range(3):
            out[3 + a, 3 + b] = sign * J[a, b]


@njit(cache=True)
def gauss_newton_steps(A, r, damping):
    """-(A^T A + mu I)^-1 A^T r for each pose (A: N x R x U, r: N x R), mu = damping times the largest
    diagonal entry of A^T A: batched_assembly.gauss_newton_step, the normal equations solved by
    Gaussian elimination with partial pivoting."""
    N, R, U = A.shape
    dx = np.zeros((N, U))
    M = np.empty((U, U))
    b = np.empty(U)
    for n in range(N):
        big = 0.0
        for k in range(U):
            for j in range(U):
                s = 0.0
                for i in range(R):
                    s += A[n, i, k] * A[n, i, j]
                M[k, j] = s
            big = max(big, M[k, k])
            s = 0.0
            for i in range(R):
                s += A[n, i, k] * r[n, i]
            b[k] = -s
        mu = damping * max(big, 1e-300)
        for k in range(U):
            M[k, k] += mu
        for k in range(U):  # elimination
            piv = k
            for i in range(k + 1, U):
                if abs(M[i, k]) > abs(M[piv, k]):
                    piv = i
            if piv != k:
                for j in range(U):
                    M[k, j], M[piv, j] = M[piv, j], M[k, j]
                b[k], b[piv] = b[piv], b[k]
            for i in range(k + 1, U):
                f = M[i, k] / M[k, k]
                for j in range(k, U):
                    M[i, j] -= f * M[k, j]
                b[i] -= f * b[k]
        for k in range(U - 1, -1, -1):
            s = b[k]
            for j in range(k + 1, U):
                s -= M[k, j] * dx[n, j]
            dx[n, k] = s / M[k, k]
    return dx
