"""Equilibrium of the elastic tree model (:mod:`.elastic_model`) for stacks of poses, and its tangent.

The unknowns are the increments of the coordinates that are neither held (servos holding a
position, locked joints) nor prescribed (the end-effectors held at the pose), and every closure's
wrench lambda (the wrench on the closure's a side; its b side takes -lambda). The equations are,
per coordinate, the balance of virtual work (Eq. 2.12 one coordinate at a time)

    t_k . Lambda_k + tau_k = 0,    Lambda_k = sum of the wrenches on what coordinate k moves

(tau_k = -dU/dy_k plus given joint torques; wrenches at the world origin, thesis order) and, per
closure, that its two frames meet. Linearised at a state, with u the unknowns and V the prescribed
coordinates, they read A du + B dV = -R; the wrenches the mechanism applies on the prescribed
coordinates are W (their balances), and the tangent stiffness at the world origin is
K_O = -dW/dV = Y A^-1 B - Z (the implicit function theorem). The Jacobian holds

    -H       the springs: joint stiffnesses and the elements' K_eta        (Eqs. 2.27, 3.12)
    G        Lambda_k . [t_l, t_k] for l above k (the twists turning), within an element the
             change of its J_r, and t_k . Gamma_s t_l for every point load s (weights, dead
             end-effector loads) that both move: the load terms; without them, the elastic part
    C, C^T   the closures' twists (the wrenches' work, and the closures' first order)

Everything is computed for a stack of N poses at once (a leading axis), Pinocchio's rigid
kinematics pose by pose.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.screws import to_pinocchio
from ..kinematics.stacked import ads, exp3, right_jacobian_form_derivatives, skew
from ..labelled import axes_for
from .loads import NO_LOADS, Loads, weight_rate
from .elastic import PAIR_AXES, ElasticModel, ElasticState, Kinematics, chain_coordinates, deformed_kinematics, rigid_data

NEWTON_TOL = 1e-13  # relative: closures in m and rad, balances relative to the largest wrench
MAX_ITER = 30
ROUND_OFF_FLOOR = 1e-9
STALL = 3


# ----------------------------------------------------------------------------- the problem


class RigidChainError(StiffnessError):
    """A chain with fewer coordinates than the analysis space and no structural compliance runs
    between two held bodies: its stiffness in the constrained directions is infinite, and the
    elastic model has no solution (the rigid-leg analysis still has one)."""


def check_rigid_chains(em: ElasticModel, free_ees: bool) -> None:
    """:class:`RigidChainError` where a chain with fewer coordinates than the analysis space runs
    between two bodies that are not free (the base, held end-effectors)."""
    mech = em.mech
    free = {b.name for b in mech.bodies.values() if not b.is_base and (free_ees or b.end_effector is None)}
    if free_ees:
        free |= {e.link for e in mech.end_effectors.values()}
    for c, chain in enumerate(mech.chains):
        if chain_coordinates(em, c) < em.m and chain.start not in free and chain.end not in free:
            raise RigidChainError(mech.files, f"chain '{chain.name}'",
                                  f"has {chain.connectivity} joints and no structural compliance for a "
                                  f"{em.m}-dimensional analysis: its stiffness in the constrained "
                                  "directions is infinite; add <pm2e:beam>, <pm2e:cross_flexure> or <pm2e:compliance> "
                                  "elements, or analyse without structural compliance")


@dataclass(frozen=True, eq=False)
class Problem:
    """Which coordinates are unknown, held (increment zero) or prescribed (given twists), and the
    layout of the unknowns: the unknown coordinates, then every closure's m wrench components."""

    em: ElasticModel
    unknown: np.ndarray  # coordinates solved for
    held: np.ndarray  # coordinates kept at their value (servos, locks, a planar model's out-of-plane ones)
    prescribed: np.ndarray  # coordinates whose twist is given: the held end-effectors' (their order, m each)

    @property
    def m(self) -> int:
        return self.em.m

    @cached_property
    def size(self) -> int:
        return len(self.unknown) + self.m * len(self.em.closures)

    @cached_property
    def lam_index(self) -> np.ndarray:
        """closures x m: the place of each closure's wrench components among the unknowns."""
        return len(self.unknown) + np.arange(self.m * len(self.em.closures)).reshape(-1, self.m)

    @cached_property
    def equations(self) -> np.ndarray:
        """The rows (and columns) of the full Jacobian that are the unknowns' equations (and unknowns):
        the unknown coordinates, then every closure wrench."""
        n = self.em.n
        return np.concatenate((self.unknown, n + np.arange(self.size - len(self.unknown))))

    @cached_property
    def closure_moves(self) -> np.ndarray:
        """closures x n: +1 where a coordinate moves the closure's a frame, -1 its b frame (C's pattern)."""
        em = self.em
        return np.array([em.moves[cl.a_node] - em.moves[cl.b_node] for cl in em.closures]).reshape(-1, em.n)


