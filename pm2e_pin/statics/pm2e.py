"""Statics and stiffness of a mechanism's graph (Ch. 5, 6): a PM2E, or a PM as its one-end-effector case.

With the Jacobian of :mod:`.pm2e_jacobian` (screws at the analysis point: the world origin O for
a PM2E, the reference point for one end-effector):

Statics: [W_e1; W_e2] = M_t^T W_n with W_n the legs' wrenches on the terminal links (Eq. 5.62; one
end-effector: the sum of the legs' wrenches, Eq. 2.20), in the frame the user asks for (Eqs. 5.69,
6.26), and its change between two poses (Eq. 6.29).
Stiffness (Eq. 6.2, Eq. 2.43 for one end-effector): K = (loading) + sum over legs of
B_b^T (J_e^-T K_qe J_e^-1)_leg B_b + sum over internal chains of their stiffness in the multiply
constrained directions (Eqs. 6.17, 6.22, 6.23).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.screws import brackets, skew, twist_shift, twists_at, wrench_shift
from ..labelled import LabelledMatrix, LabelledVector, analysis_rows
from ..model.elements import chain_items
from ..model.mechanism import Mechanism
from .frames import frame_adjoint, frame_points, moment_arm_term
from .joint_space import chain_torques, elastic_joint_stiffness
from .loading import (
    EXACT,
    SPATIAL,
    THESIS,
    THESIS_BASE_ARM,
    DerivativeRule,
    chain_loading_term,
    complement_derivative,
    twist_derivatives,
)
from .loads import body_weight, weight_rate
from .options import DEFAULT_OPTIONS, AnalysisOptions
from .pm2e_jacobian import (
    ORIGIN,
    EndEffectorChainScrews,
    Pm2eJacobian,
    ee_wrenches_at_origin,
    leg_wrenches,
    pm2e_axes,
    pm2e_jacobian,
)
from .result import StiffnessResult
from .structural import deformation_shares, element_compliances


def static_wrenches(mech: Mechanism, cfg: Configuration, frame: str = "ee", torques: dict | None = None
                    ) -> LabelledVector:
    """The wrenches the mechanism applies on its end-effector(s) (Eqs. 2.20, 5.62), in ``frame`` (Eq. 5.69).
    ``torques``: chain name -> tau of its joints, real then virtual (default: the springs')."""
    jac = pm2e_jacobian(mech, cfg)
    W0 = ee_wrenches_at_origin(jac, leg_wrenches(cfg, jac, torques))
    Ad = frame_adjoint(mech, frame_points(mech, cfg, frame), jac.point)
    return LabelledVector(Ad.T @ W0, pm2e_axes(mech, jac.graph))


def differential_wrench(mech: Mechanism, before: Configuration, after: Configuration,
                        frame: str = "measurement") -> LabelledVector:
    """Eq. 6.29: the change of the end-effector wrenches from ``before`` to ``after``, both in
    the frames of ``before`` (the measurement frames before the displacement, Sect. 6.3.3)."""
    frames = frame_points(mech, before, frame)
    out = []
    for cfg in (before, after):
        jac = pm2e_jacobian(mech, cfg)
        out.append(frame_adjoint(mech, frames, jac.point).T @ ee_wrenches_at_origin(jac, leg_wrenches(cfg, jac)))
    return LabelledVector(out[1] - out[0], pm2e_axes(mech, jac.graph))


# ----------------------------------------------------------------------------- stiffness


def graph_stiffness(mech: Mechanism, cfg: Configuration, options: AnalysisOptions = DEFAULT_OPTIONS,
                    torques: dict | None = None, wrenches: dict | None = None,
                    gravity: np.ndarray | None = None) -> StiffnessResult:
    """K of Eq. 2.43 (one end-effector) or Eq. 6.2 (a PM2E) from the Jacobian of the graph, with
    ``options`` (:class:`~pm2e_pin.statics.options.AnalysisOptions`: loading, moment arm,
    structural, torsion, frame; its loads enter through ``wrenches`` and ``gravity`` below).

    ``thesis``: the twists of each leg are differentiated at its attachment point (the vector a_i
    held constant) and those of each end-effector serial chain at its end on EE2 (held constant,
    as the thesis does), the result mapped by the congruence of Eq. 6.26. ``moment_arm="base"``
    (one end-effector) differentiates them at the leg's base point, Griffis and Duffy's model
    (Sect. 4.2.3). ``exact`` here is the derivative of the wrenches with rigid legs and the
    virtual joints carrying nothing (Eq. 3.18's model, used without structural compliance): the
    reference point fixed on the end-effector body, the twists of restriction following their
    definition, the compliance ratios held. ``torques``: chain name -> tau (real, then virtual
    joints) to use instead of the springs'; ``wrenches``: leg name -> the wrench it applies on its
    terminal link (6, world origin, thesis order), from which those torques follow (a loaded
    equilibrium, :func:`pm2e_pin.statics.tangent.loaded_equilibrium`); ``gravity``: with those, the
    change of the gravity torques with the joints, J^-T (dg/dq) J^-1 (Eq. 2.25, dg/dq from
    Pinocchio), and the bodies' weights, their moment arms about points fixed in space.
    """
    loading, moment_arm, structural, torsion, frame = (options.loading, options.moment_arm, options.structural,
                                                       options.torsion, options.frame)
    one = len(mech.end_effectors) == 1
    if moment_arm != "ee" and not one:
        raise StiffnessError(None, "moment arm", "the base-point moment arm is for single end-effector PMs")
    jac = pm2e_jacobian(mech, cfg, torsion)
    if wrenches is not None:
        torques = leg_torques(mech, jac, wrenches)
    n = len(mech.end_effectors) * mech.dim
    elastic = _elastic_part(mech, cfg, jac, options)
    W_n = leg_wrenches(cfg, jac, torques)
    weights = terminal_weights(mech, cfg, jac, gravity) if gravity is not None else {}
    rows = list(analysis_rows(mech.planar))
    shift = wrench_shift(np.asarray(jac.point, dtype=float))
    for t, (w, _, _) in weights.items():  # the other terminal links' weights reach the end-effectors through M_t
        if t not in jac.graph.ee_links:
            W_n[t] = W_n[t] + (shift @ w)[rows]
    W0 = ee_wrenches_at_origin(jac, W_n)
    load = np.zeros((n, n))
    if loading != "none":
        rule = {"thesis": THESIS_BASE_ARM if moment_arm == "base" else THESIS, "exact": EXACT if one else SPATIAL}
        load = _leg_loading(mech, cfg, jac, rule[loading], torques) + \
            _ee_chain_loading(mech, cfg, jac, W_n, loading == "exact", torsion)
    frames = frame_points(mech, cfg, frame)
    Ad = frame_adjoint(mech, frames, jac.point)
    if gravity is not None and loading != "none":  # a loading term: the weights turn with the legs
        load = load + gravity_stiffness(mech, cfg, jac, gravity, weights)
    if one and frame == "ee":  # the analysis point already: Ad = I (and no inf * 0 where K overflows)
        K_el, K_ld = elastic, load
    else:
        K_el, K_ld = Ad.T @ elastic @ Ad, Ad.T @ load @ Ad
    if loading == "exact" and not one:  # the PM's EXACT rule moves the reference point with the body itself
        K_ld = K_ld + moment_arm_term(mech, frames, W0)
    if loading == "exact" and one and frame != "ee":
        K_ld = K_ld + moment_arm_term(mech, frames, W0) - Ad.T @ moment_arm_term(mech, [_point_frame(jac)], W0) @ Ad
    axes = pm2e_axes(mech, jac.graph)
    W = W0 if one and frame == "ee" else Ad.T @ W0
    return StiffnessResult(LabelledMatrix(K_el + K_ld, axes, axes), LabelledVector(W, axes),
                           LabelledMatrix(K_el, axes, axes), LabelledMatrix(K_ld, axes, axes), loading, moment_arm,
                           cfg, _chain_wrenches(mech, jac, cfg, torques) if one else {}, structural, torsion, frame,
                           joint_torques(mech, jac, cfg, torques), notes=m_t_notes(jac, structural))


def m_t_notes(jac: Pm2eJacobian, structural: bool) -> tuple:
    """The note Eq. 6.2's elastic part needs where M_t (Eqs. 5.41-5.50) is not the exact linear
    elasticity: a leg on an intermediate terminal link of an end-effector serial chain with
    constrained directions (docs/pm2e.md: the link moves with the chain's rigid kinematics plus the
    compliance ratios' share, and the leg's stiffness is neglected in the split, Eq. 5.37)."""
    if not structural:
        return ()
    links = sorted(b for b, (k, _) in jac.position.items()
                   if jac.graph.legs.get(b) and jac.ee_chains[k].wrenches_of_constraint.shape[0])
    if not links:
        return ()
    verb = "moves" if len(links) == 1 else "move"
    return (f"the elastic part is Eq. 6.2's: {', '.join(links)} {verb} as M_t says (Eqs. 5.41-5.50: the chain's "
            "rigid joint rates, its constrained motion split by the compliance ratios, the legs on them neglected, "
            "Eq. 5.37), not as the elements deform; the exact linear elasticity is loading exact's elastic part "
            "(Mechanism IV: 1.8-2.5 % of max|K| apart, its rx and ry diagonals 1.4-1.8 times too stiff; "
            "docs/pm2e.md)",)


def gravity_stiffness(mech, cfg, jac: Pm2eJacobian, gravity: np.ndarray, weights: dict) -> np.ndarray:
    """The weights' part of K at the analysis point (Eq. 2.25 with tau_e including -g(q)):
    B_b^T J_i^-T (dg/dq)_i J_i^-1 B_b over the legs (Pinocchio's derivative of the generalized
    gravity, on the legs' real joints), and each terminal link's weight w = [c x f; f] as it turns
    about the analysis point (fixed in space): -d w / dt = -Gamma(f, c); ``weights`` those of
    :func:`terminal_weights`."""
    model = pin.Model(mech.model)
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    data = pin.Data(model)
    dg = pin.computeGeneralizedGravityDerivatives(model, data, cfg.q)
    rows = list(analysis_rows(mech.planar))
    n = len(mech.end_effectors) * mech.dim
    K = np.zeros((n, n))
    for c, s, B in jac.leg_items():
        G = np.zeros((len(s.rows), len(s.rows)))  # real joints first; a closure's pair and the
        nj = len(c.idx_v)  # virtual joints after them carry no weight of their own
        G[:nj, :nj] = dg[np.ix_(c.idx_v, c.idx_v)]
        K += B.T @ s.inverse_jacobian.T @ G @ s.inverse_jacobian @ B
    X = twist_shift(-np.asarray(jac.point, dtype=float))  # twists at the point -> at the origin
    for t, (_, f, c) in weights.items():
        Kw = -(np.linalg.inv(X).T @ weight_rate(f, c) @ X)[np.ix_(rows, rows)]
        K += jac.B(t).T @ Kw @ jac.B(t)
    return K


def terminal_weights(mech, cfg, jac: Pm2eJacobian, gravity: np.ndarray) -> dict:
    """terminal link -> (its weight as a wrench at the world origin, the force, the centre of mass),
    for the terminal links with a mass (:func:`~.loads.body_weight`)."""
    data = pin.Data(mech.model)
    pin.forwardKinematics(mech.model, data, cfg.q)
    out = {}
    for t in jac.graph.terminal_links:
        body = mech.bodies.get(t)
        weight = body_weight(mech, data, body, np.asarray(gravity, dtype=float)) if body is not None else None
        if weight is not None:
            out[t] = weight
    return out


def leg_torques(mech, jac: Pm2eJacobian, wrenches: dict) -> dict:
    """tau_i = T_i^T W_i (Eq. 2.10): each leg's torques, real and virtual, from the wrench it applies
    (given at the world origin), its twists at the analysis point."""
    rows = list(analysis_rows(mech.planar))
    out = {}
    for c, s, _ in jac.leg_items():
        W = wrench_shift(np.asarray(jac.point, dtype=float)) @ np.asarray(wrenches[c.name], dtype=float)
        out[c.name] = s.twists.T @ W[rows]
    return out


def _point_frame(jac: Pm2eJacobian):
    return pin.SE3(np.eye(3), np.asarray(jac.point, dtype=float))


def _chain_wrenches(mech, jac: Pm2eJacobian, cfg, torques) -> dict:
    """Each leg's wrench on the end-effector at its reference point (one end-effector)."""
    out = {}
    for c, s, _ in jac.leg_items():
        tau = torques[c.name] if torques is not None else chain_torques(cfg, s)
        out[c.name] = LabelledVector(s.inverse_jacobian.T @ tau, mech.axes)
    return out


def joint_torques(mech, jac: Pm2eJacobian, cfg, torques) -> dict:
    """Every real joint of the legs, by name: its torque in this analysis (N m or N)."""
    out = {}
    for c, s, _ in jac.leg_items():
        tau = torques[c.name] if torques is not None else chain_torques(cfg, s)
        out.update({j.name: float(t) for j, t in zip(c.joints, tau)})
    return out


def _elastic_part(mech, cfg, jac: Pm2eJacobian, options: AnalysisOptions) -> np.ndarray:
    """J_e^-T K_qe J_e^-1 with J_e^-1 = J_n,e^-1 M_t (Eqs. 6.10, 6.19, 6.22)."""
    n = len(mech.end_effectors) * mech.dim
    K = np.zeros((n, n))
    for _, s, B in jac.leg_items():
        Je = s.elastic_inverse_jacobian @ B
        K += Je.T @ elastic_joint_stiffness(mech, cfg, s, options) @ Je
    if not options.structural:
        return K
    for k, ks in zip(jac.graph.ee_chains, jac.ee_chains):
        if ks.wrenches_of_constraint.shape[0] == 0:
            continue
        for step, Cl in zip(k.steps, ks.constrained_compliance):
            Je = ks.wrenches_of_constraint @ (jac.B(step.exit) - jac.B(step.entry))  # Eq. 6.17
            K += Je.T @ np.linalg.inv(Cl) @ Je  # Eqs. 5.58, 6.23
    return K


def _leg_loading(mech, cfg, jac: Pm2eJacobian, rule: DerivativeRule, torques=None) -> np.ndarray:
    """Each leg's loading term (Eq. 2.43 for the leg alone) mapped by its terminal link's B_b."""
    n = len(mech.end_effectors) * mech.dim
    K = np.zeros((n, n))
    for c, s, B in jac.leg_items():
        tau = torques[c.name] if torques is not None else chain_torques(cfg, s)
        K += B.T @ chain_loading_term(mech, cfg, s, tau, rule) @ B
    return K


def _ee_chain_loading(mech, cfg, jac: Pm2eJacobian, W_n: dict, exact: bool, torsion=None) -> np.ndarray:
    """-d(M_t^T)/dx W_n: the change of M_t as the end-effector serial chains move.

    For each of the 2 dim basis displacements x_m of the end-effectors: dT_k (the chain's twist
    matrix), Y = dT_k T_k^-1 and dP_b = Y P_b - P_b Y + T_k dS_b T_k^-1. thesis: dS_b = 0 (the
    compliance ratios held constant). exact: the compliance ratios change as the wrenches of
    constraint turn and the elements move.
    """
    dim = mech.dim
    rows = list(analysis_rows(mech.planar))
    n = len(mech.end_effectors) * dim
    K = np.zeros((n, n))
    for idx, ks in enumerate(jac.ee_chains):
        links = [(b, p) for b, (k, p) in jac.position.items() if k == idx]
        if not links:
            continue
        if exact:
            dT, dS = _ee_chain_exact_rates(mech, cfg, jac, ks, rows, torsion)
        else:
            dT, dS = _ee_chain_thesis_rates(ks, rows), None
        T, Tinv = ks.twists, ks.inverse_jacobian
        for m in range(n):
            Y = dT[:, :, m] @ Tinv
            col = np.zeros(n)
            for b, p in links:
                P = jac.P[b]
                dP = Y @ P - P @ Y
                if dS is not None:
                    dP = dP + T @ dS[p][:, :, m] @ Tinv
                g = dP.T @ W_n[b]
                col[:dim] -= g
                col[dim:] += g
            K[:, m] -= col
    return K


def _ee_chain_thesis_rates(ks: EndEffectorChainScrews, rows) -> np.ndarray:
    """thesis: d T_k / d x_m (dim x dim x 2 dim) through the chain's joint angles only,
    dq = J_ok^-1 (t_e2 - t_e1) (the angles of M_t, THESIS-NOTES), its twists at the origin
    differentiated at its end on EE2 (held constant), its twists of restriction constant."""
    dim, C = len(rows), ks.connectivity
    x = np.eye(2 * dim)
    dq = ks.inverse_jacobian[:C] @ (x[dim:] - x[:dim])
    dTq = twist_derivatives(ks.spatial, ks.twists[:, C:], rows, ORIGIN, twists_at(ks.spatial, ks.anchor)[3:],
                            "constant")
    return np.einsum("ajk,km->ajm", dTq, dq)


def _path_items(mech, ks: EndEffectorChainScrews) -> list[tuple]:
    """Joints (by path column) and elements of an end-effector serial chain in path order."""
    items, offset = [], 0
    for step in ks.chain.steps:
        c = step.chain
        seq = chain_items(mech.model, c, mech.elements_of(c))
        if not step.forward:
            seq = seq[::-1]
        for kind, item in seq:
            if kind == "joint":
                items.append(("joint", offset + (item if step.forward else c.connectivity - 1 - item)))
            else:
                items.append(("element", item))
        offset += c.connectivity
    return items


def _ee_chain_exact_rates(mech, cfg, jac: Pm2eJacobian, ks: EndEffectorChainScrews, rows, torsion):
    """exact: d T_k / d x_m (dim x dim x 2 dim) and dS_b / d x_m (for the terminal links after p
    steps) of an end-effector serial chain.

    Walking the chain from EE1, every joint axis moves with the link that carries it: EE1's
    motion, the joints before it, and the deformation of the structural elements before it (the
    chain's constrained motion q_c = W_c (t_e2 - t_e1) split over its elements as springs in
    series, the compliance ratios of Eq. 5.46 per element). The twists of restriction stay the
    orthogonal complement of the twists of permission. The compliance ratios change as the
    wrenches of constraint turn and the elements move (each with the mean motion of its two
    ends, so that the result does not depend on which end-effector the chain starts from).
    """
    dim, C = len(rows), ks.connectivity
    n = 2 * dim
    nc = dim - C
    x = np.eye(n)
    rel = x[dim:] - x[:dim]
    Tinv = ks.inverse_jacobian
    dq, dqc = Tinv[:C] @ rel, Tinv[C:] @ rel
    S = ks.spatial
    Tc6 = np.zeros((6, nc))
    Tc6[rows] = ks.twists[:, C:]
    items = _path_items(mech, ks)
    elements = [item for kind, item in items if kind == "element"]
    comps = element_compliances(mech.model, cfg.data, elements, ORIGIN, torsion)
    comps_r = [c[np.ix_(rows, rows)] for c in comps]
    Wc = Tinv[C:]
    shares = deformation_shares(comps_r, Wc) if nc and elements else [np.zeros((nc, nc)) for _ in elements]
    motion = np.zeros((6, n))
    motion[rows] = x[:dim]  # EE1's twist at the origin
    dTp6 = np.zeros((6, C, n))
    carriers = []
    e = 0
    for kind, item in items:
        if kind == "joint":
            dTp6[:, item, :] = brackets(motion, S[:, item:item + 1])[:, 0, :]
            motion = motion + np.outer(S[:, item], dq[item])
        else:  # an element moves with the mean of its two ends (it takes its own deformation)
            own = Tc6 @ shares[e] @ dqc
            carriers.append(motion + 0.5 * own)
            motion = motion + own
            e += 1
    dTp = dTp6[rows]
    dT = np.concatenate((dTp, complement_derivative(ks.twists[:, :C], ks.twists[:, C:], dTp)), axis=1)
    return dT, _compliance_ratio_rates(ks, dT, elements, comps, carriers, rows)


def _compliance_ratio_rates(ks: EndEffectorChainScrews, dT, elements, comps, carriers, rows) -> dict:
    """dS_b / dx_m for the terminal links after p steps: the derivative of the compliance ratios
    M_q,l = C_l (sum C)^-1 (Eq. 5.46) with C_l = W_c C_s,l W_c^T. Returns {p: (dim, dim, n)}."""
    dim, C = len(rows), ks.connectivity
    n = dT.shape[2]
    steps = len(ks.chain.steps)
    out = {p: np.zeros((dim, dim, n)) for p in range(1, steps)}
    if dim == C:
        return out
    Tinv = ks.inverse_jacobian
    Wc = Tinv[C:]
    dWc = -np.einsum("ab,bcm,cd->adm", Tinv, dT, Tinv)[C:]  # rows of d(T^-1)
    step_of = {el.name: next(i for i, st in enumerate(ks.chain.steps) if el.chain == st.chain.name)
               for el in elements}
    Cl = [np.zeros((dim - C, dim - C)) for _ in range(steps)]
    dCl = [np.zeros((dim - C, dim - C, n)) for _ in range(steps)]
    for el, Ce, V in zip(elements, comps, carriers):
        adC = np.einsum("abm,bc->acm", _ad(V), Ce)
        dCe = (adC + adC.transpose(1, 0, 2))[np.ix_(rows, rows)]
        Ce = Ce[np.ix_(rows, rows)]
        i = step_of[el.name]
        Cl[i] = Cl[i] + Wc @ Ce @ Wc.T
        dCl[i] = dCl[i] + (np.einsum("adm,de,fe->afm", dWc, Ce, Wc) + np.einsum("ad,dem,fe->afm", Wc, dCe, Wc)
                           + np.einsum("ad,de,fem->afm", Wc, Ce, dWc))
    inv_tot = np.linalg.inv(sum(Cl))
    d_tot = sum(dCl)
    cum = np.zeros((dim - C, dim - C, n))
    for p in range(1, steps):
        i = p - 1
        cum = cum + np.einsum("abm,bc->acm", dCl[i], inv_tot) - np.einsum("ab,bc,cdm,de->aem", Cl[i], inv_tot,
                                                                         d_tot, inv_tot)
        out[p][C:, C:] = cum
    return out


def _ad(V: np.ndarray) -> np.ndarray:
    """ad of twists V (6 x n), thesis order: [[w x, 0], [v x, w x]] (6 x 6 x n)."""
    n = V.shape[1]
    out = np.zeros((6, 6, n))
    for m in range(n):
        w, v = skew(V[:3, m]), skew(V[3:, m])
        out[:3, :3, m] = w
        out[3:, 3:, m] = w
        out[3:, :3, m] = v
    return out
