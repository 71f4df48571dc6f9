"""Equilibrium of the elastic model (:mod:`.elastic`) and its tangent stiffness.

The unknowns are, per chain, the increments dy of its coordinates (joints, element deformations)
and its wrench lambda on its end body; per free body, its twist. The equations are, per chain, the
balance of every coordinate (Lambda_k . t_k = tau_k) and the closure on its end body; per free body,
the balance of its wrenches. Linearised, they read A du + B dV = -R, with dV the twists of the
prescribed bodies (the end-effectors held at the pose). The Jacobian A holds

    H          -d tau / dy: joint spring stiffnesses, K_eta of the elements        (Eqs. 2.27, 3.12)
    G_Lambda   Lambda_k . d t_k / d y_l: the twists turning with the coordinates upstream of them,
               [t_l, t_k] (product of exponentials), and within an element the change of J_r
    G_w        - sum_l t_k^T Gamma_l t_l: the weights of the links moving with the coordinates
    T          the twists, in the closures and (transposed) in the balance of the coordinates

and the tangent stiffness at the world origin is K_O = -dW/dV = Y A^-1 B - Z, W the wrenches the
mechanism applies on the prescribed bodies (implicit function theorem: no finite difference).
:func:`solve` finds the equilibrium by Newton's method with this Jacobian; with ``geometric=False``
it uses only H and T (a separate, slower route used to check the closed form by finite
differences, :func:`pm2e_pin.statics.finite_difference.elastic_stiffness_fd`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.screws import (
    adjoint,
    brackets,
    exp_twist,
    right_jacobian_derivatives,
    to_pinocchio,
    twist_shift,
    wrench_shift,
)
from ..labelled import axes_for
from .elastic import (
    BodyRef,
    ElasticLayout,
    ElasticState,
    body_placement,
    body_weight,
    chain_kinematics,
    elastic_layout,
    graph_bodies,
    rigid_state,
    weight_rate,
)
from .loads import NO_LOADS, Loads

NEWTON_TOL = 1e-13  # relative: closures in m and rad, balances relative to the largest wrench
MAX_ITER = 30
ROUND_OFF_FLOOR = 1e-9  # a residual below this that stops halving (STALL steps) is round-off
STALL = 3


class RigidChainError(StiffnessError):
    """A chain with fewer coordinates than the analysis space and no structural compliance runs
    between two held bodies: its stiffness in the constrained directions is infinite, and the
    elastic model has no solution (the rigid-leg analysis still has one)."""


@dataclass(frozen=True, eq=False)
class System:
    """Which unknowns and equations a problem has: chains (coordinates, wrench), free bodies."""

    layout: ElasticLayout
    bodies: dict  # name -> BodyRef, every body of the graph
    free: tuple  # names of the free bodies (unknown twist, balance equation)
    prescribed: tuple  # names of the bodies whose twist is given (held end-effectors), excluding the base
    held: frozenset  # (chain name, coordinate index) whose increment is zero (servos holding position)
    base: str
    chain_offset: dict  # chain name -> offset of its unknowns (dy then lambda)
    body_offset: dict  # free body name -> offset of its twist

    @property
    def m(self) -> int:
        return len(self.layout.rows)

    @property
    def size(self) -> int:
        return sum(c.n + self.m for c in self.layout.chains) + self.m * len(self.free)


def system(layout: ElasticLayout, free_ees: bool = False, held: frozenset = frozenset()) -> System:
    """The unknowns of an equilibrium: end-effectors held (``free_ees`` False) or free, other
    terminal links always free; ``held``: coordinates kept at their value."""
    mech = layout.mech
    bodies = graph_bodies(mech)
    base = mech.source.tree.root
    used = {c.chain.start for c in layout.chains} | {c.chain.end for c in layout.chains}
    free = tuple(b for b in bodies if b in used and b != base and (free_ees or bodies[b].ee is None))
    prescribed = tuple(b for b in bodies if b in used and b != base and b not in free)
    for c in layout.chains:
        if c.n < len(layout.rows) and c.chain.start not in free and c.chain.end not in free:
            raise RigidChainError(mech.files, f"chain '{c.chain.name}'",
                                 f"has {c.chain.connectivity} joints and no structural compliance for a "
                                 f"{len(layout.rows)}-dimensional analysis: its stiffness in the constrained "
                                 "directions is infinite; add <pm2e:beam>, <pm2e:cross_flexure> or <pm2e:compliance> "
                                 "elements, or analyse without structural compliance")
    offsets, a, m = {}, 0, len(layout.rows)
    for c in layout.chains:
        offsets[c.chain.name] = a
        a += c.n + m
    body_offset = {}
    for b in free:
        body_offset[b] = a
        a += m
    return System(layout, bodies, free, prescribed, frozenset(held), base, offsets, body_offset)


# ----------------------------------------------------------------------------- one evaluation


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The equations at a state: residual R, Jacobian A, B (prescribed twists), and the wrenches
    W on the prescribed bodies with their derivatives Y (unknowns) and Z (prescribed twists)."""

    state: ElasticState
    kin: dict
    R: np.ndarray
    A: np.ndarray | None
    B: np.ndarray | None
    W: dict  # prescribed body -> wrench the mechanism applies on it (6, world origin), its loads included
    Y: np.ndarray | None
    Z: np.ndarray | None
    torques: dict  # (chain, coordinate) -> tau_k (the generalized force the coordinate's balance uses)
    transmitted: dict  # chain name -> Lambda per coordinate (6 x n)
    load_terms: tuple | None = None  # (A, B, Y, Z) parts of the load terms (zero with geometric=False)
    data: object = None  # the pin.Data of the rigid kinematics at the state (for reuse within a solve)


