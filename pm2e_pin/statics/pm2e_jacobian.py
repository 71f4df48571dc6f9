"""The Jacobian of a mechanism's graph (Ch. 5): M_t and J^-1 = J_n^-1 M_t, for one or two end-effectors.

All twists and wrenches of a PM2E analysis are first taken at the world origin O, world axes
(App. E.2: every body's screws at the point that coincides with O), so that the twists of
different bodies can be added; those of a mechanism with one end-effector at its reference point
(Sect. 2.3), the analysis point (:func:`analysis_point`). A PM is the graph with one terminal
link, its end-effector: M_t = I, and every chain is a leg. The two end-effector twists x = [t_e1; t_e2] map onto the
twist of every terminal link b,

    t_b = (I - P_b) t_e1 + P_b t_e2,     P_b = T_k S_b T_k^-1              (Eqs. 5.47-5.50)

where T_k is the full twist matrix of the end-effector serial chain k that passes b (its
joints' twists of permission, then its twists of restriction), and S_b selects the joints of
k between EE1 and b and, in the constrained directions of k, the share the internal chains
before b take by their compliance ratios (Eqs. 5.38-5.46, generalised to any number of
internal chains in series: q_cm,l = C_l (sum_m C_m)^-1 q_c). M_t batches [(I - P_b), P_b] over
the terminal links (EE1: [I, 0], EE2: [0, I]); J^-1 = J_n^-1 M_t (Eq. 5.52).

Statics: [W_e1; W_e2] = M_t^T W_n with W_n the legs' wrenches on the terminal links (Eq. 5.62).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import chain_screws, checked_inverse, spatial_twists, twists_of_restriction
from ..labelled import LabelledMatrix, analysis_rows, axes_for
from ..model.graph import EndEffectorChain, Pm2eGraph, mechanism_graph
from ..model.mechanism import Mechanism
from .joint_space import chain_torques
from .structural import chain_compliance

ORIGIN = np.zeros(3)


def pm2e_axes(mech: Mechanism, graph: Pm2eGraph) -> tuple[str, ...]:
    """``e1.rx ... e2.z`` (planar ``e1.rz e1.x e1.y e2.rz e2.x e2.y``); one end-effector: ``rx ... z``."""
    if graph.ee2 is None:
        return axes_for(mech.planar)
    return axes_for(mech.planar, "e1.") + axes_for(mech.planar, "e2.")


def analysis_point(mech: Mechanism, cfg: Configuration) -> np.ndarray:
    """Where the screws of the analysis are taken: the world origin for a PM2E (App. E.2), the
    end-effector's reference point for a mechanism with one (Sect. 2.3)."""
    if len(mech.end_effectors) == 1:
        return cfg.reference_point(mech.end_effector.name)
    return ORIGIN


# ----------------------------------------------------------------------------- end-effector chains


@dataclass(frozen=True, eq=False)
class EndEffectorChainScrews:
    """An end-effector serial chain at a configuration, at the world origin (Eq. 5.11)."""

    chain: EndEffectorChain
    spatial: np.ndarray  # 6 x C: signed world-origin twists of its joints, EE1 to EE2
    twists: np.ndarray  # dim x dim: [permission, restriction] in the analysis rows
    inverse_jacobian: np.ndarray  # J_ok^-1: rows = joints (actuation), then virtual joints (constraint)
    joint_chain: tuple  # for each joint (path order): index of its PathStep
    anchor: np.ndarray  # the chain's end on EE2 (the thesis holds its twists there, THESIS-NOTES)
    compliance_ratios: tuple  # per step: M_q,l ((dim - C) x (dim - C)), empty if no constrained directions
    constrained_compliance: tuple  # per step: C_l = W_c C_s,l W_c^T (Eq. 5.58), or None

    @property
    def connectivity(self) -> int:
        return self.spatial.shape[1]

    @property
    def wrenches_of_constraint(self) -> np.ndarray:
        return self.inverse_jacobian[self.connectivity:]

    def selector(self, upto_step: int) -> np.ndarray:
        """S_b for a terminal link after the first ``upto_step`` steps of the path."""
        dim = self.twists.shape[0]
        S = np.zeros((dim, dim))
        for j, step in enumerate(self.joint_chain):
            if step < upto_step:
                S[j, j] = 1.0
        C = self.connectivity
        if dim > C:
            S[C:, C:] = sum(self.compliance_ratios[:upto_step])
        return S


