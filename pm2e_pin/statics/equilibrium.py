"""Equilibrium of the elastic model (:mod:`.elastic`) for batches of poses, and its tangent stiffness.

The unknowns are the increments of the coordinates that are neither held (servos holding a
position, locked joints, branches that carry nothing) nor prescribed (the end-effectors held at
the pose), and every closure's wrench: a weld's wrench lambda on its a side (its b side takes
-lambda), a point closure's force f through its point. The equations are, per coordinate, the
balance of virtual work (Eq. 2.12 one coordinate at a time)

    t_k . Lambda_k + tau_k = 0,    Lambda_k = the sum of the wrenches on what coordinate k moves

(tau_k = -dU/dy_k plus given joint torques; wrenches at the world origin, thesis order) and, per
closure, that its two frames meet. Linearised at a state, with u the unknowns and V the prescribed
coordinates, they read A du + B dV = -R; the wrenches the mechanism applies on the prescribed
coordinates are W (their balances), and the tangent stiffness at the world origin is
K_O = -dW/dV = Y A^-1 B - Z (the implicit function theorem). The Jacobian holds

    -H       the springs: joint stiffnesses and the elements' K_eta        (Eqs. 2.27, 3.12)
    G        Lambda_k . [t_l, t_k] for l above k (the twists turning), within an element the
             change of its J_r, and t_k . Gamma_s t_l for every force s at a point that both move
             (weights, dead end-effector loads, point closures' forces): the load terms; without
             them, the elastic part of K
    C, C^T   the closures' first order and their wrenches' work: B_s^T t_l, B_s the wrench a
             closure's unit wrench or force puts on its side s (a point's: [[p]x; I])

Everything is computed for a batch of N poses at once (a leading axis), Pinocchio's rigid
kinematics pose by pose; every derivative is exact at any state (tests/statics/test_equilibrium.py),
but a weld's first order, exact where the weld is closed.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import SingularityError, StiffnessError
from ..kinematics.screws import to_pinocchio
from ..kinematics.batched_screws import ads, right_jacobian_form_derivatives, skew
from ..labelled import axes_for
from .deformed import Kinematics, deformed_kinematics, rigid_data
from .elastic import ElasticModel, ElasticState, chain_coordinates, coupling_terms
from .loads import Loads, weight_rate


class RigidChainError(StiffnessError):
    """A chain with fewer coordinates than its closure constrains, and no structural compliance,
    runs between two held bodies: its stiffness in the constrained directions is infinite, and the
    elastic model has no solution (the rigid-leg analysis still has one)."""


def check_rigid_chains(em: ElasticModel, free_ees: bool) -> None:
    """:class:`RigidChainError` where a chain with fewer coordinates than its closure's rows runs
    between two bodies that are not free (the base, held end-effectors)."""
    mech = em.mech
    free = {b.name for b in mech.bodies.values() if not b.is_base and (free_ees or b.end_effector is None)}
    if free_ees:
        free |= {e.link for e in mech.end_effectors.values()}
    for cl in em.closures:
        if cl.chain < 0:
            continue
        chain = mech.chains[cl.chain]
        if chain_coordinates(em, cl.chain) < len(cl.rows) and chain.start not in free and chain.end not in free:
            raise RigidChainError(mech.files, f"chain '{chain.name}'",
                                  f"has {chain.connectivity} joints and no structural compliance for a "
                                  f"{em.m}-dimensional analysis: its stiffness in the constrained "
                                  "directions is infinite; add <pm2e:beam>, <pm2e:cross_flexure> or <pm2e:compliance> "
                                  "elements, or analyse without structural compliance")


# ----------------------------------------------------------------------------- the problem


@dataclass(frozen=True, eq=False)
class Problem:
    """Which coordinates are unknown, held (increment zero) or prescribed (given twists). The full
    layout of equations and variables is every coordinate, then every closure's components (its
    rows); the unknowns are the unknown coordinates and every closure's components."""

    em: ElasticModel
    unknown: np.ndarray  # coordinates solved for
    held: np.ndarray  # coordinates kept at their value
    prescribed: np.ndarray  # coordinates whose twist is given: the held end-effectors' (their order, m each)
    free_ees: bool
    dropped: tuple = ()  # closure components (full layout) whose equations are redundant: left out, wrench zero

    @cached_property
    def closure_columns(self) -> tuple:
        """Per closure, the slice of its components in the full layout."""
        out, start = [], self.em.n
        for cl in self.em.closures:
            out.append(slice(start, start + len(cl.rows)))
            start += len(cl.rows)
        return tuple(out)

    @cached_property
    def full(self) -> int:
        return self.em.n + sum(len(cl.rows) for cl in self.em.closures)

    @cached_property
    def equations(self) -> np.ndarray:
        """The places in the full layout of the unknowns (and of their equations)."""
        components = [k for k in range(self.em.n, self.full) if k not in set(self.dropped)]
        return np.concatenate((self.unknown, np.array(components, dtype=int)))

    @property
    def size(self) -> int:
        return len(self.equations)