def rest_values(mech, cfg: Configuration) -> dict:
    """Each elastic joint's rest value; a joint without one holds the value it has at ``cfg``."""
    out = {}
    for c in mech.chains:
        for j in c.joints:
            if j.role.elastic:
                out[j.name] = j.role.rest if j.role.rest is not None else float(cfg.q[j.idx_q])
    return out


def evaluate(sys: System, state: ElasticState, rest: dict, loads: Loads = NO_LOADS, jacobian: bool = True,
             geometric: bool = True, same_kinematics: Evaluation | None = None) -> Evaluation:
    """Residual (and Jacobian) of the equilibrium equations at ``state``; ``same_kinematics``: an
    evaluation at a state that differs from this one in its wrenches only, whose kinematics are reused."""
    layout, mech, m = sys.layout, sys.layout.mech, sys.m
    model = mech.model
    rows = list(layout.rows)
    g = loads.gravity
    if same_kinematics is not None:
        data, kin = same_kinematics.data, same_kinematics.kin
    else:
        data = pin.Data(model)
        pin.forwardKinematics(model, data, state.cfg.q)
        pin.updateFramePlacements(model, data)
        kin = chain_kinematics(state, data, g)
    N, P = sys.size, len(sys.prescribed)
    R = np.zeros(N)
    A = np.zeros((N, N)) if jacobian else None
    B = np.zeros((N, m * P)) if jacobian else None
    Y = np.zeros((m * P, N)) if jacobian else None
    Z = np.zeros((m * P, m * P)) if jacobian else None
    # the load terms (G_Lambda, G_w, the end-effector loads' rates) apart, so that the elastic part
    # of K (the same equations without them) comes from the same evaluation
    Ag, Bg, Yg, Zg = (np.zeros_like(X) if jacobian else None for X in (A, B, Y, Z))
    W = {b: np.zeros(6) for b in sys.prescribed}
    body_rows = {b: sys.body_offset[b] for b in sys.free}
    presc_rows = {b: m * i for i, b in enumerate(sys.prescribed)}
    torques, transmitted = {}, {}

    def body_cols(name):  # ("unknown", offset) / ("prescribed", offset) / None (the base)
        if name in sys.body_offset:
            return "u", sys.body_offset[name]
        if name in presc_rows:
            return "p", presc_rows[name]
        return None

    def add_to_body(name, vec):
        """Add a wrench (6) to a body's balance (a free body) or to its output wrench (a prescribed one)."""
        if name in body_rows:
            R[body_rows[name]:body_rows[name] + m] += vec[rows]
        elif name in W:
            W[name] += vec

    for cl in layout.chains:
        chain = cl.chain
        k = kin[chain.name]
        T6 = k.twists
        T = T6[rows]
        o = sys.chain_offset[chain.name]
        n = cl.n
        lam6 = state.wrenches[chain.name]
        # transmitted wrench per coordinate: lambda minus the weights downstream of it
        Lam = np.repeat(lam6[:, None], n, axis=1)
        for item, w, f, c in k.weights:
            Lam[:, cl.item_of <= item] -= w[:, None]
        transmitted[chain.name] = Lam
        tau = _coordinate_torques(cl, state, rest, loads)
        balance = np.einsum("ik,ik->k", Lam, T6) - tau
        for kk in range(n):
            torques[(chain.name, kk)] = tau[kk]
        R[o:o + n] = balance
        R[o + n:o + n + m] = k.closure[rows]
        held = [kk for kk in range(n) if (chain.name, kk) in sys.held]
        for kk in held:
            R[o + kk] = 0.0
        # what the chain applies on its bodies: lambda on the end body, -Lambda_0 on the start body
        lam0 = lam6 - sum((w for _, w, _, _ in k.weights), np.zeros(6))
        add_to_body(chain.end, lam6)
        add_to_body(chain.start, -lam0)
        if not jacobian:
            continue
        # --- Jacobian: coordinate balances
        A[o:o + n, o:o + n] = _stiffness_block(cl, state)
        if geometric:
            Mg = _geometric_block(cl, k, Lam, state)
            for item, w, f, c in k.weights:
                Gm = weight_rate(f, c)
                idx = np.flatnonzero(cl.item_of <= item)  # coordinates upstream of the link
                Mg[np.ix_(idx, idx)] -= T6[:, idx].T @ Gm @ T6[:, idx]
            Ag[o:o + n, o:o + n] = Mg
        A[o:o + n, o + n:o + n + m] = T.T
        # start body's motion turns every twist of the chain and moves its links
        sc = body_cols(chain.start)
        if sc is not None and geometric:
            E = np.einsum("ck,ckd->kd", Lam, brackets(np.eye(6), T6))  # E[k] . V = Lambda_k . [V, t_k]
            for item, w, f, c in k.weights:
                Gm = weight_rate(f, c)
                idx = np.flatnonzero(cl.item_of <= item)
                E[idx] -= T6[:, idx].T @ Gm
            _put(Ag, Bg, sc, slice(o, o + n), E[:, rows])
        # closures: T dy + V_start - V_end
        A[o + n:o + n + m, o:o + n] = T
        if sc is not None:
            _put(A, B, sc, slice(o + n, o + n + m), np.eye(m))
        ec = body_cols(chain.end)
        if ec is not None:
            _put(A, B, ec, slice(o + n, o + n + m), -np.eye(m))
        for kk in held:
            A[o + kk, :] = Ag[o + kk, :] = 0.0
            A[o + kk, o + kk] = 1.0
            B[o + kk, :] = Bg[o + kk, :] = 0.0
        # bodies' balances: +dlambda on the end body, -(dlambda - sum dw) on the start body
        for name, sign in ((chain.end, 1.0), (chain.start, -1.0)):
            cols = body_cols(name)
            if cols is None:
                continue
            target_A, r0 = (A, body_rows[name]) if cols[0] == "u" else (Y, presc_rows[name])
            target_A[r0:r0 + m, o + n:o + n + m] += sign * np.eye(m)
        sname = chain.start
        scols = body_cols(sname)
        if scols is not None and k.weights and geometric:
            target, r0 = (Ag, body_rows[sname]) if scols[0] == "u" else (Yg, presc_rows[sname])
            total = np.zeros((6, 6))
            for item, w, f, c in k.weights:
                Gm = weight_rate(f, c)
                total += Gm
                idx = np.flatnonzero(cl.item_of <= item)
                target[r0:r0 + m, o + idx] += (Gm @ T6[:, idx])[rows]
            # the links move with the start body too
            _put_body(Ag, Zg, scols, scols, r0, (total[np.ix_(rows, rows)]))
    # bodies' own weights and loads
    for name in sys.free + sys.prescribed:
        body = sys.bodies[name]
        wb = body_weight(mech, data, body, g)
        ext = _external_wrench(mech, state.cfg, data, body, loads) if name in sys.free else None
        if wb is not None:
            add_to_body(name, wb[0])
            if jacobian and geometric:
                cols = body_cols(name)
                r0 = body_rows[name] if name in body_rows else presc_rows[name]
                _put_body(Ag, Zg, cols, cols, r0, weight_rate(wb[1], wb[2])[np.ix_(rows, rows)])
        if ext is not None:
            add_to_body(name, ext[0])
            if jacobian and geometric and ext[1] is not None:
                cols = body_cols(name)
                _put_body(Ag, Zg, cols, cols, body_rows[name], ext[1][np.ix_(rows, rows)])
    if jacobian and geometric:
        _hold_undeclared_directions(sys, state, None, Ag, Bg, constrained=0.0)
        A, B, Y, Z = A + Ag, B + Bg, Y + Yg, Z + Zg
    _hold_undeclared_directions(sys, state, R, A, B)
    return Evaluation(state, kin, R, A, B, W, Y, Z, torques, transmitted, (Ag, Bg, Yg, Zg), data)