def ee_chain_screws(mech: Mechanism, cfg: Configuration, chain: EndEffectorChain, torsion=None,
                    ) -> EndEffectorChainScrews:
    """Twists, J_ok^-1 and compliance ratios of an end-effector serial chain (Eqs. 5.11-5.46)."""
    rows = list(analysis_rows(mech.planar))
    cols, owner = [], []
    for n, step in enumerate(chain.steps):
        S = spatial_twists(mech, cfg, step.chain)
        cols.append(S if step.forward else -S[:, ::-1])
        owner += [n] * step.chain.connectivity
    S6 = np.hstack(cols)
    Tp = S6[rows]
    dim, C = Tp.shape
    if C > dim:
        raise StiffnessError(mech.files, f"end-effector serial chain {chain.name}",
                             f"has {C} joints for a {dim}-dimensional analysis (redundant)")
    Tc, _ = twists_of_restriction(mech, None, Tp, np.eye(3))
    T = np.hstack((Tp, Tc))
    length = float(np.linalg.norm(cfg.ee[_ee_names(mech)[0]].translation - cfg.ee[_ee_names(mech)[1]].translation))
    Jinv = checked_inverse(mech, cfg, f"end-effector serial chain {chain.name}", T, length, C)
    last = chain.steps[-1]
    anchor = (cfg.data.oMf[last.chain.tip_frame].translation if last.forward
              else cfg.data.oMi[last.chain.base_joint.joint_id].translation)
    ratios, compliances = _compliance_ratios(mech, cfg, chain, Jinv[C:], rows, torsion)
    return EndEffectorChainScrews(chain, S6, T, Jinv, tuple(owner), anchor, ratios, compliances)


def _ee_names(mech: Mechanism) -> list[str]:
    return list(mech.end_effectors)


def _compliance_ratios(mech, cfg, chain: EndEffectorChain, Wc: np.ndarray, rows, torsion):
    """Eq. 5.46 for any number of internal chains in series: M_q,l = C_l (sum_m C_m)^-1, with
    C_l = W_c C_s,l W_c^T the compliance of internal chain l in the chain's constrained directions
    (Eqs. 5.58, 5.59). No constrained directions: no ratios."""
    if not Wc.shape[0]:
        return tuple(np.zeros((0, 0)) for _ in chain.steps), tuple(None for _ in chain.steps)
    compliances = []
    for step in chain.steps:
        elements = mech.elements_of(step.chain)
        Cs = chain_compliance(mech.model, cfg.data, elements, ORIGIN, torsion)[np.ix_(rows, rows)]
        compliances.append(Wc @ Cs @ Wc.T)
    total = sum(compliances)
    try:
        inv_total = np.linalg.inv(total)
    except np.linalg.LinAlgError:
        raise StiffnessError(mech.files, f"end-effector serial chain {chain.name}",
                             f"its {Wc.shape[0]} constrained direction(s) need structural compliance in its "
                             "internal chains (<pm2e:beam>, ...) for the compliance ratios of Eq. 5.46") from None
    return tuple(Cl @ inv_total for Cl in compliances), tuple(compliances)


# ----------------------------------------------------------------------------- twist mapping


@dataclass(frozen=True, eq=False)
class Pm2eJacobian:
    """Everything of Ch. 5 at one configuration (all at the world origin)."""

    graph: Pm2eGraph
    legs: dict  # leg chain name -> ChainScrews (at the analysis point)
    ee_chains: tuple  # EndEffectorChainScrews
    P: dict  # terminal link -> P_b (dim x dim)
    position: dict  # intermediate terminal link -> (ee chain index, steps before it)
    point: np.ndarray = field(default_factory=lambda: ORIGIN)  # the analysis point (world)

    def B(self, link: str) -> np.ndarray:
        """The block row of M_t for a terminal link: t_b = B_b [t_e1; t_e2] (one end-effector: I)."""
        P = self.P[link]
        if self.graph.ee2 is None:
            return np.eye(P.shape[0])
        return np.hstack((np.eye(P.shape[0]) - P, P))

    def leg_items(self):
        """(leg chain, its ChainScrews, B_b of its terminal link) for every leg."""
        for t in self.graph.terminal_links:
            B = self.B(t)
            for c in self.graph.legs[t]:
                yield c, self.legs[c.name], B

    @property
    def M_t(self) -> np.ndarray:
        """Eq. 5.50: the terminal link twists [t_1; ...; t_N] = M_t [t_e1; t_e2]."""
        return np.vstack([self.B(b) for b in self.graph.terminal_links])


