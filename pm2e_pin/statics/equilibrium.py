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
:func:`solve` finds the equilibrium by Newton's method with this Jacobian (a chord step, reusing the
last Jacobian, where that is predicted to converge); with ``geometric=False`` it uses only H and T
(a separate, slower route used to check the closed form by finite differences,
:func:`pm2e_pin.statics.finite_difference.elastic_stiffness_fd`). No equation couples chains other
than through the free bodies, so A is block-diagonal over the groups of chains joined by free
bodies (:attr:`System.blocks`) and every solve goes block by block (:func:`factorise`).

An evaluation is split in two: :func:`evaluate`, the deformed kinematics and the residual, and
:func:`with_jacobian`, the Jacobian from the same kinematics (a chord step needs only the first).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import eigenpy
import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.screws import exp_twist, to_pinocchio, twist_shift, wrench_shift
from ..kinematics.stacked import ads, right_jacobian_form_derivatives
from ..labelled import axes_for
from .elastic import (
    BodyRef,
    ElasticLayout,
    ElasticState,
    Kinematics,
    block_diagonal,
    body_placement,
    body_weight,
    deformed_kinematics,
    elastic_layout,
    graph_bodies,
    rigid_kinematics,
    rigid_state,
    weight_rate,
)
from .loads import NO_LOADS, Loads

NEWTON_TOL = 1e-13  # relative: closures in m and rad, balances relative to the largest wrench
MAX_ITER = 30
ROUND_OFF_FLOOR = 1e-9  # a residual below this that stops halving (STALL steps) is round-off
STALL = 3
CHORD_CONTRACTION = 0.1  # a chord step only after a step that contracted the residual at least this much
CHORD_MARGIN = 100.0  # a chord step only where this many times its predicted residual is below the tolerance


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
    blocks: tuple  # slices of the unknowns that no equation couples: A is block-diagonal over them

    @property
    def m(self) -> int:
        return len(self.layout.rows)

    @property
    def size(self) -> int:
        return sum(c.n + self.m for c in self.layout.chains) + self.m * len(self.free)

    @cached_property
    def stacking(self) -> Stacking:
        return _stacking(self)

    @cached_property
    def declaring(self) -> tuple:
        """The free bodies whose end-effector declares its directions (:func:`_hold_undeclared_directions`)."""
        directions = self.layout.mech.directions
        return tuple(b for b in self.free if self.bodies[b].ee is not None and self.bodies[b].ee in directions)

    def body_rows(self, name: str):
        """("u", row) of a free body's balance and twist, ("p", row) of a prescribed body's wrench and
        twist, or None (the base)."""
        if name in self.body_offset:
            return "u", self.body_offset[name]
        if name in self.prescribed:
            return "p", self.m * self.prescribed.index(name)
        return None


@dataclass(frozen=True, eq=False)
class Stacking:
    """The unknowns and equations of a :class:`System` for all chains at once: the chains'
    coordinates stacked one after the other (:class:`~.elastic.KinematicPlan`), where each one's
    increment and balance sit in the unknowns (``cu``: coordinate unknowns; ``lu``: the chain
    wrenches' unknowns, lambda), and the parts of the Jacobian that do not change."""

    cu: np.ndarray  # the unknown (and balance equation) of each coordinate
    lu: np.ndarray  # chains x m: the unknowns of each chain's wrench (and its closure equations)
    chain_of: np.ndarray  # the chain of each coordinate
    upstream: np.ndarray  # [k, l] 1 where l moves k's twist within a chain (:attr:`ChainLayout.upstream`)
    held: np.ndarray  # the coordinates kept at their value
    weight_masks: np.ndarray  # massive links x coordinates: 1 where the link is downstream of the coordinate
    springs: tuple  # (coordinates, stiffnesses, q indices, names) of the elastic joints
    joint_coordinate: dict  # joint name -> its coordinate
    joint_coordinates: np.ndarray  # every real joint's coordinate
    joint_idx_v: np.ndarray  # and its velocity index in Pinocchio's model
    pairs: dict  # chain name -> (coordinates, world axes) of its closure's pair
    element_coordinates: np.ndarray  # every element's coordinates, element after element
    element_stiffness: np.ndarray  # the elements' K_eta, block-diagonal over element_coordinates
    chain_first: np.ndarray  # each chain's first coordinate
    ends: np.ndarray  # chains x bodies (free, then prescribed): 1 where the chain ends on the body
    starts: np.ndarray  # chains x bodies: 1 where the chain starts on the body
    body_index: dict  # free or prescribed body -> its column in ends and starts
    free_rows: np.ndarray  # free bodies x m: the unknowns (and balance equations) of each one's twist
    turned: tuple  # per kind of start body (free, held): (coordinates, rows, columns) of their turning in A, B
    start_rows: tuple  # per chain, :meth:`System.body_rows` of its start body
    balance_twists: np.ndarray  # where (flat, in A) each coordinate's twist multiplies its chain's lambda
    closure_twists: np.ndarray  # where (flat, in A) it multiplies the coordinate's increment in the closure
    A0: np.ndarray  # the constant part of A: H (Eqs. 2.27, 3.12), the bodies' +-I in closures and balances
    B0: np.ndarray
    Y0: np.ndarray