def _hold_undeclared_directions(sys: System, state: ElasticState, R, A, B, constrained: float = 1.0) -> None:
    """A free end-effector that declares its directions (``directions="x y"``: a point) is held in
    the others, as its K is (:mod:`.subspace`): its balance is taken about its reference point,
    and the balance along each undeclared direction is replaced by that twist component staying
    zero (its wrench there goes to the constraint, :attr:`RestrictedStiffness.constraint_wrench`).
    ``constrained=0``: the rows of a part of the Jacobian (its load terms), which the constraint
    replaces by nothing."""
    mech, rows = sys.layout.mech, list(sys.layout.rows)
    axes = axes_for(mech.planar)
    for name in sys.free:
        ee = sys.bodies[name].ee
        if ee is None or ee not in mech.directions:
            continue
        r0, m = sys.body_offset[name], sys.m
        point = state.cfg.reference_point(ee)
        S = wrench_shift(point)[np.ix_(rows, rows)]  # balance at the origin -> about the reference point
        X = twist_shift(point)[np.ix_(rows, rows)]  # twist at the origin -> at the reference point
        block = slice(r0, r0 + m)
        if R is not None:
            R[block] = S @ R[block]
        if A is not None:
            A[block] = S @ A[block]
            B[block] = S @ B[block]
        for i, axis in enumerate(axes):
            if axis in mech.directions[ee]:
                continue
            if R is not None:
                R[r0 + i] = 0.0
            if A is not None:
                A[r0 + i] = 0.0
                A[r0 + i, block] = constrained * X[i]
                B[r0 + i] = 0.0