def problem(em: ElasticModel, free_ees: bool = False, held: frozenset = frozenset()) -> Problem:
    """The end-effectors held at the pose (``free_ees`` False) or free; ``held``: names of 1-DoF
    joints kept at their value (cached per model)."""
    key = ("problem", free_ees, frozenset(held))
    if key not in em.cache:
        em.cache[key] = _problem(em, free_ees, frozenset(held))
    return em.cache[key]


def _problem(em: ElasticModel, free_ees: bool, held: frozenset) -> Problem:
    rows = set(em.rows)
    kept, given = [], []
    for name in held:
        kept.append(em.joint_coordinate[name])
    body_of = {em.node_of_joint[jid]: k for jid, k in em.bodies.items()}
    ee_first = {}
    for name, node in em.ee_nodes.items():
        ee_first[name] = em.targets[name][1] if name in em.targets else body_of[node]
    firsts = list(em.bodies.values()) + [k for _, k in em.targets.values()]
    for k in firsts:  # a planar analysis: a body's out-of-plane twists stay zero
        kept += [k + r for r in range(6) if r not in rows]
    if not free_ees:
        for name in em.mech.end_effectors:
            k = ee_first[name]
            given += [k + r for r in em.rows]
    taken = set(kept) | set(given)
    unknown = [k for k in range(em.n) if k not in taken]
    return Problem(em, np.array(unknown, dtype=int), np.array(sorted(set(kept)), dtype=int),
                   np.array(given, dtype=int))


# ----------------------------------------------------------------------------- loads on points


@dataclass(frozen=True, eq=False)
class PointLoads:
    """The wrenches of forces at points of the mechanism, for a stack: the weights at the centres of
    mass and the dead loads on free end-effectors. ``moves``: sources x n, which coordinates move
    each; ``W``: N x sources x 6 at the origin; ``rates``: N x sources x 6 x 6, Gamma (the change of
    W as the point moves by a twist at the origin)."""

    moves: np.ndarray
    W: np.ndarray
    rates: np.ndarray


def point_loads(em: ElasticModel, kin: Kinematics, loads: Loads, free_ees: bool, reference_local: dict) -> PointLoads:
    """The weights of every massive body (gravity) and the given wrenches on the free end-effectors."""
    N = len(kin.twists)
    moves, W, f, c = [], [], [], []
    if loads.gravity is not None:
        g = np.asarray(loads.gravity, dtype=float)
        model = em.mech.model
        for w, (node, jid) in enumerate(em.weights):
            moves.append(em.moves[node])
            force = np.broadcast_to(model.inertias[jid].mass * g, (N, 3))
            f.append(force)
            c.append(kin.coms[:, w])
            W.append(np.concatenate((np.cross(kin.coms[:, w], force), force), axis=1))
    if free_ees and loads.wrenches:
        names = list(em.ee_nodes)
        for name, w in loads.wrenches.items():
            e = names.index(name)
            M = kin.ee_placements[:, e]
            r = (M[:, :3, :3] @ reference_local[name] + M[:, :3, 3])
            w = np.broadcast_to(np.asarray(w, dtype=float), (N, 6))
            moves.append(em.moves[em.ee_nodes[name]])
            f.append(w[:, 3:])
            c.append(r)
            W.append(np.concatenate((w[:, :3] + np.cross(r, w[:, 3:]), w[:, 3:]), axis=1))
    if not moves:
        return PointLoads(np.zeros((0, em.n)), np.zeros((N, 0, 6)), np.zeros((N, 0, 6, 6)))
    return PointLoads(np.array(moves), np.stack(W, axis=1), weight_rate(np.stack(f, axis=1), np.stack(c, axis=1)))