def _stacking(sys: System) -> Stacking:
    layout, m = sys.layout, sys.m
    plan = layout.plan
    N, P = sys.size, len(sys.prescribed)
    cu, lu, chain_of, held = [], [], [], []
    Nc = sum(cl.n for cl in layout.chains)
    upstream = np.zeros((Nc, Nc))
    springs = ([], [], [], [])
    joint_coordinate, el_coords, el_blocks, joint_v, pairs = {}, [], [], [], {}
    A0, B0, Y0 = np.zeros((N, N)), np.zeros((N, m * P)), np.zeros((m * P, N))
    for c, cl in enumerate(layout.chains):
        o, cols = sys.chain_offset[cl.chain.name], plan.chain_columns[c]
        cu += range(o, o + cl.n)
        lu.append(range(o + cl.n, o + cl.n + m))
        chain_of += [c] * cl.n
        upstream[cols, cols] = cl.upstream
        A0[o:o + cl.n, o:o + cl.n] = cl.stiffness
        held += [cols.start + kk for kk in range(cl.n) if (cl.chain.name, kk) in sys.held]
        for kk, j in zip(cl.joint_coordinate, cl.chain.joints):
            joint_coordinate[j.name] = cols.start + kk
            joint_v.append(j.idx_v)
            if j.role.elastic:
                for part, value in zip(springs, (cols.start + kk, j.role.stiffness, j.idx_q, j.name)):
                    part.append(value)
        for i, ec in cl.elements:
            el_coords += range(cols.start + cl.offsets[i], cols.start + cl.offsets[i] + ec.size)
            el_blocks.append(ec.stiffness)
        pair = [(cols.start + cl.offsets[i], it) for i, (kind, it) in enumerate(cl.items) if kind == "pair"]
        if pair:
            coordinates, axes = zip(*pair)
            pairs[cl.chain.name] = (np.array(coordinates, dtype=int), np.array(axes, dtype=int))
        # closures T dy + V_start - V_end; the bodies' balances +lambda (end body), -lambda (start body)
        closure = slice(o + cl.n, o + cl.n + m)
        for name, sign in ((cl.chain.start, 1.0), (cl.chain.end, -1.0)):
            where = sys.body_rows(name)
            if where is None:
                continue
            kind, r0 = where
            (A0 if kind == "u" else B0)[closure, r0:r0 + m] += sign * np.eye(m)
            (A0 if kind == "u" else Y0)[r0:r0 + m, closure] -= sign * np.eye(m)
    chain_of = np.array(chain_of, dtype=int)
    masks = np.zeros((len(plan.weights), Nc))
    for w, (_, c, item, _, _) in enumerate(plan.weights):
        cols = plan.chain_columns[c]
        masks[w, cols] = layout.chains[c].item_of <= item
    K_el = block_diagonal(el_blocks)
    cu, lu = np.array(cu, dtype=int), np.array([list(r) for r in lu], dtype=int).reshape(-1, m)
    lu_of = lu[chain_of]  # each coordinate's chain's lambda
    body_index, ends, starts, free_rows = _body_incidence(sys)
    turned, start_rows = _load_term_places(sys, cu)
    return Stacking(
        cu=cu, lu=lu, chain_of=chain_of,
        upstream=upstream, held=np.array(held, dtype=int), weight_masks=masks,
        springs=(np.array(springs[0], dtype=int), np.array(springs[1], dtype=float),
                 np.array(springs[2], dtype=int), springs[3]),
        joint_coordinate=joint_coordinate, joint_coordinates=np.array(list(joint_coordinate.values()), dtype=int),
        joint_idx_v=np.array(joint_v, dtype=int), pairs=pairs, element_coordinates=np.array(el_coords, dtype=int),
        element_stiffness=K_el,
        chain_first=np.array([cols.start for cols in plan.chain_columns], dtype=int), ends=ends, starts=starts,
        body_index=body_index, free_rows=free_rows,
        turned=turned, start_rows=start_rows,
        balance_twists=(cu[:, None] * N + lu_of).ravel(), closure_twists=(lu_of * N + cu[:, None]).ravel(),
        A0=A0, B0=B0, Y0=Y0)


