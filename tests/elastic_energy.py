"""The unloaded stiffness of a mechanism as the minimum of its elastic energy, shared with the package
only through the model (Pinocchio's joint Jacobians, the element frames and 6x6 compliances, the
joints' stiffnesses): no legs, twists of restriction, compliance ratios or elastic-model coordinates.

Coordinates z: every velocity of the Pinocchio tree (the free bodies' six included) and every
element's compliant directions eta (its deformation twist U eta in its frame, energy
1/2 eta^T (U^T C U)^-1 eta); an element moves the joints of its chain after it. Every weld closure
makes its two frames' twists equal, each end-effector's twist is held at x; the minimum of
1/2 z^T H z under these linear constraints (a KKT system) is 1/2 x^T K x, with x the
end-effectors' twists at the world origin, world axes, thesis order [rx ry rz x y z].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pm2e_pin.statics.structural import element_placement

#: thesis order [w; v] <-> Pinocchio's [v; w]
SWAP = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


@dataclass
class EnergyMinimum:
    K: np.ndarray  # at the world origin, [e1.rx .. e1.z, e2.rx ..]
    Z: np.ndarray  # the minimising z per unit end-effector twist (columns)
    rows: object  # frame id -> its twist's rows in z (6 x len(z))
    residual: float  # of the constraints


def _downstream(model, mech, el) -> set:
    """The joints an element moves: the subtree of its chain's joint after it."""
    chain = next(c for c in mech.chains if c.name == el.chain)
    if el.joint_id is not None:
        first = el.joint_id
    else:
        carrier = model.frames[el.frame_id].parentJoint
        after = [j.joint_id for j in chain.joints if model.parents[j.joint_id] == carrier]
        if not after:
            raise NotImplementedError(f"element {el.name} on its chain's last link or end body")
        first = after[0]
    out = set()
    for j in range(1, model.njoints):
        k = j
        while k > 0 and k != first:
            k = model.parents[k]
        if k == first:
            out.add(j)
    return out


def energy_minimum(mech, cfg, torsion=None) -> EnergyMinimum:
    model, data = mech.model, pin.Data(mech.model)
    pin.computeJointJacobians(model, data, cfg.q)
    pin.framesForwardKinematics(model, data, cfg.q)
    nv = model.nv
    elements = []
    for el in mech.elements:
        w, V = np.linalg.eigh(el.compliance(torsion))
        keep = w > 1e-12 * w.max()
        A = SWAP @ element_placement(model, data, el).action @ SWAP @ V[:, keep]  # eta -> twist at the origin
        elements.append((A, np.diag(1.0 / w[keep]), _downstream(model, mech, el)))
    n = nv + sum(A.shape[1] for A, _, _ in elements)

    def rows(frame_id):
        jid = model.frames[frame_id].parentJoint
        J = np.zeros((6, n))
        J[:, :nv] = SWAP @ pin.getJointJacobian(model, data, jid, pin.WORLD)
        o = nv
        for A, _, down in elements:
            if jid in down:
                J[:, o:o + A.shape[1]] = A
            o += A.shape[1]
        return J

    for cl in mech.closures:
        if cl.kind != "weld":
            raise NotImplementedError(f"closure {cl.name} is a {cl.kind}")
    G = [rows(cl.frame_a) - rows(cl.frame_b) for cl in mech.closures]
    G += [rows(model.getFrameId(ee.link, pin.BODY)) for ee in mech.end_effectors.values()]
    G = np.vstack(G)
    H = np.zeros((n, n))
    for j in mech.joints:
        if j.role is not None and j.role.elastic:
            H[j.idx_v, j.idx_v] = j.role.stiffness
    o = nv
    for A, Ke, _ in elements:
        H[o:o + A.shape[1], o:o + A.shape[1]] = Ke
        o += A.shape[1]
    m, me = G.shape[0], 6 * len(mech.end_effectors)
    rhs = np.zeros((n + m, me))
    rhs[-me:] = np.eye(me)
    KKT = np.block([[H, G.T], [G, np.zeros((m, m))]])
    Z = np.linalg.lstsq(KKT, rhs, rcond=1e-14)[0][:n]
    return EnergyMinimum(Z.T @ H @ Z, Z, rows, float(np.abs(G @ Z - rhs[n:]).max()))