def _put(A, B, cols, rows_slice, block):
    kind, c0 = cols
    width = block.shape[1]
    (A if kind == "u" else B)[rows_slice, c0:c0 + width] += block


def _put_body(A, Z, row_cols, col_cols, r0, block):
    """A block in the balance of a body (rows r0:r0+m of A for a free body, of Z for a prescribed one)
    against that body's own twist."""
    kind, c0 = col_cols
    m = block.shape[0]
    if row_cols[0] == "u":
        A[r0:r0 + m, c0:c0 + m] += block
    else:
        Z[r0:r0 + m, c0:c0 + m] += block


def _coordinate_torques(cl, state: ElasticState, rest: dict, loads: Loads) -> np.ndarray:
    """tau_k of every coordinate: -k (q - q0) plus given torques for joints, -K_eta eta for elements."""
    tau = np.zeros(cl.n)
    q = state.cfg.q
    for i, (kind, it) in enumerate(cl.items):
        o = cl.offsets[i]
        if kind == "joint":
            j = cl.chain.joints[it]
            if j.role.elastic:
                tau[o] = -j.role.stiffness * (q[j.idx_q] - rest[j.name])
            tau[o] += loads.torques.get(j.name, 0.0)
        elif kind == "element":
            tau[o:o + it.size] = -it.stiffness @ state.eta[it.element.name]
    return tau