def _body_incidence(sys: System) -> tuple:
    """Which chains end and start on each free and prescribed body (chains x bodies, the free
    bodies first; for the body balances of :func:`evaluate`), the bodies' columns there, and the
    free bodies' unknowns (free bodies x m)."""
    chains, m = sys.layout.chains, sys.m
    body_index = {b: i for i, b in enumerate(sys.free + sys.prescribed)}
    ends, starts = np.zeros((len(chains), len(body_index))), np.zeros((len(chains), len(body_index)))
    for c, cl in enumerate(chains):
        for X, name in ((ends, cl.chain.end), (starts, cl.chain.start)):
            if name in body_index:
                X[c, body_index[name]] = 1.0
    free_rows = np.array([range(sys.body_offset[b], sys.body_offset[b] + m) for b in sys.free], dtype=int)
    return body_index, ends, starts, free_rows.reshape(-1, m)


def _load_term_places(sys: System, cu: np.ndarray) -> tuple:
    """Where :func:`_load_terms` puts a start body's turning of its chains: per kind of start body
    (free: in A, held: in B) the coordinates of the chains starting on one, with their rows and the
    body's twist's columns; and each chain's start body (:meth:`System.body_rows`)."""
    plan, m = sys.layout.plan, sys.m
    start_rows = tuple(sys.body_rows(cl.chain.start) for cl in sys.layout.chains)
    turned = []
    for kind in ("u", "p"):
        on = [(cols, start_rows[c][1]) for c, cols in enumerate(plan.chain_columns)
              if start_rows[c] and start_rows[c][0] == kind]
        k = np.array([kk for cols, _ in on for kk in range(cols.start, cols.stop)], dtype=int)
        r0 = np.array([r for cols, r in on for _ in range(cols.start, cols.stop)], dtype=int)
        turned.append((k, np.repeat(cu[k][:, None], m, axis=1), r0[:, None] + np.arange(m)))
    return tuple(turned), start_rows


def system(layout: ElasticLayout, free_ees: bool = False, held: frozenset = frozenset()) -> System:
    """The unknowns of an equilibrium: end-effectors held (``free_ees`` False) or free, other
    terminal links always free; ``held``: coordinates kept at their value (cached per layout)."""
    cache = layout.systems
    key = (free_ees, frozenset(held))
    if key not in cache:
        cache[key] = _system(layout, free_ees, frozenset(held))
    return cache[key]


def _system(layout: ElasticLayout, free_ees: bool, held: frozenset) -> System:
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
    offsets, body_offset, blocks, a, m = {}, {}, [], 0, len(layout.rows)
    for chains, group_free in _uncoupled_groups(layout, free):  # each group's unknowns one after the other
        start = a
        for c in chains:
            offsets[c.chain.name] = a
            a += c.n + m
        for b in group_free:
            body_offset[b] = a
            a += m
        blocks.append(slice(start, a))
    return System(layout, bodies, free, prescribed, frozenset(held), base, offsets, body_offset, tuple(blocks))


def _uncoupled_groups(layout: ElasticLayout, free: tuple) -> list:
    """The chains (layout order) and free bodies in groups that no equation couples: the chains
    joined by the free bodies they start or end on, with those bodies (in the order of their
    first chain)."""
    group = {c.chain.name: {c.chain.name} for c in layout.chains}
    for b in free:  # every chain on a free body joins one group
        merged = set().union(*(group[c.chain.name] for c in layout.chains if b in (c.chain.start, c.chain.end)))
        for name in merged:
            group[name] = merged
    out, seen = [], set()
    for c in layout.chains:
        if c.chain.name in seen:
            continue
        names = group[c.chain.name]
        seen |= names
        chains = [d for d in layout.chains if d.chain.name in names]
        bodies = [b for b in free if any(b in (d.chain.start, d.chain.end) for d in chains)]
        out.append((chains, bodies))
    return out


