"""The deformed mechanism: where a batch of elastic states puts every twist, closure frame, centre of
mass and end-effector (:mod:`.elastic` gives the coordinates and the states).

An element moves what is below it by D_e = F_e exp(delta_e) F_e^-1 (F_e its frame at the rigid
placement, Eqs. 3.10-3.13), so a frame below the elements e1, e2, ... is D_e1 D_e2 ... times its rigid
placement (Pinocchio's kinematics at the state's joint values), and a joint's twist is the adjoint of
that product applied to its rigid twist.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kinematics.screws import from_pinocchio
from ..kinematics.batched_screws import adjoint_to, exps, right_jacobians, se3_inverses
from .elastic import ORIGIN, ElasticModel, ElasticState, coupling_terms


@dataclass(frozen=True, eq=False)
class Kinematics:
    """The deformed mechanism for a batch of states, at the world origin, thesis order."""

    twists: np.ndarray  # N x 6 x n: t_k of each coordinate
    closures: np.ndarray  # N x closures x 6: a weld's twist taking its b frame to its a frame; a point's [0; p_a - p_b]
    points: np.ndarray  # N x closures x 2 x 3: each closure's a and b frame origins
    coms: np.ndarray  # N x weights x 3: each massive body's centre of mass
    ee_placements: np.ndarray  # N x ees x 4 x 4: each end-effector body's placement (its floating joint or target)
    element_adjoints: np.ndarray  # N x elements x 6 x 6: Ad of each one's downstream frame F_e exp(delta_e)
    deformations: np.ndarray  # N x elements x 6: delta_e = U eta


def _adjoints(H: np.ndarray) -> np.ndarray:
    """The adjoint (to the world origin, thesis order) of each placement (... x 4 x 4)."""
    shape = H.shape[:-2]
    H = H.reshape(-1, 4, 4)
    return adjoint_to(H[:, :3, :3], H[:, :3, 3], ORIGIN).reshape(shape + (6, 6))


def rigid_data(em: ElasticModel, q: np.ndarray, data: pin.Data) -> dict:
    """Pinocchio's rigid kinematics of every pose of ``q`` (N x nq): the 1-DoF joints' twists (world
    origin, thesis order) and the placements of the joints and frames the model needs."""
    model = em.mech.model
    joint_v = [j[3] for j in em.joints]
    joints = sorted({jid for _, jid in em.weights} | set(em.bodies) | {i for f, i in em.element_plan.carriers if not f})
    frames = sorted({f for cl in em.closures if cl.kind != "coupling" for f in (cl.a, cl.b) if f is not None}
                    | {i for f, i in em.element_plan.carriers if f})
    N = len(q)
    J = np.empty((N, 6, len(joint_v)))
    oMi = np.empty((N, len(joints), 4, 4))
    oMf = np.empty((N, len(frames), 4, 4))
    for n in range(N):
        pin.computeJointJacobians(model, data, q[n])
        pin.updateFramePlacements(model, data)
        J[n] = data.J[:, joint_v]
        for i, jid in enumerate(joints):
            oMi[n, i] = data.oMi[jid].homogeneous
        for i, fid in enumerate(frames):
            oMf[n, i] = data.oMf[fid].homogeneous
    return {"J": J[:, [3, 4, 5, 0, 1, 2]], "oMi": oMi, "joint_index": {j: i for i, j in enumerate(joints)},
            "oMf": oMf, "frame_index": {f: i for i, f in enumerate(frames)}}


def deformed_kinematics(em: ElasticModel, state: ElasticState, rigid: dict) -> Kinematics:
    """The deformed mechanism for the batch of states (:class:`Kinematics`), from Pinocchio's rigid
    kinematics at ``state.q`` (:func:`rigid_data`).

    An element moves what is below it by D_e = F_e exp(delta_e) F_e^-1 (F_e its frame at the rigid
    placement), so a frame below the elements e1, e2, ... is D_e1 D_e2 ... times its rigid placement
    and a joint's twist is the adjoint of that product applied to its rigid twist; an element's
    twists are Ad(D F_e exp(delta_e)) J_r(delta_e) U, D the product above it.
    """
    N, n = state.size, em.n
    plan = em.element_plan
    ne = len(em.elements)
    ji, fi, oMi, oMf = rigid["joint_index"], rigid["frame_index"], rigid["oMi"], rigid["oMf"]
    T = np.zeros((N, 6, n))
    D = np.broadcast_to(np.eye(4), (N, ne + 1, 4, 4)).copy()  # D[:, e]: the product down to element e; D[:, ne] = I
    Ad_down = np.zeros((N, ne, 6, 6))
    deltas = np.einsum("eab,neb->nea", plan.U, _padded_eta(em, state.eta))
    if ne:
        F = np.stack([(oMf[:, fi[i]] if frame else oMi[:, ji[i]]) for frame, i in plan.carriers], axis=1) @ plan.local
        for e, el in enumerate(em.elements):
            if el.on_end_body:  # taken on the chain's side, at the same place relative to the closure
                cl = next(c for c in em.closures if c.chain == el.chain)
                F[:, e] = oMf[:, fi[cl.a]] @ se3_inverses(oMf[:, fi[cl.b]]) @ F[:, e]
        flat = deltas.reshape(-1, 6)
        E = exps(flat).reshape(N, ne, 4, 4)
        G = F @ E @ se3_inverses(F.reshape(-1, 4, 4)).reshape(N, ne, 4, 4)
        for level in plan.levels:
            D[:, level] = D[:, plan.previous[level]] @ G[:, level]
        Ad_down = _adjoints(D[:, :ne] @ F)
        M = Ad_down @ right_jacobians(flat).reshape(N, ne, 6, 6) @ plan.U  # column a: the twist of coordinate a
        k, e, a = plan.coordinates
        T[:, :, k] = M[:, e, :, a].transpose(1, 2, 0)  # (advanced indices first: coordinates x N x 6)
    Ad_node = _adjoints(D)[:, plan.deformation_of_node]  # N x nodes + 1 x 6 x 6
    if em.joints:  # the 1-DoF joints: the adjoint of the product above them times their rigid twist
        kj = np.array([j[0] for j in em.joints], dtype=int)
        T[:, :, kj] = np.einsum("njab,nbj->naj", Ad_node[:, em.node[kj]], rigid["J"])
    for jid, k in em.bodies.items():  # a body's world twists, turned by the product above it
        T[:, :, k:k + 6] = Ad_node[:, em.node_of_joint[jid]]
    for _, k in em.targets.values():
        T[:, :, k:k + 6] = np.eye(6)

    def placed(frame, node):
        return D[:, plan.deformation_of_node[node]] @ oMf[:, fi[frame]]

    targets = list(em.targets)
    closures = np.zeros((N, len(em.closures), 6))
    points = np.zeros((N, len(em.closures), 2, 3))
    for i, cl in enumerate(em.closures):
        if cl.kind == "coupling":
            closures[:, i, 0] = coupling_terms(em, cl, state.q)[0]
            continue
        a = placed(cl.a, cl.a_node)
        b = state.targets[:, targets.index(cl.target)] if cl.b is None else placed(cl.b, cl.b_node)
        points[:, i, 0], points[:, i, 1] = a[:, :3, 3], b[:, :3, 3]
        if cl.kind == "weld":
            closures[:, i] = _relative_twists(a, b)
        else:
            closures[:, i, 3:] = a[:, :3, 3] - b[:, :3, 3]
    model = em.mech.model
    coms = np.zeros((N, len(em.weights), 3))
    for w, (node, jid) in enumerate(em.weights):
        c = oMi[:, ji[jid]] @ np.append(model.inertias[jid].lever, 1.0)
        coms[:, w] = (D[:, plan.deformation_of_node[node]] @ c[:, :, None])[:, :3, 0]
    ees = []
    for name, node in em.ee_nodes.items():
        if name in em.targets:
            ees.append(state.targets[:, targets.index(name)])
        else:
            body = em.mech.bodies[em.mech.end_effectors[name].link]
            ees.append(D[:, plan.deformation_of_node[node]] @ oMi[:, ji[body.joint_id]])
    ee = np.stack(ees, axis=1) if ees else np.zeros((N, 0, 4, 4))
    return Kinematics(T, closures, points, coms, ee, Ad_down, deltas)


def end_effector_placements(em: ElasticModel, state: ElasticState) -> np.ndarray:
    """Each end-effector's placement in each state of the batch (N x ees x 4 x 4, the model's order)."""
    return deformed_kinematics(em, state, rigid_data(em, state.q, pin.Data(em.mech.model))).ee_placements


def _padded_eta(em: ElasticModel, eta: np.ndarray) -> np.ndarray:
    """The element coordinates (N x all elements' coordinates, element after element) as
    N x elements x 6, zero past each element's size."""
    out = np.zeros((len(eta), len(em.elements), 6))
    start = 0
    for i, e in enumerate(em.elements):
        out[:, i, :e.size] = eta[:, start:start + e.size]
        start += e.size
    return out


def _relative_twists(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per pose, the twist at the world origin (thesis order) that takes placement b to placement a:
    Ad(b) log6(b^-1 a)."""
    out = np.empty((len(a), 6))
    for n in range(len(a)):
        g = pin.SE3(b[n])
        out[n] = g.act(pin.log6(g.actInv(pin.SE3(a[n])))).vector
    return from_pinocchio(out.T).T