def problem(em: ElasticModel, free_ees: bool = False, held: frozenset = frozenset(), dropped: tuple = ()) -> Problem:
    """The end-effectors held at the pose (``free_ees`` False) or free; ``held``: names of 1-DoF
    joints kept at their value; ``dropped``: redundant closure equations (cached per model)."""
    key = ("problem", free_ees, frozenset(held), tuple(dropped))
    if key not in em.cache:
        em.cache[key] = _problem(em, free_ees, frozenset(held), tuple(dropped))
    return em.cache[key]


def redundant_components(pb: Problem, ev: Evaluation, tol: float = 1e-9, strict: bool = True) -> tuple:
    """The closure components (full layout) whose first order, over the unknown coordinates, depends
    linearly on the components before them, at the first pose of the evaluation: a 6-D weld on a
    planar loop has three, two ball closures on one rigid body one. Their equations repeat the others'
    and their wrenches are statically indeterminate: they are left out, their wrench zero
    (rank-revealing, in the model's order). A dependent component that the prescribed motions (the held
    end-effectors) do not satisfy is a direction the end-effectors cannot move in at all: their K is
    infinite there (a serial arm at a singular pose, an end-effector with fewer freedoms), which is an
    error naming the closure (their compliance is finite: ``--compliance``), unless not ``strict``: the
    equilibrium at the held pose itself is still defined (the compliance's hold), only K is not."""
    em = pb.em
    J = jacobian(pb, ev, load_terms=False)[0][em.n:]
    U, P = J[:, pb.unknown], J[:, pb.prescribed]
    if not len(U):
        return ()
    s = np.linalg.svd(U, compute_uv=False)
    if len(s) == len(U) and s.min() > tol * s.max():  # independent (the usual case): nothing to take out
        return ()
    kept, out = [], []
    scale = float(np.linalg.norm(U, axis=1).max())  # a row of round-off (1e-17 beside 1) is a zero row
    for i, (u, p) in enumerate(zip(U, P)):
        norm = np.linalg.norm(u)
        if kept:
            alpha = np.linalg.lstsq(U[kept].T, u, rcond=None)[0]
            residual, p_residual = u - alpha @ U[kept], p - alpha @ P[kept]
        else:
            residual, p_residual = u, p
        if np.linalg.norm(residual) > tol * max(norm, scale) and norm > 0:
            kept.append(i)
            continue
        if strict and np.linalg.norm(p_residual) > tol * max(np.linalg.norm(p), norm, 1.0):
            cl = next(c for c, cols in zip(em.closures, pb.closure_columns) if cols.start <= em.n + i < cols.stop)
            raise SingularityError(em.mech.files, f"closure '{cl.name}'", "the held end-effectors cannot move in one "
                                 "of its directions at this pose (a singular pose, or an end-effector with fewer "
                                 "freedoms): K is infinite there; its compliance is finite (--compliance)")
        out.append(em.n + i)
    return tuple(out)