# ----------------------------------------------------------------------------- one evaluation


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The equations for a stack of states: the residual R of the unknowns' equations, the wrenches
    W on the prescribed coordinates, the transmitted wrenches Lambda, and (:func:`jacobian`) the
    full Jacobian over coordinates and closure wrenches."""

    state: ElasticState
    kin: Kinematics
    tau: np.ndarray  # N x n: the springs' and given torques
    Lam: np.ndarray  # N x 6 x n
    balances: np.ndarray  # N x n: t_k . Lambda_k + tau_k
    R_full: np.ndarray  # N x (n + closures m): every balance, then every closure (analysis rows)
    points: PointLoads
    wrench_scale: np.ndarray  # N: the largest closure wrench or coordinate torque


def evaluate(pb: Problem, state: ElasticState, rest: np.ndarray, loads: Loads, reference_local: dict,
             data: pin.Data, free_ees: bool) -> Evaluation:
    """The residual of the equilibrium equations for the stack of states; ``rest``: N x n, the
    springs' rest values at the joint coordinates (zero elsewhere)."""
    em = pb.em
    kin = deformed_kinematics(em, state, rigid_data(em, state.q, data))
    T = kin.twists
    N = state.size
    points = point_loads(em, kin, loads, free_ees, reference_local)
    # the wrench on what each coordinate moves: the closures' (a side +lambda, b side -lambda) and the point loads'
    Lam = np.einsum("nci,ck->nik", state.lam, pb.closure_moves)
    if len(points.moves):
        Lam += np.einsum("nsi,sk->nik", points.W, points.moves)
    tau = _torques(em, state, rest, loads)
    balances = np.einsum("nik,nik->nk", T, Lam) + tau
    R_full = np.concatenate((balances, kin.closures[:, :, list(em.rows)].reshape(N, -1)), axis=1)
    scale = np.maximum(np.abs(state.lam).max(axis=(1, 2), initial=0.0), np.abs(tau).max(axis=1, initial=0.0))
    return Evaluation(state, kin, tau, Lam, balances, R_full, points, scale)


def _torques(em: ElasticModel, state: ElasticState, rest: np.ndarray, loads: Loads) -> np.ndarray:
    """tau of every coordinate: -k (q - q0) plus given torques for joints (Eq. 2.27), -K_eta eta for
    elements (Eq. 3.12)."""
    N = state.size
    tau = np.zeros((N, em.n))
    if em.joints:
        k, _, iq, _ = (np.array(x, dtype=int) for x in zip(*em.joints))
        H = np.diag(em.stiffness)[k]
        tau[:, k] = -H * (state.q[:, iq] - rest[:, k])
    for name, value in loads.torques.items():
        if name in em.joint_coordinate:
            tau[:, em.joint_coordinate[name]] += value
    if em.elements:
        ec = em.element_coordinates
        tau[:, ec] = -state.eta @ em.stiffness[np.ix_(ec, ec)].T
    return tau


def jacobian(pb: Problem, ev: Evaluation, load_terms: bool = True) -> np.ndarray:
    """The Jacobian of every balance and closure with respect to every coordinate and closure wrench:
    N x (n + closures m) x (n + closures m), coordinates first (in the model's order), then the
    closures' wrenches. ``load_terms`` False: the elastic part (-H and the closures only)."""
    em = pb.em
    N, n, m = ev.state.size, em.n, em.m
    rows = list(em.rows)
    T = ev.kin.twists
    size = n + m * len(em.closures)
    J = np.zeros((N, size, size))
    J[:, :n, :n] = -em.stiffness
    # the closures: C (their first order) and C^T (the wrenches' work)
    Ct = (pb.closure_moves[None, :, None, :] * T[:, None, rows, :]).reshape(N, -1, n)  # N x (closures m) x n
    J[:, n:, :n] = Ct
    J[:, :n, n:] = np.swapaxes(Ct, 1, 2)
    if load_terms:
        J[:, :n, :n] += load_term_matrix(pb, ev)
    return J


def load_term_matrix(pb: Problem, ev: Evaluation) -> np.ndarray:
    """G: N x n x n, the load terms of the balances' Jacobian (see the module docstring)."""
    em = pb.em
    T, Lam = ev.kin.twists, ev.Lam
    N, n = T.shape[0], em.n
    # Lambda_k . [t_l, t_k] = t_l . Q_k with Q_k = -ad(t_k)^T Lambda_k
    adT = ads(np.swapaxes(T, 1, 2).reshape(-1, 6)).reshape(N, n, 6, 6)
    Q = -np.einsum("nkji,njk->nki", adT, Lam)  # N x n x 6
    G = np.einsum("nki,nil->nkl", Q, T) * em.upstream
    if em.elements:
        _add_element_forms(em, ev, G)
    pts = ev.points
    for s in range(len(pts.moves)):  # a point load moving with both coordinates: t_k . Gamma t_l
        idx = np.flatnonzero(pts.moves[s])
        Ti = T[:, :, idx]
        G[:, idx[:, None], idx[None, :]] += np.swapaxes(Ti, 1, 2) @ pts.rates[:, s] @ Ti
    return G