# ----------------------------------------------------------------------------- one evaluation


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The equations at a state: residual R, the wrenches W on the prescribed bodies, and (from
    :func:`with_jacobian`) the Jacobian A, B (prescribed twists) with the derivatives of W, Y
    (unknowns) and Z (prescribed twists)."""

    state: ElasticState
    kin: Kinematics
    R: np.ndarray
    W: dict  # prescribed body -> wrench the mechanism applies on it (6, world origin), its loads included
    Lam: np.ndarray  # 6 x coordinates: the wrench transmitted through each (stacked)
    wrench_scale: float  # the largest chain wrench or coordinate torque (:func:`scale_of`)
    loads: Loads  # what the equations were written with (the Jacobian uses the same)
    geometric: bool
    data: pin.Data  # the rigid kinematics at the state (a solve's: valid until its next kinematics)
    body_loads: list  # (body, wrench at the origin, its rate) of the bodies' weights and loads (:func:`_body_loads`)
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    Y: np.ndarray | None = None
    Z: np.ndarray | None = None
    elastic_part: tuple | None = None  # (A, B, Y, Z) without the load terms (the same with geometric=False)


def rest_values(mech, cfg: Configuration) -> dict:
    """Each elastic joint's rest value; a joint without one holds the value it has at ``cfg``."""
    out = {}
    for c in mech.chains:
        for j in c.joints:
            if j.role.elastic:
                out[j.name] = j.role.rest if j.role.rest is not None else float(cfg.q[j.idx_q])
    return out


def evaluate(sys: System, state: ElasticState, rest: dict, loads: Loads = NO_LOADS, jacobian: bool = True,
             geometric: bool = True, data: pin.Data | None = None) -> Evaluation:
    """Residual (and Jacobian, :func:`with_jacobian`) of the equilibrium equations at ``state``;
    ``data``: a Pinocchio ``Data`` of the model to compute the rigid kinematics in (a solve reuses
    one; the evaluation's ``data`` is then valid until the next kinematics computed in it)."""
    layout, mech = sys.layout, sys.layout.mech
    model = mech.model
    rows = layout.row_slice
    g = loads.gravity
    data = pin.Data(model) if data is None else data
    rigid_kinematics(model, data, state.cfg.q)
    kin = deformed_kinematics(state, data, g)
    st = sys.stacking
    T = kin.twists  # 6 x all coordinates
    lam = state.chain_wrenches.T  # 6 x chains
    # the wrench transmitted through each coordinate: its chain's lambda minus the weights downstream of it
    Lam = lam[:, st.chain_of]
    if kin.weights:
        Lam = Lam - np.array([w for w, _, _ in kin.weights]).T @ st.weight_masks
    tau = _coordinate_torques(st, state, rest, loads)
    R = np.zeros(sys.size)
    R[st.cu] = np.einsum("ik,ik->k", Lam, T) - tau  # Lambda_k . t_k = tau_k (Eq. 2.12 per coordinate)
    R[st.cu[st.held]] = 0.0
    R[st.lu] = kin.closures[:, rows]
    # on every free and prescribed body: lambda of the chains ending on it, -Lambda_0 of those starting on it
    on_bodies = lam @ st.ends - Lam[:, st.chain_first] @ st.starts  # 6 x (free, then prescribed)
    body_loads = _body_loads(sys, state, data, loads)
    for name, wrench, _ in body_loads:  # bodies' own weights and loads
        on_bodies[:, st.body_index[name]] += wrench
    nf = len(sys.free)
    R[st.free_rows] = on_bodies[rows, :nf].T
    W = {b: on_bodies[:, nf + i] for i, b in enumerate(sys.prescribed)}
    _hold_undeclared_directions(sys, state, R, None, None)
    scale = max(float(np.abs(lam).max(initial=0.0)), float(np.abs(tau).max(initial=0.0)))
    ev = Evaluation(state=state, kin=kin, R=R, W=W, Lam=Lam, wrench_scale=scale, loads=loads, geometric=geometric,
                    data=data, body_loads=body_loads)
    return with_jacobian(sys, ev) if jacobian else ev