def idle_joints(pb: Problem, ev: Evaluation, tol: float = 1e-9) -> frozenset:
    """The zero-stiffness joints to hold so that no *idle* motion is left: a motion the closures allow
    (their first order over the unknowns, at the first pose), that no spring resists and that moves no
    end-effector (a rod's spin between two ball joints, two coaxial revolutes in series). It carries no
    load and leaves K and C unchanged, but makes the equations singular: holding one joint per idle
    freedom (column-pivoted Gram-Schmidt on the idle basis, over the zero-stiffness joints) removes it
    exactly.
    A motion nothing resists that does move an end-effector is not idle (it stays an error)."""
    em = pb.em
    u = pb.unknown
    U = jacobian(pb, ev, load_terms=False)[0][em.n:][:, u]
    H = em.stiffness[np.ix_(u, u)]
    ee = set()
    for name in em.mech.end_effectors:
        ee |= {em.first_coordinate(name) + r for r in em.rows}
    E = np.eye(len(u))[[i for i, k in enumerate(u) if k in ee]]
    blocks = [B / np.abs(B).max() for B in (U, H, E) if B.size and np.abs(B).max() > 0]
    if not blocks:
        return frozenset()
    _, s, Vt = np.linalg.svd(np.vstack(blocks))
    rank = int((s > tol * s.max()).sum()) if s.size and s.max() > 0 else 0
    S = Vt[rank:]  # rows: a basis of the idle motions
    if not len(S):
        return frozenset()
    name_of = {k: n for n, k in em.joint_coordinate.items()}
    candidates = [i for i, k in enumerate(u) if k in name_of and em.kind[k] == "joint" and not H[i].any()]
    A = S[:, candidates].copy()  # column-pivoted Gram-Schmidt: the joints whose columns span the idle space
    first = float(np.linalg.norm(A, axis=0).max(initial=0.0))
    chosen = []
    for _ in range(len(S)):
        norms = np.linalg.norm(A, axis=0)
        j = int(np.argmax(norms)) if norms.size else 0
        if not norms.size or norms[j] <= tol * max(first, 1e-300):
            return frozenset()  # the idle motions are not all motions of joints: left to the singular solve's error
        chosen.append(j)
        v = A[:, j] / norms[j]
        A -= np.outer(v, v @ A)
    return frozenset(name_of[u[candidates[j]]] for j in chosen)


def _problem(em: ElasticModel, free_ees: bool, held: frozenset, dropped: tuple = ()) -> Problem:
    kept = [em.joint_coordinate[name] for name in set(held) | set(em.dangling) | set(em.locked)]
    for k in list(em.bodies.values()) + [k for _, k in em.targets.values()]:
        kept += [k + r for r in range(6) if r not in em.rows]  # a planar analysis: out-of-plane twists stay zero
    given = [] if free_ees else [em.first_coordinate(name) + r for name in em.mech.end_effectors for r in em.rows]
    taken = set(kept) | set(given)
    unknown = [k for k in range(em.n) if k not in taken]
    return Problem(em, np.array(unknown, dtype=int), np.array(sorted(set(kept)), dtype=int),
                   np.array(given, dtype=int), free_ees, dropped)


# ----------------------------------------------------------------------------- wrenches at points


@dataclass(frozen=True, eq=False)
class Sources:
    """The wrenches on the mechanism for a batch, each on what some coordinates move: ``moves``
    (sources x n), ``W`` (N x sources x 6, at the origin) and, for a force at a point, ``rates``
    (N x sources x 6 x 6: Gamma, the change of W as the point moves by a twist at the origin; zero
    for a weld's wrench, which keeps its line)."""

    moves: np.ndarray
    W: np.ndarray
    rates: np.ndarray