def _add_element_forms(em: ElasticModel, ev: Evaluation, G: np.ndarray) -> None:
    """Within each element (twists Ad(F exp(delta)) J_r(delta) U), the change of J_r:
    [a, b] += Lambda_e . Ad(F exp(delta)) (dJ_r / d eta_b) U e_a."""
    N = G.shape[0]
    firsts = np.array([e.first for e in em.elements], dtype=int)
    Lam_e = np.swapaxes(ev.Lam[:, :, firsts], 1, 2)  # N x elements x 6
    mus = np.einsum("neji,nej->nei", ev.kin.element_adjoints, Lam_e)  # in each element's frame
    D = right_jacobian_form_derivatives(ev.kin.deformations.reshape(-1, 6), mus.reshape(-1, 6))
    D = D.reshape(N, len(em.elements), 6, 6)
    U = em.element_plan.U
    forms = np.swapaxes(U, 1, 2)[None] @ np.swapaxes(D, 2, 3) @ U[None]  # U^T N^T U
    for i, e in enumerate(em.elements):
        s = slice(e.first, e.first + e.size)
        G[:, s, s] += forms[:, i, :e.size, :e.size]


# ----------------------------------------------------------------------------- steps


def apply_step(pb: Problem, state: ElasticState, du: np.ndarray, data: pin.Data) -> ElasticState:
    """The states moved by the increments ``du`` (N x size): joints and bodies through Pinocchio's
    integrate, element coordinates and wrenches added, pairs and targets turned by exp."""
    em = pb.em
    model = em.mech.model
    N = state.size
    dy = np.zeros((N, em.n))
    dy[:, pb.unknown] = du[:, :len(pb.unknown)]
    q = state.q.copy()
    targets = state.targets.copy()
    pairs = state.pairs.copy()
    for n in range(N):
        dv = np.zeros(model.nv)
        for k, _, _, iv in em.joints:
            dv[iv] = dy[n, k]
        if em.bodies:
            pin.forwardKinematics(model, data, state.q[n])
            for jid, k in em.bodies.items():
                s = model.idx_vs[jid]
                dv[s:s + 6] = data.oMi[jid].actInv(pin.Motion(to_pinocchio(dy[n, k:k + 6]))).vector
        q[n] = pin.integrate(model, state.q[n], dv)
    for t, (name, (_, k)) in enumerate(em.targets.items()):
        V = dy[:, k:k + 6]
        for n in range(N):
            targets[n, t] = (pin.exp6(pin.Motion(to_pinocchio(V[n]))) * pin.SE3(state.targets[n, t])).homogeneous
    for i, cl in enumerate(em.closures):
        if cl.pair_dofs:
            turn = np.zeros((N, 3))
            turn[:, list(PAIR_AXES[cl.pair_dofs])] = dy[:, cl.pair:cl.pair + cl.pair_dofs]
            pairs[:, i] = exp3(turn) @ state.pairs[:, i]
    eta = state.eta + dy[:, em.element_coordinates] if em.elements else state.eta
    lam = state.lam.copy()
    lam[:, :, list(em.rows)] += du[:, pb.lam_index.ravel()].reshape(N, len(em.closures), -1)
    return ElasticState(q, eta, lam, pairs, targets)


# ----------------------------------------------------------------------------- Newton


@dataclass(frozen=True, eq=False)
class Solution:
    state: ElasticState
    evaluation: Evaluation
    iterations: np.ndarray  # per pose
    residual: np.ndarray  # per pose
    converged: np.ndarray  # per pose (bool)