def _stiffness_block(cl, state: ElasticState) -> np.ndarray:
    """H = -d tau / dy: the joints' stiffnesses and the elements' K_eta."""
    H = np.zeros((cl.n, cl.n))
    for i, (kind, it) in enumerate(cl.items):
        o = cl.offsets[i]
        if kind == "joint":
            j = cl.chain.joints[it]
            H[o, o] = j.role.stiffness if j.role.elastic else 0.0
        elif kind == "element":
            H[o:o + it.size, o:o + it.size] = it.stiffness
    return H


def _geometric_block(cl, k, Lam: np.ndarray, state: ElasticState) -> np.ndarray:
    """G[k, l] = Lambda_k . d t_k / d y_l.

    A coordinate l upstream of k turns t_k about t_l: d t_k / d y_l = [t_l, t_k]. Within an
    element (twists Ad(F exp(delta)) J_r(delta) U), d xi_a / d eta_b = [xi_b, xi_a] +
    Ad(F exp(delta)) (dJ_r / d eta_b) U e_a.
    """
    T = k.twists
    # br[:, k, l] = [t_l, t_k]; G[k, l] = Lambda_k . [t_l, t_k] for l upstream of k
    br = brackets(T, T)
    G = np.einsum("ck,ckl->kl", Lam, br) * (cl.item_of[None, :] < cl.item_of[:, None])
    for i, ec in cl.elements:
        o, r = cl.offsets[i], ec.size
        name = ec.element.name
        delta = ec.U @ state.eta[name]
        dJ = right_jacobian_derivatives(delta, ec.U)  # r x 6 x 6
        AdU = adjoint(k.element_frames[name]) @ dJ @ ec.U  # r x 6 x r: [b, :, a] = Ad dJ_b U e_a
        lam = Lam[:, o:o + r]
        G[o:o + r, o:o + r] = np.einsum("ca,cab->ab", lam, br[:, o:o + r, o:o + r]) + np.einsum("ca,bca->ab", lam, AdU)
    return G


def _external_wrench(mech, cfg: Configuration, data, body: BodyRef, loads: Loads):
    """A free end-effector's given wrench at its reference point, as a wrench at the origin, and
    its change as the body moves (the reference point is fixed on the body): (6, 6x6) or None."""
    if body.ee is None or body.ee not in loads.wrenches:
        return None
    w = np.asarray(loads.wrenches[body.ee], dtype=float)
    M = body_placement(mech, cfg, data, body)
    r = M.act(cfg.reference_local[body.ee])
    w0 = w.copy()
    w0[:3] += np.cross(r, w[3:])  # the moment about the origin
    return w0, weight_rate(w[3:], r)


# ----------------------------------------------------------------------------- updates