def with_jacobian(sys: System, ev: Evaluation, elastic_part: bool = True) -> Evaluation:
    """The evaluation with its Jacobian (A, B, Y, Z and, with ``elastic_part``, the same without the
    load terms), from its kinematics, loads and ``geometric`` (False: H and T only); ``ev.data``
    must still hold its state's rigid kinematics."""
    st, m, P = sys.stacking, sys.m, len(sys.prescribed)
    state, T = ev.state, ev.kin.twists
    rows = sys.layout.row_slice
    A, B, Y, Z = st.A0.copy(), st.B0.copy(), st.Y0.copy(), np.zeros((m * P, m * P))
    TT = T[rows].T.ravel()  # coordinates x m
    A.flat[st.balance_twists] = TT  # the balances' lambda . t_k
    A.flat[st.closure_twists] = TT  # the closures' T dy
    parts = [(A, B, Y, Z)]
    if ev.geometric:
        # the load terms (G_Lambda, G_w, the end-effector loads' rates) added to a copy, so that the
        # elastic part of K (the same equations without them) comes from the same evaluation
        if elastic_part:
            parts.append(tuple(X.copy() for X in parts[0]))
        Af, Bf, Yf, Zf = parts[-1]
        _load_terms(sys, ev, Af, Bf, Yf, Zf)
        for name, _, rate in ev.body_loads:
            _put_body(Af, Zf, sys.body_rows(name), rate[rows, rows])
    for X, Xb, _, _ in parts:  # a held coordinate: dy = 0; a free end-effector's undeclared directions
        X[st.cu[st.held]] = 0.0
        Xb[st.cu[st.held]] = 0.0
        X[st.cu[st.held], st.cu[st.held]] = 1.0
        _hold_undeclared_directions(sys, state, None, X, Xb)
    A, B, Y, Z = parts[-1]
    return Evaluation(state=state, kin=ev.kin, R=ev.R, W=ev.W, Lam=ev.Lam, wrench_scale=ev.wrench_scale,
                      loads=ev.loads, geometric=ev.geometric, data=ev.data, body_loads=ev.body_loads, A=A, B=B,
                      Y=Y, Z=Z, elastic_part=parts[0] if elastic_part else None)  # (dataclasses.replace: 3x slower)


def _body_loads(sys: System, state: ElasticState, data: pin.Data, loads: Loads):
    """(body, wrench at the origin, its rate as the body moves) of every body's own weight and of the
    given wrench on a free end-effector (a held one's acts on the hold, not on the equations)."""
    if loads.gravity is None and not loads.wrenches:
        return []
    mech = sys.layout.mech
    out = []
    for name in sys.free + sys.prescribed:
        body = sys.bodies[name]
        wb = body_weight(mech, data, body, loads.gravity)
        if wb is not None:
            out.append((name, wb[0], weight_rate(wb[1], wb[2])))
        ext = _external_wrench(mech, state.cfg, data, body, loads) if name in sys.free else None
        if ext is not None:
            out.append((name, ext[0], ext[1]))
    return out


def _load_terms(sys: System, ev: Evaluation, Ag, Bg, Yg, Zg) -> None:
    """The load terms of the Jacobian at ``ev``, added to A, B, Y, Z (``Ag`` ...): G_Lambda, G_w of
    the coordinates' balances, and what a start body's motion does to its chains (it turns their
    twists and moves their links).

    A coordinate l upstream of k turns t_k about t_l: d t_k / d y_l = [t_l, t_k], and
    Lambda_k . [t_l, t_k] = -Lambda_k . ad(t_k) t_l = t_l . Q_k with Q_k = -ad(t_k)^T Lambda_k: one
    product for all chains. Within an element (twists Ad(F exp(delta)) J_r(delta) U), d xi_a / d eta_b =
    [xi_b, xi_a] + Ad(F exp(delta)) (dJ_r / d eta_b) U e_a (:func:`_element_forms`).
    """
    T, Lam, weights = ev.kin.twists, ev.Lam, ev.kin.weights
    if not Lam.any():  # nothing transmitted (a solve's rigid start without weights): no load terms
        return
    st, layout, m = sys.stacking, sys.layout, sys.m
    rows = layout.row_slice
    plan = layout.plan
    Q = -(Lam.T[:, None, :] @ ads(T.T))[:, 0, :].T  # Q_k = -ad(t_k)^T Lambda_k
    G = (Q.T @ T) * st.upstream  # [k, l] = Lambda_k . [t_l, t_k] = t_l . Q_k
    if plan.element_columns:
        rows_k, cols_l, e, a, b = plan.element_blocks
        G[rows_k, cols_l] += _element_forms(layout, ev.state, ev.kin, Lam)[e, a, b]
    rates = [weight_rate(fw, com) for _, fw, com in weights]  # Gamma of each massive link
    upstream_of = [np.flatnonzero(mask) for mask in st.weight_masks[:len(weights)]]  # the coordinates moving it
    for Gm, idx in zip(rates, upstream_of):  # the links' weights, moving with the coordinates upstream
        G[np.ix_(idx, idx)] -= T[:, idx].T @ Gm @ T[:, idx]
    for cols in plan.chain_columns:  # G is block-diagonal: each chain's coordinates (contiguous in A too)
        o = st.cu[cols.start]
        Ag[o:o + cols.stop - cols.start, o:o + cols.stop - cols.start] += G[cols, cols]
    # a start body's motion V turns its chains' twists: Lambda_k . [V, t_k] = Q_k . V (free body: in A; held: in B)
    for X, (k, r, c) in zip((Ag, Bg), st.turned):
        if len(k):
            X[r, c] += Q[rows][:, k].T
    for (_, wc, _, _, _), Gm, idx in zip(plan.weights, rates, upstream_of):  # and moves their links
        where = st.start_rows[wc]
        if where is None:
            continue
        kind, r0 = where
        (Ag if kind == "u" else Bg)[st.cu[idx], r0:r0 + m] -= (T[:, idx].T @ Gm)[:, rows]
        (Ag if kind == "u" else Yg)[r0:r0 + m, st.cu[idx]] += (Gm @ T[:, idx])[rows]
        _put_body(Ag, Zg, where, Gm[rows, rows])