def _hold_undeclared_directions(pb: Problem, ev: Evaluation, reference_local: dict, R, J) -> bool:
    """A free end-effector that declares its directions (``directions="x y"``: a point) is held in
    the others, as its K is (:mod:`.subspace`): its balance is taken about its reference point and
    the balance along each undeclared direction is replaced by that twist component staying zero
    (its wrench there goes to the constraint). Changes R and J (full layout) in place; False when no
    end-effector declares its directions."""
    em = pb.em
    mech = em.mech
    declaring = [name for name in mech.end_effectors if name in mech.directions]
    if not declaring:
        return False
    rows, m = list(em.rows), em.m
    axes = axes_for(mech.planar)
    names = list(em.ee_nodes)
    for name in declaring:
        k0 = em.targets[name][1] if name in em.targets else em.bodies[mech.bodies[mech.end_effectors[name].link].joint_id]
        block = k0 + np.array(rows)
        M = ev.kin.ee_placements[:, names.index(name)]
        p = M[:, :3, :3] @ reference_local[name] + M[:, :3, 3]  # N x 3
        S = np.broadcast_to(np.eye(6), (len(p), 6, 6)).copy()
        S[:, :3, 3:] = -skew(p)  # a wrench at the origin -> about the reference point
        X = np.broadcast_to(np.eye(6), (len(p), 6, 6)).copy()
        X[:, 3:, :3] = -skew(p)  # a twist at the origin -> at the reference point: v + w x p
        S, X = S[:, rows][:, :, rows], X[:, rows][:, :, rows]
        if R is not None:
            R[:, block] = np.einsum("nij,nj->ni", S, R[:, block])
        if J is not None:
            J[:, block] = S @ J[:, block]
        for i, axis in enumerate(axes):
            if axis in mech.directions[name]:
                continue
            if R is not None:
                R[:, block[i]] = 0.0
            if J is not None:
                J[:, block[i]] = 0.0
                J[:, block[i], block] = X[:, i]
    return True


def residual_scale(pb: Problem, ev: Evaluation) -> np.ndarray:
    """Per pose and equation, the scale against which a residual is small (as :mod:`.equilibrium`)."""
    N = ev.state.size
    s = np.empty((N, pb.size))
    s[:] = np.maximum(np.maximum(1e-9, 1e-6 * pb.em.stiffest), ev.wrench_scale)[:, None]
    s[:, pb.lam_index.ravel()] = 1.0
    return s