def closure_bases(em: ElasticModel, kin: Kinematics) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per closure, (B_a, B_b): N x 6 x r, the wrench at the origin that each of its components puts on
    its a side and (with the opposite sign) on its b side: a weld's rows; a point's force through the
    point, [[p]x; I]."""
    N = len(kin.twists)
    out = []
    for i, cl in enumerate(em.closures):
        E = np.eye(6)[:, list(cl.rows)]
        if cl.kind == "coupling":  # no wrench: a force on joint coordinates (coupling_rows)
            B = np.zeros((N, 6, 1))
            out.append((B, B))
            continue
        if cl.kind == "weld":
            B = np.broadcast_to(E, (N, 6, len(cl.rows)))
            out.append((B, B))
            continue
        sides = []
        for s in (0, 1):
            B = np.zeros((N, 6, 3))
            B[:, :3] = skew(kin.points[:, i, s])
            B[:, 3:] = np.eye(3)
            sides.append(B[:, :, [r - 3 for r in cl.rows]])
        out.append(tuple(sides))
    return out


def sources(pb: Problem, state: ElasticState, kin: Kinematics, bases: list, loads: Loads,
            reference_local: dict) -> Sources:
    """Every wrench on the mechanism: the closures' (both sides), the weights of the massive bodies
    (gravity) and the given wrenches on free end-effectors (dead loads at their reference points)."""
    em = pb.em
    N = state.size
    moves, W, rates = [], [], []

    def point(node, f, c, sign=1.0):
        moves.append(em.moves[node])
        W.append(sign * np.concatenate((np.cross(c, f), f), axis=1))
        rates.append(sign * weight_rate(f, c))

    for i, cl in enumerate(em.closures):
        f = state.lam[:, i, list(cl.rows)]
        if cl.kind == "coupling":
            continue
        if cl.kind == "weld":
            for node, sign in ((cl.a_node, 1.0), (cl.b_node, -1.0)):
                moves.append(em.moves[node])
                W.append(sign * np.einsum("nij,nj->ni", bases[i][0], f))
                rates.append(np.zeros((N, 6, 6)))
        else:
            f3 = np.zeros((N, 3))
            f3[:, [r - 3 for r in cl.rows]] = f
            point(cl.a_node, f3, kin.points[:, i, 0])
            point(cl.b_node, f3, kin.points[:, i, 1], -1.0)
    if loads.gravity is not None:
        g = np.asarray(loads.gravity, dtype=float)
        for w, (node, jid) in enumerate(em.weights):
            point(node, np.broadcast_to(em.mech.model.inertias[jid].mass * g, (N, 3)), kin.coms[:, w])
    if pb.free_ees and loads.wrenches:
        names = list(em.ee_nodes)
        for name, w in loads.wrenches.items():
            M = kin.ee_placements[:, names.index(name)]
            r = M[:, :3, :3] @ reference_local[name] + M[:, :3, 3]
            w = np.broadcast_to(np.asarray(w, dtype=float), (N, 6))
            point(em.ee_nodes[name], w[:, 3:], r)
            W[-1] = W[-1] + np.concatenate((w[:, :3], np.zeros((N, 3))), axis=1)  # the given moment
    if not moves:
        return Sources(np.zeros((0, em.n)), np.zeros((N, 0, 6)), np.zeros((N, 0, 6, 6)))
    return Sources(np.array(moves), np.stack(W, axis=1), np.stack(rates, axis=1))


# ----------------------------------------------------------------------------- one evaluation


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The equations for a batch of states: the full residual (every balance, every closure), the
    transmitted wrenches Lambda and what the Jacobian is made of."""

    state: ElasticState
    kin: Kinematics
    tau: np.ndarray  # N x n: the springs' and given torques
    Lam: np.ndarray  # N x 6 x n
    balances: np.ndarray  # N x n: t_k . Lambda_k + tau_k
    R_full: np.ndarray  # N x full: every balance, then every closure's rows
    sources: Sources
    bases: list  # closure_bases
    wrench_scale: np.ndarray  # N: the largest closure wrench or coordinate torque
    couplings: list  # coupling_rows


def evaluate(pb: Problem, state: ElasticState, rest: np.ndarray, loads: Loads, reference_local: dict,
             data: pin.Data) -> Evaluation:
    """The equilibrium equations for the batch of states; ``rest``: N x n, the springs' rest values
    at the joint coordinates (zero elsewhere); ``data``: a Pinocchio Data of the model to work in."""
    em = pb.em
    kin = deformed_kinematics(em, state, rigid_data(em, state.q, data))
    bases = closure_bases(em, kin)
    src = sources(pb, state, kin, bases, loads, reference_local)
    Lam = np.einsum("nsi,sk->nik", src.W, src.moves)
    tau = _torques(em, state, rest, loads)
    balances = np.einsum("nik,nik->nk", kin.twists, Lam) + tau
    couplings = coupling_rows(em, state)
    for i, C, _ in couplings:  # a coupling's multiplier mu: its force mu c
        balances += state.lam[:, i, :1] * C
    R_full = np.concatenate([balances] + [kin.closures[:, i, list(cl.rows)] for i, cl in enumerate(em.closures)],
                            axis=1)
    scale = np.maximum(np.abs(state.lam).max(axis=(1, 2), initial=0.0), np.abs(tau).max(axis=1, initial=0.0))
    return Evaluation(state, kin, tau, Lam, balances, R_full, src, bases, scale, couplings)