def _hold_undeclared_directions(sys: System, state: ElasticState, R, A, B) -> None:
    """A free end-effector that declares its directions (``directions="x y"``: a point) is held in
    the others, as its K is (:mod:`.subspace`): its balance is taken about its reference point,
    and the balance along each undeclared direction is replaced by that twist component staying
    zero (its wrench there goes to the constraint, :attr:`RestrictedStiffness.constraint_wrench`)."""
    if not sys.declaring:
        return
    mech, rows = sys.layout.mech, list(sys.layout.rows)
    axes = axes_for(mech.planar)
    for name in sys.declaring:
        ee = sys.bodies[name].ee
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
                A[r0 + i, block] = X[i]
                B[r0 + i] = 0.0


def _put_body(A, Z, where, block):
    """A block in the balance of a body (``where``: :meth:`System.body_rows`) against that body's own
    twist: in A for a free body, in Z for a prescribed one."""
    kind, r0 = where
    m = block.shape[0]
    (A if kind == "u" else Z)[r0:r0 + m, r0:r0 + m] += block


def _coordinate_torques(st: Stacking, state: ElasticState, rest: dict, loads: Loads) -> np.ndarray:
    """tau_k of every coordinate (stacked): -k (q - q0) plus given torques for joints (Eq. 2.27),
    -K_eta eta for elements (Eq. 3.12)."""
    tau = np.zeros(len(st.cu))
    coords, k, idx_q, names = st.springs
    if len(coords):
        tau[coords] = -k * (state.cfg.q[idx_q] - np.array([rest[name] for name in names]))
    for name, value in loads.torques.items():
        if name in st.joint_coordinate:
            tau[st.joint_coordinate[name]] += value
    if len(st.element_coordinates):
        tau[st.element_coordinates] = -st.element_stiffness @ state.deformation_coordinates
    return tau


def _element_forms(layout: ElasticLayout, state: ElasticState, kin: Kinematics, Lam: np.ndarray) -> np.ndarray:
    """Per element (in the plan's order, padded to 6 x 6): [a, b] = Lambda_e . Ad(F exp(delta))
    (dJ_r / d eta_b) U e_a, the change of its twists' work through J_r, for every element of the
    mechanism at once (:func:`~pm2e_pin.kinematics.stacked.right_jacobian_form_derivatives`)."""
    plan = layout.plan
    first = plan.element_first
    mus = (np.swapaxes(kin.element_adjoints, 1, 2) @ Lam[:, first].T[:, :, None])[:, :, 0]  # in each element's frame
    N = right_jacobian_form_derivatives(state.deformations, mus)
    return np.swapaxes(plan.U, 1, 2) @ np.swapaxes(N, 1, 2) @ plan.U  # U^T N^T U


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