def solve(pb: Problem, state: ElasticState, rest: np.ndarray, loads: Loads = NO_LOADS, reference_local=None,
          free_ees: bool = False, geometric: bool = True, tol: float = NEWTON_TOL, max_iter: int = MAX_ITER,
          what: str = "the elastic equilibrium") -> Solution:
    """Newton's method on the equilibrium equations of every pose of the stack, from ``state``; a
    pose that has converged is left as it is. ``geometric`` False: steps with the elastic part of the
    Jacobian only (no second-order terms), converging linearly (the finite-difference check)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _newton(pb, state, rest, loads, reference_local or {}, free_ees, geometric, tol,
                       max_iter if geometric else 20 * max_iter, what)


def _newton(pb, state, rest, loads, reference_local, free_ees, geometric, tol, max_iter, what) -> Solution:
    model = pb.em.mech.model
    data = pin.Data(model)
    N = state.size
    iters = np.zeros(N, dtype=int)
    best_err = np.full(N, np.inf)
    stalled = np.zeros(N, dtype=int)
    done = np.zeros(N, dtype=bool)
    failed = np.zeros(N, dtype=bool)
    sel = pb.equations
    for it in range(max_iter + 1):
        ev = evaluate(pb, state, rest, loads, reference_local, data, free_ees)
        R_full = ev.R_full.copy()
        declared = free_ees and _hold_undeclared_directions(pb, ev, reference_local, R_full, None)
        R = R_full[:, sel]
        err = np.abs(R / residual_scale(pb, ev)).max(axis=1, initial=0.0)
        done |= err < tol
        improved = err < 0.5 * best_err
        stalled = np.where(improved, 0, stalled + 1)
        best_err = np.where(improved, err, best_err)
        done |= (stalled >= STALL) & (best_err < ROUND_OFF_FLOOR)
        failed |= ~done & ~np.isfinite(err)  # a diverging iterate overflows quietly, and is refused by name
        if (done | failed).all() or it == max_iter:
            break
        active = np.flatnonzero(~done & ~failed)
        J_full = jacobian(pb, ev, load_terms=geometric)
        if declared:
            _hold_undeclared_directions(pb, ev, reference_local, None, J_full)
        J = J_full[active][:, sel[:, None], sel[None, :]]
        rhs = -R[active]
        du = _solve(J, rhs, pb, f"{what}: the equations are singular (a free motion without stiffness)")
        full = np.zeros((N, pb.size))
        full[active] = du
        state = apply_step(pb, state, full, data)
        iters[active] += 1
    if not done.all():
        bad = int(np.flatnonzero(~done)[0])
        size = f"residual {err[bad]:.3g}" if np.isfinite(err[bad]) else "the residual overflows"
        raise StiffnessError(pb.em.mech.files, None, f"{what} does not converge ({size} after {iters[bad]} steps)")
    return Solution(state, ev, iters, err, done)


def _solve(A: np.ndarray, b: np.ndarray, pb: Problem, problem: str) -> np.ndarray:
    """A^-1 b for a stack (b: N x size or N x size x k); StiffnessError(problem) where A is singular."""
    vector = b.ndim == 2
    try:
        x = np.linalg.solve(A, b[:, :, None] if vector else b)
    except np.linalg.LinAlgError:
        raise StiffnessError(pb.em.mech.files, None, problem) from None
    if not np.isfinite(x).all():
        raise StiffnessError(pb.em.mech.files, None, problem)
    return x[:, :, 0] if vector else x


# ----------------------------------------------------------------------------- the tangent stiffness


def tangent_stiffness(pb: Problem, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
    """K_O = Y A^-1 B - Z on the prescribed coordinates (N x P m x P m), of the full equations and of
    the elastic part (without the load terms)."""
    em = pb.em
    n = em.n
    u = np.concatenate((pb.unknown, n + np.arange(pb.size - len(pb.unknown))))
    p = pb.prescribed
    out = []
    for load_terms in (True, False):
        J = jacobian(pb, ev, load_terms)
        A = J[:, u[:, None], u[None, :]]
        B = J[:, u[:, None], p[None, :]]
        Y = J[:, p[:, None], u[None, :]]
        Z = J[:, p[:, None], p[None, :]]
        X = _solve(A, B, pb, "the elastic model's equations are singular at this equilibrium (a chain at a singular "
                   "pose, or a motion nothing resists): K is not defined there")
        out.append(Y @ X - Z)
    return out[0], out[1]


def prescribed_wrenches(pb: Problem, ev: Evaluation) -> np.ndarray:
    """The wrenches the mechanism applies on the prescribed coordinates (N x P m): their balances."""
    return ev.balances[:, pb.prescribed]


# ----------------------------------------------------------------------------- the entry point


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A solved equilibrium of the elastic model for a stack of poses: what :func:`equilibrium`
    returns, and every analysis of the elastic model starts from."""

    model: ElasticModel
    problem: Problem
    solution: Solution
    rest: np.ndarray  # N x n
    loads: Loads
    reference_local: dict
    free_ees: bool

    @property
    def state(self) -> ElasticState:
        return self.solution.state

    @property
    def evaluation(self) -> Evaluation:
        return self.solution.evaluation

    def stiffness(self) -> tuple[np.ndarray, np.ndarray]:
        """K_O and its elastic part at the world origin (N x P m x P m, the end-effectors' order)."""
        return tangent_stiffness(self.problem, self.evaluation)

    def wrenches(self) -> np.ndarray:
        """The wrenches the mechanism applies on the held end-effectors, at the origin (N x P m)."""
        return prescribed_wrenches(self.problem, self.evaluation)

    def joint_torques(self) -> list[dict]:
        """Per pose, every 1-DoF joint's torque (N m or N): what acts on it besides the wrenches it
        transmits, tau = -t_k . Lambda_k, which a held joint's actuator supplies (Eq. 2.10)."""
        ev = self.evaluation
        names = list(self.model.joint_coordinate)
        k = np.array([self.model.joint_coordinate[n] for n in names], dtype=int)
        torques = (ev.tau - ev.balances)[:, k]
        return [dict(zip(names, row.tolist())) for row in torques]

    def placements(self) -> np.ndarray:
        """Each end-effector's placement (N x ees x 4 x 4, the model's order)."""
        return self.evaluation.kin.ee_placements


def equilibrium(em: ElasticModel, state: ElasticState, rest: np.ndarray, loads: Loads = NO_LOADS,
                reference_local: dict | None = None, free_ees: bool = False, held: frozenset = frozenset(),
                geometric: bool = True, what: str = "the elastic equilibrium") -> Equilibrium:
    """The elastic model's equilibrium from ``state`` (a stack): the end-effectors held at their
    placements in it (``free_ees`` False) or free under ``loads``; ``held``: 1-DoF joints kept at
    their values (servos holding position); ``rest``: N x n, the springs' rest values."""
    check_rigid_chains(em, free_ees)
    pb = problem(em, free_ees, held)
    sol = solve(pb, state, rest, loads, reference_local, free_ees, geometric, what=what)
    return Equilibrium(em, pb, sol, rest, loads, reference_local or {}, free_ees)