def apply_step(sys: System, state: ElasticState, du: np.ndarray, step: float = 1.0) -> ElasticState:
    """The state moved by ``step * du``: joint increments and body twists through Pinocchio's
    integrate, element coordinates and wrenches added."""
    layout, m = sys.layout, sys.m
    mech = layout.mech
    model = mech.model
    rows = list(layout.rows)
    dv = np.zeros(model.nv)
    eta = dict(state.eta)
    wrenches = dict(state.wrenches)
    pairs = dict(state.pairs)
    for cl in layout.chains:
        o = sys.chain_offset[cl.chain.name]
        turn = np.zeros(3)
        for i, (kind, it) in enumerate(cl.items):
            a = o + cl.offsets[i]
            if kind == "joint":
                dv[cl.chain.joints[it].idx_v] = step * du[a]
            elif kind == "pair":
                turn[it] = step * du[a]
            else:
                eta[it.element.name] = eta[it.element.name] + step * du[a:a + it.size]
        if cl.chain.name in pairs:
            pairs[cl.chain.name] = pin.exp3(turn) @ pairs[cl.chain.name]
        lam = wrenches[cl.chain.name].copy()
        lam[rows] += step * du[o + cl.n:o + cl.n + m]
        wrenches[cl.chain.name] = lam
    data = pin.Data(model)
    pin.forwardKinematics(model, data, state.cfg.q)
    ee = dict(state.cfg.ee)
    for b in sys.free:
        body = sys.bodies[b]
        V = np.zeros(6)
        V[rows] = step * du[sys.body_offset[b]:sys.body_offset[b] + m]
        if body.joint_id < 0:  # a serial arm's end-effector: its target moves with the tip
            ee[body.ee] = exp_twist(V) * ee[body.ee]
            continue
        local = np.linalg.solve(adjoint(data.oMi[body.joint_id]), V)  # body frame, thesis order
        s = model.idx_vs[body.joint_id]
        dv[s:s + 6] = to_pinocchio(local)
    q = pin.integrate(model, state.cfg.q, dv)
    if sys.free:
        data2 = pin.Data(model)
        pin.forwardKinematics(model, data2, q)
        for b in sys.free:
            body = sys.bodies[b]
            if body.ee is not None and body.joint_id > 0:
                ee[body.ee] = data2.oMi[body.joint_id].copy()
    cfg = replace(state.cfg, q=q, ee=ee, data=None)
    return ElasticState(layout, cfg, eta, wrenches, pairs)


def initial_wrenches(sys: System, state: ElasticState, rest: dict, loads: Loads) -> tuple[ElasticState, Evaluation]:
    """Chain wrenches by least squares on the chains' balances at the state (a start for Newton):
    lambda . t_k = tau_k + (the weights downstream of k) . t_k. Returns the state and the
    evaluation its kinematics came from."""
    ev = evaluate(sys, state, rest, loads, jacobian=False)
    rows = list(sys.layout.rows)
    wrenches = {}
    for cl in sys.layout.chains:
        name = cl.chain.name
        T6 = ev.kin[name].twists
        tau = np.array([ev.torques[(name, kk)] for kk in range(cl.n)])
        weights_downstream = state.wrenches[name][:, None] - ev.transmitted[name]
        rhs = tau + np.einsum("ik,ik->k", weights_downstream, T6)
        free = [kk for kk in range(cl.n) if (name, kk) not in sys.held]
        lam = np.zeros(6)
        lam[rows] = np.linalg.lstsq(T6[rows][:, free].T, rhs[free], rcond=None)[0]
        wrenches[name] = lam
    return replace(state, wrenches=wrenches), ev


# ----------------------------------------------------------------------------- Newton


@dataclass(frozen=True, eq=False)
class Solution:
    state: ElasticState
    evaluation: Evaluation
    iterations: int
    residual: float


def scale_of(ev: Evaluation, sys: System) -> np.ndarray:
    """Per equation, the scale against which its residual is small: 1 m / 1 rad for closures; for
    balances the largest joint torque or chain wrench, and at least what the stiffest joint or
    element gives for a micrometre (a microradian), so that an unloaded mechanism's round-off
    does not count as a residual."""
    wrench_scale = max([1e-9] + [float(np.abs(w).max()) for w in ev.state.wrenches.values()]
                       + [abs(t) for t in ev.torques.values()] + [1e-6 * sys.layout.stiffest])
    s = np.full(sys.size, wrench_scale)
    for cl in sys.layout.chains:
        o = sys.chain_offset[cl.chain.name]
        s[o + cl.n:o + cl.n + sys.m] = 1.0
    return s