def pm2e_jacobian(mech: Mechanism, cfg: Configuration, torsion=None) -> Pm2eJacobian:
    """The Jacobian analysis of Ch. 5 at ``cfg``, for a PM2E or a mechanism with one end-effector."""
    graph = mechanism_graph(mech)
    dim = mech.dim
    point = analysis_point(mech, cfg)
    ee_of_link = {e.link: name for name, e in mech.end_effectors.items()}
    legs = {c.name: chain_screws(mech, cfg, c, ee_of_link.get(t), reference=point) for t in graph.terminal_links
            for c in graph.legs[t]}
    ee_chains = tuple(ee_chain_screws(mech, cfg, k, torsion) for k in graph.ee_chains)
    P = {graph.ee_links[0]: np.zeros((dim, dim))}
    if graph.ee2 is not None:
        P[graph.ee_links[1]] = np.eye(dim)
    position = {}
    for n, (k, screws) in enumerate(zip(graph.ee_chains, ee_chains)):
        for p, link in enumerate(k.intermediate_links, start=1):
            P[link] = screws.twists @ screws.selector(p) @ screws.inverse_jacobian  # Eqs. 5.47-5.49
            position[link] = (n, p)
    return Pm2eJacobian(graph, legs, ee_chains, P, position, point)


def pm2e_inverse_jacobian(mech: Mechanism, cfg: Configuration) -> LabelledMatrix:
    """J^-1 = J_n^-1 M_t (Eq. 5.52): every joint rate, real and virtual, of the legs and of the
    internal chains from the two end-effector twists (at the world origin)."""
    jac = pm2e_jacobian(mech, cfg)
    rows, labels = [], []
    for c, s, B in jac.leg_items():
        rows.append(s.inverse_jacobian @ B)
        labels += _row_labels(c, s.inverse_jacobian.shape[0])
    for k, ks in zip(jac.graph.ee_chains, jac.ee_chains):
        for n, step in enumerate(k.steps):
            rel = jac.B(step.exit) - jac.B(step.entry)
            own = [j for j, owner in enumerate(ks.joint_chain) if owner == n]
            other = [j for j, owner in enumerate(ks.joint_chain) if owner != n]
            order = own + other + list(range(ks.connectivity, ks.twists.shape[0]))
            rows.append(ks.inverse_jacobian[order] @ rel)  # the internal chain's J^-1 (App. D, E)
            labels += [j.name for j in (step.chain.joints if step.forward else step.chain.joints[::-1])]
            labels += [f"{step.chain.name}.constrained{m + 1}" for m in range(len(order) - len(own))]
    axes = pm2e_axes(mech, jac.graph)
    return LabelledMatrix(np.vstack(rows), tuple(labels), axes)


def _row_labels(chain, n: int) -> list[str]:
    return [j.name for j in chain.joints] + [f"{chain.name}.virtual{m + 1}" for m in range(n - chain.connectivity)]


# ----------------------------------------------------------------------------- statics


def leg_wrenches(cfg: Configuration, jac: Pm2eJacobian, torques: dict | None = None) -> dict:
    """W_b: the sum of the wrenches the legs apply on each terminal link (at the analysis point), from
    their springs' torques or from ``torques`` (chain name -> tau, real then virtual joints)."""
    out = {}
    for t in jac.graph.terminal_links:
        W = np.zeros(jac.P[t].shape[0])
        for c in jac.graph.legs[t]:
            s = jac.legs[c.name]
            W += s.inverse_jacobian.T @ (torques[c.name] if torques is not None else chain_torques(cfg, s))
        out[t] = W
    return out


def ee_wrenches_at_origin(jac: Pm2eJacobian, W_n: dict) -> np.ndarray:
    """Eq. 5.62: [W_e1; W_e2] = M_t^T W_n (the wrenches on the end-effectors, about the analysis point)."""
    return sum(jac.B(t).T @ W for t, W in W_n.items())