def _torques(em: ElasticModel, state: ElasticState, rest: np.ndarray, loads: Loads) -> np.ndarray:
    """tau of every coordinate: -k (q - q0) plus given torques for joints (Eq. 2.27), -K_eta eta for
    elements (Eq. 3.12)."""
    tau = np.zeros((state.size, em.n))
    if em.joints:
        k, _, iq, _ = (np.array(x, dtype=int) for x in zip(*em.joints))
        tau[:, k] = -em.joint_stiffness[k] * (state.q[:, iq] - rest[:, k])
    for name, value in loads.torques.items():
        if name in em.joint_coordinate:
            tau[:, em.joint_coordinate[name]] += value
    if em.elements:
        ec = em.element_coordinates
        tau[:, ec] = -state.eta @ em.stiffness[np.ix_(ec, ec)].T
    for i, t in enumerate(em.tendons):  # -k (c . q - rest) c
        iq = [em.joints_by_coordinate[k] for k in t.coordinates]
        stretch = state.q[:, iq] @ t.coefs - rest[:, em.n + i]
        tau[:, t.coordinates] -= t.stiffness * stretch[:, None] * t.coefs
    return tau


def coupling_rows(em: ElasticModel, state: ElasticState) -> list:
    """Per coupling (its index among the closures, then its first order c = dg/dy, N x n, and its
    second derivative along the followed coordinate, N): g = q_a - poly(q_b), so c = e_a - poly' e_b."""
    out = []
    for i, cl in enumerate(em.closures):
        if cl.kind != "coupling":
            continue
        _, first, second = coupling_terms(em, cl, state.q)
        C = np.zeros((state.size, em.n))
        C[:, cl.a] = 1.0
        if cl.b is not None:
            C[:, cl.b] += first
        out.append((i, C, second))
    return out


def jacobian(pb: Problem, ev: Evaluation, load_terms: bool = True) -> np.ndarray:
    """The Jacobian of every balance and closure with respect to every coordinate and closure
    component (N x full x full, the full layout of :class:`Problem`); ``load_terms`` False: its
    elastic part (-H and the closures)."""
    em = pb.em
    N, n = ev.state.size, em.n
    T = ev.kin.twists
    J = np.zeros((N, pb.full, pb.full))
    J[:, :n, :n] = -em.stiffness
    for cl, cols, (Ba, Bb) in zip(em.closures, pb.closure_columns, ev.bases):
        if cl.kind == "coupling":
            continue
        C = (em.moves[cl.a_node] * (np.swapaxes(Ba, 1, 2) @ T) - em.moves[cl.b_node] * (np.swapaxes(Bb, 1, 2) @ T))
        J[:, cols, :n] = C
        J[:, :n, cols] = np.swapaxes(C, 1, 2)
    for i, C, second in ev.couplings:
        col = pb.closure_columns[i].start
        J[:, col, :n] = C
        J[:, :n, col] = C
        if load_terms and em.closures[i].b is not None:  # mu d2g/dy_b^2
            b = em.closures[i].b
            J[:, b, b] += ev.state.lam[:, i, 0] * second
    if load_terms:
        J[:, :n, :n] += load_term_matrix(em, ev)
    return J


def load_term_matrix(em: ElasticModel, ev: Evaluation) -> np.ndarray:
    """G: N x n x n, the load terms of the balances' Jacobian (see the module docstring)."""
    T, Lam = ev.kin.twists, ev.Lam
    N, n = T.shape[0], em.n
    adT = ads(np.swapaxes(T, 1, 2).reshape(-1, 6)).reshape(N, n, 6, 6)
    Q = -np.einsum("nkji,njk->nki", adT, Lam)  # Q_k = -ad(t_k)^T Lambda_k: Lambda_k . [t_l, t_k] = t_l . Q_k
    G = np.einsum("nki,nil->nkl", Q, T) * em.upstream
    if em.elements:
        _add_element_forms(em, ev, G)
    src = ev.sources
    for s in range(len(src.moves)):  # a force at a point moving with both coordinates: t_k . Gamma t_l
        if not src.rates[:, s].any():
            continue
        idx = np.flatnonzero(src.moves[s])
        Ti = T[:, :, idx]
        G[:, idx[:, None], idx[None, :]] += np.swapaxes(Ti, 1, 2) @ src.rates[:, s] @ Ti
    return G