def apply_step(sys: System, state: ElasticState, du: np.ndarray, step: float = 1.0,
               data: pin.Data | None = None) -> ElasticState:
    """The state moved by ``step * du``: joint increments and body twists through Pinocchio's
    integrate, element coordinates and wrenches added. ``data``: a ``Data`` of the model that holds
    the kinematics at the state (an evaluation's), to compute the new ones in."""
    layout, m = sys.layout, sys.m
    st = sys.stacking
    model = layout.mech.model
    rows = layout.row_slice
    dv = np.zeros(model.nv)
    dv[st.joint_idx_v] = step * du[st.cu[st.joint_coordinates]]
    eta = state.deformation_coordinates + step * du[st.cu[st.element_coordinates]]
    lam = state.chain_wrenches.copy()
    lam[:, rows] += step * du[st.lu]
    pairs = dict(state.pairs)
    for name, (coordinates, axes) in st.pairs.items():
        turn = np.zeros(3)
        turn[axes] = step * du[st.cu[coordinates]]
        pairs[name] = pin.exp3(turn) @ pairs[name]
    ee = dict(state.cfg.ee)
    if sys.free and data is None:
        data = pin.Data(model)
        pin.forwardKinematics(model, data, state.cfg.q)
    for b in sys.free:
        body = sys.bodies[b]
        V = np.zeros(6)
        V[rows] = step * du[sys.body_offset[b]:sys.body_offset[b] + m]
        if body.joint_id < 0:  # a serial arm's end-effector: its target moves with the tip
            ee[body.ee] = exp_twist(V) * ee[body.ee]
            continue
        s = model.idx_vs[body.joint_id]
        dv[s:s + 6] = data.oMi[body.joint_id].actInv(pin.Motion(to_pinocchio(V))).vector  # in the body's frame
    q = pin.integrate(model, state.cfg.q, dv)
    moved = [sys.bodies[b] for b in sys.free if sys.bodies[b].ee is not None and sys.bodies[b].joint_id > 0]
    if moved:  # a free end-effector's placement, from its floating joint
        pin.forwardKinematics(model, data, q)
        for body in moved:
            ee[body.ee] = data.oMi[body.joint_id].copy()
    cfg = replace(state.cfg, q=q, ee=ee, data=None)
    return ElasticState.from_stacked(layout, cfg, eta, lam, pairs)


# ----------------------------------------------------------------------------- Newton


@dataclass(frozen=True, eq=False)
class Solution:
    state: ElasticState
    evaluation: Evaluation
    iterations: int  # steps from the start to this state (Newton and chord)
    residual: float
    evaluations: int = 0  # of the equations, in the whole solve (at the round-off floor: past this state too)
    jacobians: int = 0  # of them with the Jacobian: one per Newton step and the one at the solution (for K)


def scale_of(ev: Evaluation, sys: System) -> np.ndarray:
    """Per equation, the scale against which its residual is small: 1 m / 1 rad for closures; for
    balances the largest joint torque or chain wrench, and at least what the stiffest joint or
    element gives for a micrometre (a microradian), so that an unloaded mechanism's round-off
    does not count as a residual."""
    s = np.full(sys.size, max(1e-9, 1e-6 * sys.layout.stiffest, ev.wrench_scale))
    s[sys.stacking.lu] = 1.0
    return s


