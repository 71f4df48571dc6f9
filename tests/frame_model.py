"""An independent frame model of Mechanism II's legs, for the structural-compliance tests.

It shares nothing with the package's analysis: the geometry comes from the closed-form
inverse kinematics of App. B (the thesis's formula and parameters, as
pm2e_pin.studies.published holds them), each beam's compliance from the principle of
virtual work (the complementary energy of Euler-Bernoulli axial, torsion and bending
resultants, integrated by Gauss quadrature along the beam), the flexure is a point
compliance, and the hinges of a leg are released by the force method (a Lagrange-multiplier
condensation), not by a Jacobian mapping.
"""
from __future__ import annotations

import math

import numpy as np

from pm2e_pin.studies.published import APP_B, app_b_joint_angles

L1, L2, L_B, L_A, H_B, H_E = (APP_B[k] for k in ("l1", "l2", "L_B", "L_A", "h_B", "h_E"))
E_ABS, G_ABS = 1.95e9, 740e6
LEG_AXES = (np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
E3 = np.array([0.0, 0.0, 1.0])


def leg_geometry(i: int, p_z: float) -> dict:
    """Points B, J2, A and the unit vectors of the links of leg i (1-based), world frame.

    Angles of App. B are measured about s_i from u_i = s_i x e3: a rotation by q about s_i
    takes u_i to cos(q) u_i - sin(q) e3 (the plane of the leg is spanned by u_i and e3).
    """
    s = LEG_AXES[i - 1]
    u = np.cross(s, E3)
    q1, q2, _ = app_b_joint_angles(p_z)

    def direction(q):
        return math.cos(q) * u - math.sin(q) * E3

    B = L_B * u + H_B * E3
    r1 = direction(q1)
    J2 = B + L1 * r1
    r2 = direction(q1 + q2)
    A = J2 + L2 * r2
    return {"s": s, "u": u, "B": B, "J2": J2, "A": A, "r1": r1, "r2": r2}


def wrench_at(point: np.ndarray, r: np.ndarray) -> np.ndarray:
    """3 x 6 and 3 x 6 maps of a wrench [m; f] at r to the moment about ``point`` and the force."""
    to_moment = np.hstack((np.eye(3), _skew(r - point)))  # m_p = m_r + (r - p) x f
    to_force = np.hstack((np.zeros((3, 3)), np.eye(3)))
    return to_moment, to_force


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def beam_compliance_virtual_work(P0, P1, y_axis, b, h, E, G, J, r) -> np.ndarray:
    """Compliance at r (6x6, wrench [m; f] -> twist [dphi; dp]) of a beam from P0 (clamped) to P1,
    by integrating the complementary energy of its stress resultants (Euler-Bernoulli)."""
    L = float(np.linalg.norm(P1 - P0))
    x = (P1 - P0) / L
    y = y_axis - (y_axis @ x) * x
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    R = np.vstack((x, y, z))  # world -> local
    flex = np.array([1 / (E * b * h), 1 / (G * J), 1 / (E * b * h ** 3 / 12), 1 / (E * b ** 3 * h / 12)])
    C = np.zeros((6, 6))
    nodes, weights = np.polynomial.legendre.leggauss(4)
    for xi, wq in zip(nodes, weights):
        s = 0.5 * (xi + 1.0) * L
        p = P0 + s * x
        Mm, Mf = wrench_at(p, r)
        m_loc, f_loc = R @ Mm, R @ Mf
        B = np.vstack((f_loc[0], m_loc[0], m_loc[1], m_loc[2]))  # N, T, M_y, M_z
        C += 0.5 * L * wq * B.T @ np.diag(flex) @ B
    return C


def flexure_point_compliance(J2, s, r1, kinematic_k=None) -> np.ndarray:
    """Cross flexure at J2: compliance reciprocal to the stiffnesses of Eq. 3.13 (frame y = s),
    and 1/k about s if ``kinematic_k`` is given (0: locked), mapped to r by the wrench at J2."""
    w, t, Lj, E = 0.009, 0.002, 0.040, E_ABS
    I_f = (w * t ** 3 + t * w ** 3 - t ** 4) / 12
    A = 2 * w * t - t ** 2
    rot = [Lj / (8 * E * I_f), (1 / kinematic_k) if kinematic_k else 0.0, Lj / (8 * E * I_f)]
    lin = [Lj ** 3 / (24 * E * I_f), Lj / (2 * A * E), Lj ** 3 / (24 * E * I_f)]
    x = r1 - (r1 @ s) * s
    x /= np.linalg.norm(x)
    R = np.vstack((x, s, np.cross(x, s)))
    return lambda r: _point(J2, R, np.diag(rot + lin), r)


def _point(P, R, C_local, r):
    Mm, Mf = wrench_at(P, r)
    B = np.vstack((R @ Mm, R @ Mf))  # the wrench at P in local axes
    return B.T @ C_local @ B


def flexure_kinematic_stiffness() -> float:
    w, t, Lj = 0.009, 0.002, 0.040
    return (w / t - 0.373) * 4 * G_ABS * t ** 4 / (3 * Lj)


def leg_locked_compliance(i, p_z, r, J, kinematic_k=None) -> np.ndarray:
    g = leg_geometry(i, p_z)
    C = beam_compliance_virtual_work(g["B"], g["J2"], g["s"], 0.003, 0.016, E_ABS, G_ABS, J, r)
    C += flexure_point_compliance(g["J2"], g["s"], g["r1"], kinematic_k)(r)
    C += beam_compliance_virtual_work(g["J2"], g["A"], g["s"], 0.003, 0.016, E_ABS, G_ABS, J, r)
    return C


def leg_stiffness_with_hinges(i, p_z, r, J) -> np.ndarray:
    """Leg i's stiffness at r with its revolutes at B and A free and the flexure's kinematic
    stiffness about s: t = C w + H phi, H^T w = 0 (the hinges carry no moment about s)."""
    g = leg_geometry(i, p_z)
    C = leg_locked_compliance(i, p_z, r, J, kinematic_k=flexure_kinematic_stiffness())
    H = np.column_stack([np.concatenate((g["s"], np.cross(g["s"], r - P))) for P in (g["B"], g["A"])])
    M = np.block([[C, H], [H.T, np.zeros((2, 2))]])
    return np.linalg.inv(M)[:6, :6]


def polar_moment(b, h):
    return b * h * (b * b + h * h) / 12