def solve(sys: System, state: ElasticState, rest: dict, loads: Loads = NO_LOADS, geometric: bool = True,
          tol: float = NEWTON_TOL, max_iter: int = MAX_ITER, what: str = "the elastic equilibrium",
          warm: bool = False) -> Solution:
    """Newton's method on the equilibrium equations from ``state`` (its wrenches first by least
    squares, unless ``warm``: from a neighbouring equilibrium). ``geometric=False``: only H and T in
    the Jacobian (linear convergence)."""
    same = None
    if not warm:
        state, same = initial_wrenches(sys, state, rest, loads)
    iters = max_iter if geometric else 20 * max_iter
    best, stalled = None, 0
    for it in range(iters + 1):
        ev = evaluate(sys, state, rest, loads, jacobian=True, geometric=geometric, same_kinematics=same)
        same = None
        err = float(np.abs(ev.R / scale_of(ev, sys)).max(initial=0.0))
        if not np.isfinite(err):
            break
        if err < tol:
            return Solution(state, ev, it, err)
        if best is None or err < 0.5 * best.residual:
            best, stalled = Solution(state, ev, it, err), 0
        else:
            stalled += 1
        if stalled >= STALL and best.residual < ROUND_OFF_FLOOR:  # the round-off floor, above the tolerance
            return best
        try:
            du = np.linalg.solve(ev.A, -ev.R)
        except np.linalg.LinAlgError:
            raise StiffnessError(sys.layout.mech.files, None, f"{what}: the equations are singular "
                                 "(a free motion without stiffness)") from None
        state = apply_step(sys, state, du)
    size = f"residual {err:.3g}" if np.isfinite(err) else "the residual overflows"
    raise StiffnessError(sys.layout.mech.files, None, f"{what} does not converge ({size} after {it} Newton steps)")


# ----------------------------------------------------------------------------- the tangent stiffness


def held_equilibrium(mech, cfg: Configuration, structural: bool = True, torsion: str | None = None,
                     loads: Loads = NO_LOADS, geometric: bool = True) -> tuple[System, Solution]:
    """The elastic equilibrium with the end-effectors held at ``cfg`` (every other coordinate and
    free body settles), from the rigid assembly."""
    layout = elastic_layout(mech, structural, torsion)
    sys = system(layout)
    return sys, solve(sys, rigid_state(layout, cfg), rest_values(mech, cfg), loads, geometric=geometric)


def end_effector_blocks(sys: System) -> list[str]:
    """The prescribed bodies in the order of the mechanism's end-effectors."""
    by_ee = {sys.bodies[b].ee: b for b in sys.prescribed}
    return [by_ee[name] for name in sys.layout.mech.end_effectors]


def origin_wrench(sys: System, ev: Evaluation) -> np.ndarray:
    """The wrenches the mechanism applies on the end-effectors, at the origin, stacked (analysis rows)."""
    rows = list(sys.layout.rows)
    return np.concatenate([ev.W[b][rows] for b in end_effector_blocks(sys)])


def origin_stiffness(sys: System, ev: Evaluation, elastic: bool = False) -> np.ndarray:
    """K_O (end-effectors in the mechanism's order, analysis rows): Y A^-1 B - Z, reordered;
    ``elastic``: of the equations without their load terms (the elastic part of K)."""
    A, B, Y, Z = ev.A, ev.B, ev.Y, ev.Z
    if elastic:
        A, B, Y, Z = (X - Xg for X, Xg in zip((A, B, Y, Z), ev.load_terms))
    try:
        K = Y @ np.linalg.solve(A, B) - Z
    except np.linalg.LinAlgError:
        raise StiffnessError(sys.layout.mech.files, None, "the elastic model's equations are singular at this "
                             "equilibrium (a chain at a singular pose, or a motion nothing resists): K is not "
                             "defined there") from None
    m = sys.m
    order = [sys.prescribed.index(b) for b in end_effector_blocks(sys)]
    idx = np.concatenate([np.arange(m * i, m * (i + 1)) for i in order])
    return K[np.ix_(idx, idx)]