def solve(sys: System, state: ElasticState, rest: dict, loads: Loads = NO_LOADS, geometric: bool = True,
          tol: float = NEWTON_TOL, max_iter: int = MAX_ITER, what: str = "the elastic equilibrium") -> Solution:
    """Newton's method on the equilibrium equations from ``state``, its chain wrenches as they are (a
    rigid state's are zero: the equations are linear in them, so the first step finds them).

    A step reuses the last Jacobian (a chord step) where that is predicted to converge: after a
    step that contracted the residual by rho, the last Jacobian's error relative to the present
    one is of the order of rho (quadratic convergence; with ``geometric=False`` rho is a linear
    rate), so a chord step leaves of the order of rho times the residual, and more where the
    Jacobian changes faster than that (the margin CHORD_MARGIN allows for it). Where CHORD_MARGIN
    x rho x the residual is below ``tol``, or where the solve waits at the round-off floor, the
    step forms no Jacobian: on the bundled models' poses every chord step so chosen reaches the
    tolerance (tests/statics/test_equilibrium.py). Every step is chosen by the same rule again, and
    only the residual decides convergence. The solution's evaluation carries a Jacobian formed
    at the solution (for K). A diverging iterate overflows quietly and is refused by name."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _newton(sys, state, rest, loads, geometric, tol, max_iter, what)


def _newton(sys: System, state: ElasticState, rest: dict, loads: Loads, geometric: bool, tol: float, max_iter: int,
            what: str) -> Solution:
    model = sys.layout.mech.model
    data = pin.Data(model)  # one for the whole solve (creating one costs more than the kinematics in it)
    iters = max_iter if geometric else 20 * max_iter
    best, stalled, lu, last, jacobians = None, 0, None, None, 0
    for it in range(iters + 1):
        ev = evaluate(sys, state, rest, loads, jacobian=False, geometric=geometric, data=data)
        err = float(np.abs(ev.R / scale_of(ev, sys)).max(initial=0.0))
        if not np.isfinite(err):
            break
        if err < tol:
            return Solution(state, with_jacobian(sys, ev), it, err, it + 1, jacobians + 1)
        if best is None or err < 0.5 * best.residual:
            best, stalled = Solution(state, ev, it, err), 0
        else:
            stalled += 1
        if stalled >= STALL and best.residual < ROUND_OFF_FLOOR:  # the round-off floor, above the tolerance
            rigid_kinematics(model, data, best.state.cfg.q)  # its evaluation's data, at its state again
            return replace(best, evaluation=with_jacobian(sys, best.evaluation), evaluations=it + 1,
                           jacobians=jacobians + 1)
        rho = err / last if last else np.inf
        at_floor = stalled > 0 and best.residual < ROUND_OFF_FLOOR  # waiting STALL steps: residuals are enough
        chord = lu is not None and (at_floor or (rho <= CHORD_CONTRACTION and CHORD_MARGIN * rho * err < tol))
        if not chord:  # a Newton step
            jacobians += 1
            lu = factorise(with_jacobian(sys, ev, elastic_part=False).A, sys)
        last = err
        du = lu_solve(lu, -ev.R, sys, f"{what}: the equations are singular (a free motion without stiffness)")
        state = apply_step(sys, state, du, data=data)
    size = f"residual {err:.3g}" if np.isfinite(err) else "the residual overflows"
    raise StiffnessError(sys.layout.mech.files, None, f"{what} does not converge ({size} after {it} steps)")


def factorise(A: np.ndarray, sys: System) -> tuple:
    """The LU factors (partial pivoting, Eigen's PartialPivLU through eigenpy, which Pinocchio
    brings) of each diagonal block of A over :attr:`System.blocks` (the chains joined by free
    bodies, with those bodies: A is block-diagonal over them). For blocks of a few tens of unknowns
    they are faster than numpy's solve (docs/architecture.md), and scipy.linalg would cost a
    single ``exact`` run 0.13 to 0.22 s of imports."""
    return tuple((idx, eigenpy.PartialPivLU(A[idx, idx])) for idx in sys.blocks)


def lu_solve(factors: tuple, b: np.ndarray, sys: System, problem: str) -> np.ndarray:
    """A^-1 b from :func:`factorise`'s factors (b a vector or a matrix of columns);
    StiffnessError(problem) where A is singular (a zero pivot: the solution is not finite)."""
    x = np.empty_like(b)
    for idx, lu in factors:
        x[idx] = lu.solve(b[idx])
    if not np.isfinite(x).all():
        raise StiffnessError(sys.layout.mech.files, None, problem)
    return x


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
    rows = sys.layout.row_slice
    return np.concatenate([ev.W[b][rows] for b in end_effector_blocks(sys)])


def origin_stiffnesses(sys: System, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
    """K_O (end-effectors in the mechanism's order, analysis rows) = Y A^-1 B - Z, reordered (the
    implicit function theorem on the equilibrium equations), of the full equations and of the
    equations without their load terms (the elastic part of K)."""
    parts = [(ev.A, ev.B, ev.Y, ev.Z), ev.elastic_part]
    singular = ("the elastic model's equations are singular at this equilibrium (a chain at a singular pose, or a "
                "motion nothing resists): K is not defined there")
    X = [lu_solve(factorise(A, sys), B, sys, singular) for A, B, _, _ in parts]
    m = sys.m
    order = [sys.prescribed.index(b) for b in end_effector_blocks(sys)]
    full, elastic = (Y @ Xi - Z for (_, _, Y, Z), Xi in zip(parts, X))
    if order != sorted(order):
        idx = np.concatenate([np.arange(m * i, m * (i + 1)) for i in order])
        full, elastic = full[np.ix_(idx, idx)], elastic[np.ix_(idx, idx)]
    return full, elastic