def _add_element_forms(em: ElasticModel, ev: Evaluation, G: np.ndarray) -> None:
    """Within each element (twists Ad(F exp(delta)) J_r(delta) U), the change of J_r:
    [a, b] += Lambda_e . Ad(F exp(delta)) (dJ_r / d eta_b) U e_a."""
    N = G.shape[0]
    firsts = np.array([e.first for e in em.elements], dtype=int)
    Lam_e = np.swapaxes(ev.Lam[:, :, firsts], 1, 2)  # N x elements x 6
    mus = np.einsum("neji,nej->nei", ev.kin.element_adjoints, Lam_e)  # in each element's frame
    D = right_jacobian_form_derivatives(ev.kin.deformations.reshape(-1, 6), mus.reshape(-1, 6))
    U = em.element_plan.U
    forms = np.swapaxes(U, 1, 2)[None] @ np.swapaxes(D.reshape(N, len(em.elements), 6, 6), 2, 3) @ U[None]
    for i, e in enumerate(em.elements):
        s = slice(e.first, e.first + e.size)
        G[:, s, s] += forms[:, i, :e.size, :e.size]


def hold_undeclared_directions(pb: Problem, ev: Evaluation, reference_local: dict, R, J, dR=None) -> bool:
    """A free end-effector that declares its directions (``directions="x y"``: a point) is held in
    the others, as its K is (:mod:`.subspace`): its balance is taken about its reference point and
    the balance along each undeclared direction is replaced by that twist component staying zero
    (its wrench there goes to the constraint). Changes R, J and the columns dR (full layout) in place;
    False when no end-effector does."""
    em = pb.em
    mech = em.mech
    declaring = [name for name in mech.end_effectors if name in mech.directions] if pb.free_ees else []
    rows, axes, names = list(em.rows), axes_for(mech.planar), list(em.ee_nodes)
    for name in declaring:
        block = em.first_coordinate(name) + np.array(rows)
        M = ev.kin.ee_placements[:, names.index(name)]
        p = M[:, :3, :3] @ reference_local[name] + M[:, :3, 3]  # N x 3
        S = np.broadcast_to(np.eye(6), (len(p), 6, 6)).copy()
        S[:, :3, 3:] = -skew(p)  # a wrench at the origin -> about the reference point
        X = np.broadcast_to(np.eye(6), (len(p), 6, 6)).copy()
        X[:, 3:, :3] = -skew(p)  # a twist at the origin -> at the reference point: v + w x p
        S, X = S[:, rows][:, :, rows], X[:, rows][:, :, rows]
        undeclared = [block[i] for i, axis in enumerate(axes) if axis not in mech.directions[name]]
        if R is not None:
            R[:, block] = np.einsum("nij,nj->ni", S, R[:, block])
            R[:, undeclared] = 0.0
        if J is not None:
            J[:, block] = S @ J[:, block]
            for i, axis in enumerate(axes):
                if axis not in mech.directions[name]:
                    J[:, block[i]] = 0.0
                    J[:, block[i], block] = X[:, i]
        if dR is not None:
            dR[:, block] = S @ dR[:, block]
            dR[:, undeclared] = 0.0
    return bool(declaring)


# ----------------------------------------------------------------------------- steps


def apply_step(pb: Problem, state: ElasticState, du: np.ndarray, data: pin.Data) -> ElasticState:
    """The states moved by the increments ``du`` of the unknowns (N x size): joints and bodies through
    Pinocchio's integrate, targets by exp, element coordinates and closure components added."""
    em = pb.em
    model = em.mech.model
    N = state.size
    dy = np.zeros((N, pb.full))
    dy[:, pb.equations] = du
    q = state.q.copy()
    for n in range(N):
        dv = np.zeros(model.nv)
        for k, _, _, iv in em.joints:
            dv[iv] = dy[n, k]
        if em.bodies:
            pin.forwardKinematics(model, data, state.q[n])
            for jid, k in em.bodies.items():  # a world twist V at the origin, in the body's frame
                s = model.idx_vs[jid]
                dv[s:s + 6] = data.oMi[jid].actInv(pin.Motion(to_pinocchio(dy[n, k:k + 6]))).vector
        q[n] = pin.integrate(model, state.q[n], dv)
    targets = state.targets.copy()
    for t, (_, k) in enumerate(em.targets.values()):
        for n in range(N):
            targets[n, t] = (pin.exp6(pin.Motion(to_pinocchio(dy[n, k:k + 6]))) * pin.SE3(targets[n, t])).homogeneous
    eta = state.eta + dy[:, em.element_coordinates] if em.elements else state.eta
    lam = state.lam.copy()
    for i, (cl, cols) in enumerate(zip(em.closures, pb.closure_columns)):
        lam[:, i, list(cl.rows)] += dy[:, cols]
    return ElasticState(q, eta, lam, targets)
