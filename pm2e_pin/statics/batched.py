"""Eq. 2.43 and Eq. 6.2 for N poses at once: the batched form of :func:`.pm2e.graph_stiffness`.

The same equations as the single-pose analysis of a mechanism's graph (one end-effector: Eq. 2.43;
two: Eq. 6.2), for the ``thesis`` and ``none`` loading variants, with or without structural
compliance, in any of the frames of :mod:`.frames`. Every small matrix of the single-pose code
gets a leading axis of N poses and every product is one ``matmul``/``einsum`` over it:

- each leg's twists of permission at the analysis point, its twists of restriction (stated in the
  model, or the orthogonal complement of the twists of permission), J_i^-1 = T_i^-1 with the
  conditioning test of :func:`pm2e_pin.kinematics.jacobians.checked_inverse` (Eqs. 2.3-2.6);
- the springs' torques tau = -k (q - q0) and the legs' wrenches J_i^-T tau (Eqs. 2.14, 2.20, 2.27);
- K_qe from the joints' stiffness and the structural compliance at the analysis point
  (Eqs. 2.36-2.39), the elastic part sum B_b^T J_e^-T K_qe J_e^-1 B_b (Eq. 2.59; Eqs. 6.10, 6.19, 6.22);
- the thesis's loading term, each leg's twists differentiated at its attachment point with a_i held
  constant (``loading.loading_form``), or at its base point (``moment_arm="base"``, Sect. 4.2.3);
- for a PM2E: each end-effector serial chain's twist matrix, compliance ratios (Eq. 5.46), the
  P_b = T_k S_b T_k^-1 of M_t (Eqs. 5.47-5.50), the internal chains' stiffness in their constrained
  directions (Eqs. 6.17, 6.23) and the change of M_t (``pm2e._ee_chain_loading``, thesis rule).

What this plan does not cover raises :class:`NotBatchable` when it is made: the ``exact`` variant
(batched by :mod:`.batched_tangent`), and loads, declared end-effector directions and a redundant arm,
which the caller takes by the single-pose route.
Poses where a twist matrix is (nearly) singular or a number is not finite come back with
``ok = False``; the caller asks the single-pose analysis why. A test checks that both routes give
the same K and wrench to 1e-12 at random grid points of every kind of bundled model.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.batched import NotBatchable, Placements, BatchedMechanism, State
from ..kinematics.jacobians import SINGULAR_CONDITION
from ..kinematics.batched_screws import adjoint_to, bracket_form, cross, skew, times, twists_at
from ..labelled import analysis_rows
from ..model.graph import mechanism_graph
from ..model.poses import placement
from .options import DEFAULT_OPTIONS, AnalysisOptions
from .pm2e_jacobian import pm2e_axes
from .redundant import is_redundant_arm

LOADINGS = ("thesis", "none")


@dataclass(frozen=True, eq=False)
class BatchedStiffness:
    """K (N x n x n, in the order of ``axes``) and the wrench (N x n) of N poses; ``ok`` where both
    are defined (no singular twist matrix, every number finite)."""

    K: np.ndarray
    wrench: np.ndarray
    ok: np.ndarray
    axes: tuple


def check_batchable(mech, options: AnalysisOptions) -> None:
    """Raise :class:`NotBatchable`, saying why, for an analysis (``options``,
    :class:`~pm2e_pin.statics.options.AnalysisOptions`) the batched route does not cover."""
    if options.loading not in LOADINGS:
        raise NotBatchable(f"loading '{options.loading}' is the elastic model's (statics/batched_tangent.py)")
    check_batch_covers(mech, options.loads)
    if options.moment_arm != "ee" and len(mech.end_effectors) != 1:
        raise NotBatchable("the base-point moment arm of a PM2E")


def check_batch_covers(mech, loads=None) -> None:
    """What no batched route covers (this module's or the batched ``exact``): :class:`NotBatchable`, saying why."""
    if loads:
        raise NotBatchable("loads are carried by the loaded equilibrium, solved pose by pose")
    if mech.directions:
        raise NotBatchable("declared end-effector directions (the restricted K), analysed pose by pose")
    if is_redundant_arm(mech):
        raise NotBatchable("a redundant serial arm (the compliance route; its self-motion settles pose by pose)")


class BatchedAnalysis:
    """The plan of the batched analysis of one mechanism (its graph, chains, elements), made once."""

    def __init__(self, kin: BatchedMechanism, options: AnalysisOptions = DEFAULT_OPTIONS):
        """The plan for the analysis ``options`` (without loads: :func:`check_batchable`)."""
        mech = kin.mech
        check_batchable(mech, options)
        self.kin, self.mech, self.options = kin, mech, options
        self.loading, self.moment_arm, self.structural, self.torsion, self.frame = (
            options.loading, options.moment_arm, options.structural, options.torsion, options.frame)
        structural, torsion, frame = options.structural, options.torsion, options.frame
        self.graph = mechanism_graph(mech)
        self.one = self.graph.ee2 is None
        #: intermediate terminal link -> (its end-effector serial chain, the steps before it)
        self.position = {link: (m, p) for m, k in enumerate(self.graph.ee_chains)
                         for p, link in enumerate(k.intermediate_links, start=1)}
        self.rows = list(analysis_rows(mech.planar))
        self.dim = len(self.rows)
        self.n = len(mech.end_effectors) * self.dim
        self.axes = pm2e_axes(mech, self.graph)
        self.linear = np.array([not (k < 3) for k in self.rows])  # the translation rows of the analysis space
        self.ee_names = list(mech.end_effectors)
        self.ee_of_link = {e.link: name for name, e in mech.end_effectors.items()}
        self.chain_index = {c.name: k for k, c in enumerate(mech.chains)}
        model = mech.model
        self.coord = {j.joint_id: k for k, j in enumerate(kin.coordinates)}
        for c in mech.chains:
            if c.connectivity > self.dim:
                raise NotBatchable(f"chain '{c.name}' is redundant")
            if structural and c.connectivity < self.dim and not mech.elements_of(c) and \
                    any(c in legs for legs in self.graph.legs.values()):
                raise NotBatchable(f"chain '{c.name}' has constrained directions but no structural compliance")
        self.compliances = {el.name: el.compliance(torsion) for el in mech.elements}
        self.element_frames = {}
        for el in mech.elements:
            if el.frame_id is not None:
                f = model.frames[el.frame_id]
                M = f.placement * el.placement
                self.element_frames[el.name] = (f.parentJoint, M.rotation.copy(), M.translation.copy())
            else:
                self.element_frames[el.name] = (model.parents[el.joint_id], el.placement.rotation.copy(),
                                                el.placement.translation.copy())
        self.measurement = {}
        if frame == "measurement":
            for name, e in mech.end_effectors.items():
                if e.measurement is None:
                    raise NotBatchable(f"end-effector '{name}' has no measurement frame")
                M = placement(*e.measurement)
                self.measurement[name] = (M.rotation.copy(), M.translation.copy())

    # ------------------------------------------------------------------ per chain

    def twists(self, P: Placements, chain) -> np.ndarray:
        """World-origin twists of a chain (N x 6 x C_i), with a ball or point closure's pair
        (:func:`pm2e_pin.kinematics.jacobians.spatial_twists`, batched)."""
        S = self.kin.chain_twists(P, self.chain_index[chain.name])
        if not chain.pair_dofs:
            return S
        p = P.frame(self.kin.closures[self.chain_index[chain.name]].tip)[1]
        axes = np.eye(3) if chain.pair_dofs == 3 else np.eye(3)[:, 2:]
        pair = np.concatenate((np.broadcast_to(axes, (len(p),) + axes.shape),
                               cross(p[:, None, :], axes.T[None]).transpose(0, 2, 1)), axis=1)
        return np.concatenate((S, pair), axis=2)

    def tip(self, P: Placements, chain) -> np.ndarray:
        return P.frame(self.kin.closures[self.chain_index[chain.name]].tip)[1]

    def _row_scale(self, length: np.ndarray) -> np.ndarray:
        """1 for rotational rows, 1/length for linear rows (N x dim), as jacobians._row_scale."""
        return np.where(self.linear[None, :], 1.0 / np.maximum(length, 1e-3)[:, None], 1.0)

    def _condition(self, T: np.ndarray, length: np.ndarray) -> np.ndarray:
        """2-norm condition numbers of twist matrices with linear rows divided by the chain's size."""
        s = np.linalg.svd(T * self._row_scale(length)[:, :, None], compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)

    def _inverse(self, T: np.ndarray, length: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """T^-1 where the Frobenius condition number of the scaled T is at most SINGULAR_CONDITION
        (:func:`pm2e_pin.kinematics.jacobians.checked_inverse`); ``ok`` is cleared elsewhere."""
        good = np.isfinite(T).all(axis=(1, 2))
        Tsafe = np.where(good[:, None, None], T, np.eye(T.shape[1]))
        det_ok = np.abs(np.linalg.det(Tsafe)) > 0
        Tsafe = np.where(det_ok[:, None, None], Tsafe, np.eye(T.shape[1]))
        Tinv = np.linalg.inv(Tsafe)
        scale = self._row_scale(length)
        Ts, Tis = Tsafe * scale[:, :, None], Tinv / scale[:, None, :]
        cond = np.sqrt(np.einsum("nab,nab->n", Ts, Ts) * np.einsum("nab,nab->n", Tis, Tis))
        ok &= good & det_ok & (cond <= SINGULAR_CONDITION)
        return Tinv

    def _complement(self, Tp: np.ndarray) -> np.ndarray:
        """The orthonormal complement of the twists of permission (the default rule of
        :func:`pm2e_pin.kinematics.jacobians.twists_of_restriction`)."""
        C = Tp.shape[2]
        u = np.linalg.svd(np.where(np.isfinite(Tp), Tp, 0.0))[0]
        return u[:, :, C:]

    def _leg(self, P: Placements, chain, ee: str | None, point: np.ndarray, refs: dict, ees: dict, ok):
        """A leg's screws at the analysis point: (S, T, T^-1) (chain_screws, batched)."""
        dim, C = self.dim, chain.connectivity
        S = self.twists(P, chain)
        Tp = twists_at(S, point)[:, self.rows]
        length = np.linalg.norm(P.p[:, chain.base_joint.joint_id] - self.tip(P, chain), axis=1)
        if C < dim:
            ok &= self._condition(Tp, length) <= SINGULAR_CONDITION
            spec = self.mech.restrictions.get(chain.name)
            if spec is not None:
                R = ees[ee][0] if ee is not None else np.broadcast_to(np.eye(3), (len(point), 3, 3))
                given = refs[ee] if ee is not None else point
                tw = np.array(spec.twists, dtype=float).T
                tw6 = np.concatenate((times(R, tw[:3]), times(R, tw[3:])), axis=1)
                Tc = twists_at(tw6, point - given)[:, self.rows]
            else:
                Tc = self._complement(Tp)
            T = np.concatenate((Tp, Tc), axis=2)
        else:
            T = Tp
        return S, T, self._inverse(T, length, ok)

    def _torques(self, state: State, chain, dim: int) -> np.ndarray:
        """tau = -k (q - q0) of the elastic joints with a rest value, 0 elsewhere (Eqs. 2.27, 2.14)."""
        tau = np.zeros((len(state), dim))
        for k, j in enumerate(chain.joints):
            if j.role.elastic and j.role.rest is not None:
                tau[:, k] = -j.role.stiffness * (state.qj[:, self.coord[j.joint_id]] - j.role.rest)
        return tau

    def _compliance(self, P: Placements, elements, point: np.ndarray) -> np.ndarray:
        """Eq. 2.37: the elements' compliances mapped to the points (N x 6 x 6), world axes."""
        N = len(point)
        total = np.zeros((N, 6, 6))
        for el in elements:
            joint, Rl, pl = self.element_frames[el.name]
            Rj, pj = P.R[:, joint], P.p[:, joint]
            Ad = adjoint_to(times(Rj, Rl), pj + times(Rj, pl), point)
            total += Ad @ self.compliances[el.name] @ np.swapaxes(Ad, 1, 2)
        return total

    def _elastic_stiffness(self, P: Placements, chain, Tinv: np.ndarray, point: np.ndarray) -> tuple:
        """(K_qe, J_e^-1): the chain's stiffness in its elastic coordinates (joint_space.elastic_joint_stiffness)."""
        C, dim = chain.connectivity, self.dim
        elastic = chain.elastic + list(range(C, dim))
        k = np.array([j.role.stiffness for j in chain.joints if j.role.elastic], dtype=float)
        Je = Tinv[:, elastic]
        elements = self.mech.elements_of(chain) if self.structural else ()
        if not elements:
            return np.diag(np.concatenate((k, np.zeros(dim - C)))), Je
        Cs = self._compliance(P, elements, point)[:, self.rows][:, :, self.rows]
        Kk = np.diag(np.concatenate((1.0 / k, np.zeros(dim - C))))
        Cq = Kk + Je @ Cs @ np.swapaxes(Je, 1, 2)
        return _safe_inv(Cq), Je

    # ------------------------------------------------------------------ the analysis

    def __call__(self, P: Placements, state: State, ees: dict) -> BatchedStiffness:
        """K and the wrench at N assembled configurations; ``ees``: end-effector name -> (R, p)."""
        N = len(state)
        dim, n = self.dim, self.n
        ok = np.ones(N, dtype=bool)
        refs = {}
        for name, e in self.mech.end_effectors.items():
            R, p = ees[name]
            refs[name] = (np.broadcast_to(np.asarray(e.reference_world, dtype=float), (N, 3)).copy()
                          if e.reference_world is not None else p + times(R, np.asarray(e.reference, dtype=float)))
        point = refs[self.ee_names[0]] if self.one else np.zeros((N, 3))
        ee_chains = [] if self.one else [self._ee_chain(P, k, ok) for k in self.graph.ee_chains]
        Pb = self._P_matrices(ee_chains, N)
        eye = np.eye(dim)

        def B(link):
            if self.one:
                return np.broadcast_to(eye, (N, dim, dim))
            return np.concatenate((eye - Pb[link], Pb[link]), axis=2)

        K_el = np.zeros((N, n, n))
        K_ld = np.zeros((N, n, n))
        W_n = {}
        for t in self.graph.terminal_links:
            Bt = B(t)
            W_t = np.zeros((N, dim))
            for c in self.graph.legs[t]:
                S, T, Tinv = self._leg(P, c, self.ee_of_link.get(t), point, refs, ees, ok)
                tau = self._torques(state, c, dim)
                W = np.einsum("nab,na->nb", Tinv, tau)  # J_i^-T tau
                W_t += W
                Kqe, Je = self._elastic_stiffness(P, c, Tinv, point)
                JeB = Je @ Bt
                K_el += np.swapaxes(JeB, 1, 2) @ Kqe @ JeB
                if self.loading != "none":
                    term = self._leg_loading(P, c, S, Tinv, W, point)
                    K_ld += np.swapaxes(Bt, 1, 2) @ term @ Bt
            W_n[t] = W_t
        if not self.one:
            if self.structural:
                K_el += self._internal_elastic(ee_chains, B)
            if self.loading != "none":
                K_ld += self._ee_chain_loading(ee_chains, Pb, W_n)
        W0 = sum(np.einsum("nab,na->nb", B(t), W) for t, W in W_n.items())
        if self.one and self.frame == "ee":
            K, W = K_el + K_ld, W0
        else:
            Ad = self._frame_adjoint(refs, ees, point)
            AdT = np.swapaxes(Ad, 1, 2)
            K = AdT @ (K_el + K_ld) @ Ad
            W = np.einsum("nba,nb->na", Ad, W0)
        ok &= np.isfinite(K).all(axis=(1, 2)) & np.isfinite(W).all(axis=1)
        return BatchedStiffness(K, W, ok, self.axes)

    def _leg_loading(self, P: Placements, chain, S, Tinv, W, point) -> np.ndarray:
        """The leg's share of Eq. 2.43's first term, J_i^-T G_i J_i^-1 with the real columns of G in
        closed form (loading.chain_loading_term and loading.loading_form, the thesis's rule)."""
        C = chain.connectivity
        N = len(point)
        W6 = np.zeros((N, 6))
        W6[:, self.rows] = W
        if self.moment_arm == "base":
            dP = np.zeros((N, 3, C))
        else:  # the anchor is the attachment point A_i: the velocity of the chain's last frame
            dP = twists_at(S, self.tip(P, chain))[:, 3:]
        W0 = W6.copy()
        W0[:, :3] += cross(point, W6[:, 3:])  # the wrench about the world origin
        lower = np.tril(np.ones((C, C)), -1)
        G = -(np.swapaxes(S, 1, 2) @ bracket_form(W0) @ S) * lower  # serial_loading_form
        G -= np.swapaxes(S[:, :3], 1, 2) @ skew(W6[:, 3:]) @ dP
        J = Tinv[:, :C]
        return np.swapaxes(J, 1, 2) @ G @ J

    def _ee_chain(self, P: Placements, k, ok) -> dict:
        """An end-effector serial chain at the world origin: twists, J_ok^-1, anchor, compliance
        ratios (pm2e_jacobian.ee_chain_screws, batched)."""
        cols, owner = [], []
        for m, step in enumerate(k.steps):
            S = self.twists(P, step.chain)
            cols.append(S if step.forward else -S[:, :, ::-1])
            owner += [m] * step.chain.connectivity
        S6 = np.concatenate(cols, axis=2)
        Tp = S6[:, self.rows]
        N, dim, C = Tp.shape
        if C > dim:
            raise NotBatchable(f"end-effector serial chain {k.name} is redundant")
        T = np.concatenate((Tp, self._complement(Tp)), axis=2) if C < dim else Tp
        e1, e2 = (self.mech.end_effectors[n] for n in self.ee_names)
        b1, b2 = self.mech.bodies[e1.link], self.mech.bodies[e2.link]
        length = np.linalg.norm(P.p[:, b1.joint_id] - P.p[:, b2.joint_id], axis=1)
        Tinv = self._inverse(T, length, ok)
        last = k.steps[-1]
        anchor = self.tip(P, last.chain) if last.forward else P.p[:, last.chain.base_joint.joint_id]
        ratios, compliances = [], []
        if C < dim:
            Wc = Tinv[:, C:]
            for step in k.steps:
                Cs = self._compliance(P, self.mech.elements_of(step.chain), np.zeros((N, 3)))
                Cs = Cs[:, self.rows][:, :, self.rows]
                compliances.append(Wc @ Cs @ np.swapaxes(Wc, 1, 2))
            inv_total = _safe_inv(sum(compliances))
            ok &= np.isfinite(inv_total).all(axis=(1, 2))
            ratios = [Cl @ inv_total for Cl in compliances]
        return {"chain": k, "S": S6, "T": T, "Tinv": Tinv, "owner": owner, "anchor": anchor, "C": C,
                "ratios": ratios, "compliances": compliances}

    def _P_matrices(self, ee_chains: list, N: int) -> dict:
        """P_b for every terminal link (Eqs. 5.47-5.50): EE1 0, EE2 I, the others T_k S_b T_k^-1."""
        dim = self.dim
        out = {self.graph.ee_links[0]: np.zeros((N, dim, dim))}
        if self.one:
            return out
        out[self.graph.ee_links[1]] = np.broadcast_to(np.eye(dim), (N, dim, dim))
        for k, ks in zip(self.graph.ee_chains, ee_chains):
            for p, link in enumerate(k.intermediate_links, start=1):
                Sb = np.zeros((N, dim, dim))
                for j, step in enumerate(ks["owner"]):
                    if step < p:
                        Sb[:, j, j] = 1.0
                C = ks["C"]
                if dim > C:
                    Sb[:, C:, C:] = sum(ks["ratios"][:p])
                out[link] = ks["T"] @ Sb @ ks["Tinv"]
        return out

    def _internal_elastic(self, ee_chains: list, B) -> np.ndarray:
        """The internal chains' stiffness in the constrained directions (Eqs. 6.17, 5.58, 6.23)."""
        K = 0.0
        for k, ks in zip(self.graph.ee_chains, ee_chains):
            if ks["C"] == self.dim:
                continue
            Wc = ks["Tinv"][:, ks["C"]:]
            for step, Cl in zip(k.steps, ks["compliances"]):
                Je = Wc @ (B(step.exit) - B(step.entry))
                K = K + np.swapaxes(Je, 1, 2) @ _safe_inv(Cl) @ Je
        return K

    def _ee_chain_loading(self, ee_chains: list, Pb: dict, W_n: dict) -> np.ndarray:
        """-d(M_t^T)/dx W_n with the thesis's rates: each end-effector serial chain's twists
        differentiated through its joint angles, at its end on EE2 (pm2e._ee_chain_loading and
        pm2e._ee_chain_thesis_rates, batched)."""
        dim, n = self.dim, self.n
        K = np.zeros((len(next(iter(W_n.values()))), n, n))
        for idx, ks in enumerate(ee_chains):
            links = [(b, p) for b, (m, p) in self.position.items() if m == idx]
            if not links:
                continue
            S, Tinv, C = ks["S"], ks["Tinv"], ks["C"]
            N = len(S)
            dq = np.concatenate((-Tinv[:, :C], Tinv[:, :C]), axis=2)  # J_ok^-1 (t_e2 - t_e1), real rows
            D = _brackets(S)  # D[:, :, j, i] = [S_i, S_j], i before j
            D *= np.tril(np.ones((C, C)), -1)[None, None]
            dP = twists_at(S, ks["anchor"])[:, 3:]
            D[:, 3:] += cross(np.swapaxes(S[:, :3], 1, 2)[:, :, None, :],
                              np.swapaxes(dP, 1, 2)[:, None, :, :]).transpose(0, 3, 1, 2)
            dTq = np.zeros((N, dim, dim, C))
            dTq[:, :, :C] = D[:, self.rows]
            Y = np.einsum("najk,nkm,njb->nmab", dTq, dq, Tinv)  # dT_k T_k^-1, per displacement m
            for b, _ in links:
                Pm = Pb[b][:, None]
                g = np.einsum("nmab,na->nmb", Y @ Pm - Pm @ Y, W_n[b])  # dP^T W_b
                K[:, :dim, :] += np.swapaxes(g, 1, 2)
                K[:, dim:, :] -= np.swapaxes(g, 1, 2)
        return K

    def _frame_adjoint(self, refs: dict, ees: dict, point: np.ndarray) -> np.ndarray:
        """Eq. 6.26's block-diagonal Ad from the frames of ``self.frame`` to the analysis point."""
        N, dim = len(point), self.dim
        Ad = np.zeros((N, self.n, self.n))
        for i, name in enumerate(self.ee_names):
            if self.frame == "world":
                R, p = np.broadcast_to(np.eye(3), (N, 3, 3)), np.zeros((N, 3))
            elif self.frame == "ee":
                R, p = np.broadcast_to(np.eye(3), (N, 3, 3)), refs[name]
            else:
                Re, pe = ees[name]
                Rm, pm = self.measurement[name]
                R, p = times(Re, Rm), pe + times(Re, pm)
            block = adjoint_to(np.ascontiguousarray(R), p, point)[:, self.rows][:, :, self.rows]
            Ad[:, i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] = block
        return Ad


def _brackets(S: np.ndarray) -> np.ndarray:
    """All Lie brackets [S_i, S_j] of a batch of twist matrices (N x 6 x C): out[:, :, j, i] (N x 6 x C x C)
    (:func:`pm2e_pin.kinematics.screws.brackets`, batched)."""
    w = np.swapaxes(S[:, :3], 1, 2)  # N x C x 3
    v = np.swapaxes(S[:, 3:], 1, 2)
    wi, vi = w[:, None, :, :], v[:, None, :, :]  # index i along axis 2
    wj, vj = w[:, :, None, :], v[:, :, None, :]  # index j along axis 1
    rot = cross(wi, wj)
    lin = cross(wi, vj) - cross(wj, vi)
    return np.concatenate((rot, lin), axis=3).transpose(0, 3, 1, 2)


def _safe_inv(A: np.ndarray) -> np.ndarray:
    """Batched inverses; a singular or non-finite matrix gives NaN (the pose is then not ok)."""
    good = np.isfinite(A).all(axis=(1, 2))
    As = np.where(good[:, None, None], A, np.eye(A.shape[1]))
    out = np.full_like(As, np.nan)
    try:
        out[:] = np.linalg.inv(As)
    except np.linalg.LinAlgError:
        for k in range(len(As)):
            try:
                out[k] = np.linalg.inv(As[k])
            except np.linalg.LinAlgError:
                pass
    out[~good] = np.nan
    return out
