"""The elastic model of a mechanism: its coordinates, its deformed kinematics and its equilibrium
equations (the model behind ``loading="exact"`` and ``pm2e deflect``; docs/loading-term.md).

The model. Every chain is a serial sequence of coordinates from its start body to its end body:

- its real joints, 1 DoF each, with the spring energy 1/2 k (q - q0)^2 (Eq. 2.27; none for a
  zero-stiffness joint);
- with structural compliance, its structural elements (``<pm2e:beam>``, ``<pm2e:cross_flexure>``,
  ``<pm2e:compliance>``), each an elastic body-fixed deformation of the element's frame: the part
  downstream of the element is displaced by exp(delta) relative to the part upstream, with
  delta = U eta in the exponential coordinates of SE(3) (thesis order [rotation; translation], the
  element's frame), U a basis of the element's compliant directions (6 for a beam, 5 for a cross
  flexure, whose joint axis is the joint's) and the energy 1/2 eta^T K_eta eta, K_eta = (U^T C U)^-1
  (Eqs. 3.10, 3.12, 3.13). The exponential chart makes the element independent of how its frame's
  axes are numbered; a link's own mass sits upstream of the elements on it.

- the pair a ball (point) closure leaves free at the chain's tip: rotations about the world axes
  x, y, z (about z) through the tip point, without stiffness, after every other coordinate.

The bodies are the base (fixed), the end-effectors and, in a PM2E, the other terminal links. Each
chain closes on its end body (``<pm2e:loop>``; a serial arm's chain on its end-effector target).
In equilibrium, with Lambda_k the wrench transmitted through coordinate k (the wrench lambda the chain
applies on its end body, minus the weights of the links downstream of k, all at the world origin),
every coordinate k of every chain balances

    Lambda_k . t_k = tau_k                                     (Eq. 2.12, one coordinate at a time)

with t_k its twist (world origin) and tau_k = -dU/dy_k plus given joint torques; every free body
balances the wrenches of its chains and its weight. Nothing is assumed about the constrained
directions: the wrenches there follow from compatibility of the elements.

This module gives the model's coordinates (:class:`ElasticLayout`) and a state
(:class:`ElasticState`: joint values, element deformations, chain wrenches) with its deformed
kinematics (:func:`deformed_kinematics`); :mod:`.equilibrium` writes its equilibrium equations and
solves them, :mod:`.tangent` differentiates them.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..kinematics.assembly import Configuration
from ..kinematics.screws import from_pinocchio
from ..kinematics.stacked import adjoint_to, exps, right_jacobians, se3_inverses, skew
from ..labelled import analysis_rows
from ..model.elements import StructuralElement, chain_items
from ..model.mechanism import Mechanism
from ..model.topology import Chain
from .structural import element_carrier, element_placement

#: the compliance of an element below this fraction of its largest is a rigid direction
RIGID_DIRECTION = 1e-12
ORIGIN = np.zeros(3)


# ----------------------------------------------------------------------------- layout


@dataclass(frozen=True, eq=False)
class ElementCoordinates:
    """A structural element as coordinates of the elastic model."""

    element: StructuralElement
    U: np.ndarray  # 6 x r: the compliant directions (element frame, thesis order)
    stiffness: np.ndarray  # r x r: K_eta = (U^T C U)^-1
    on_end_body: bool  # its frame is on the chain's end body, not on a chain link or the start body

    @property
    def size(self) -> int:
        return self.U.shape[1]


@dataclass(frozen=True, eq=False)
class ChainLayout:
    """The coordinates of one chain, in order from its start body: joints and elements."""

    chain: Chain
    items: tuple  # ("joint", k), ("element", ElementCoordinates) or ("pair", axis 0..2) of a ball/point closure
    offsets: tuple  # first coordinate of each item
    n: int  # number of coordinates
    item_of: np.ndarray  # item index of each coordinate
    joint_coordinate: tuple  # coordinate index of each real joint (chain order)

    @cached_property
    def elements(self) -> list[tuple[int, ElementCoordinates]]:
        return [(i, it) for i, (kind, it) in enumerate(self.items) if kind == "element"]

    @cached_property
    def upstream(self) -> np.ndarray:
        """1 where coordinate l moves coordinate k's twist ([k, l]: l's item upstream of k's, or the same
        element), else 0 (n x n)."""
        return (self.item_of[None, :] <= self.item_of[:, None]).astype(float)

    @cached_property
    def stiffness(self) -> np.ndarray:
        """H = -d tau / dy: the joints' spring stiffnesses (Eq. 2.27) and the elements' K_eta (Eq. 3.12), n x n."""
        H = np.zeros((self.n, self.n))
        for i, (kind, it) in enumerate(self.items):
            o = self.offsets[i]
            if kind == "joint":
                j = self.chain.joints[it]
                H[o, o] = j.role.stiffness if j.role.elastic else 0.0
            elif kind == "element":
                H[o:o + it.size, o:o + it.size] = it.stiffness
        return H


@dataclass(frozen=True, eq=False)
class ElasticLayout:
    """The elastic model's coordinates for one mechanism, one set of options (cached with the
    mechanism, which it refers to weakly so that the cache does not keep it alive)."""

    mechanism: weakref.ReferenceType  # to the Mechanism
    chains: tuple  # ChainLayout, in the mechanism's chain order
    structural: bool
    torsion: str | None
    rows: tuple  # the analysis rows (planar: rz x y)

    @property
    def size(self) -> int:
        return sum(c.n for c in self.chains)

    @cached_property
    def row_slice(self) -> slice:
        """The analysis rows as a slice of a 6-vector (they are contiguous: rz x y, or all six)."""
        assert self.rows == tuple(range(self.rows[0], self.rows[-1] + 1))
        return slice(self.rows[0], self.rows[-1] + 1)

    @cached_property
    def stiffest(self) -> float:
        """The largest joint stiffness or element stiffness (N m/rad, N/m): a scale for residuals."""
        values = [j.role.stiffness for c in self.chains for j in c.chain.joints if j.role.elastic]
        values += [float(np.abs(ec.stiffness).max()) for c in self.chains for _, ec in c.elements]
        return max(values, default=0.0)

    def chain(self, name: str) -> ChainLayout:
        return next(c for c in self.chains if c.chain.name == name)

    @property
    def mech(self) -> Mechanism:
        mech = self.mechanism()
        if mech is None:
            raise ReferenceError("the mechanism of this elastic layout no longer exists (keep the Mechanism "
                                 "while using a result's equilibrium state)")
        return mech

    @cached_property
    def plan(self) -> KinematicPlan:
        return _kinematic_plan(self)

    @cached_property
    def systems(self) -> dict:
        """The equilibrium problems on these coordinates (:func:`~.equilibrium.system` caches them here)."""
        return {}


@dataclass(frozen=True, eq=False)
class KinematicPlan:
    """Where every chain's joints and elements sit among the stacked coordinates of all chains (the
    chains' coordinates one after the other), so that :func:`deformed_kinematics` computes them for
    the whole mechanism at once."""

    chain_columns: tuple  # per chain: the slice of its coordinates
    joint_ids: np.ndarray  # Pinocchio joint of every real joint (chain order, chain after chain)
    joint_v: np.ndarray  # its velocity index
    joint_columns: np.ndarray  # its column
    joint_after: np.ndarray  # the element whose displacement it follows (its chain's last one upstream; ne: none)
    weights: tuple  # (joint index, chain index, item index, mass, COM in the joint's frame) of massive links
    carriers: tuple  # per element: (True, frame id) for a frame, (False, joint id) for a joint's parent side
    local: np.ndarray  # ne x 4 x 4: each element's frame on its carrier
    element_chain: np.ndarray  # the chain of each element
    on_end_body: np.ndarray  # the elements whose frame is on their chain's end body
    previous: np.ndarray  # the element before it in its chain (ne: none)
    levels: tuple  # the elements that are first in their chain, second, ...
    pairs: tuple  # (chain, coordinate, world axis) of every coordinate of a ball or point closure's pair
    element_columns: tuple  # the slice of its coordinates
    last_element: np.ndarray  # per chain: its last element (ne: none)
    chain_index: dict  # chain name -> its index
    U: np.ndarray  # ne x 6 x 6: each element's compliant directions, padded with zero columns
    element_coordinates: tuple  # (coordinate, element, column of U) of every element coordinate
    element_blocks: tuple  # (coordinate k, coordinate l, element, a, b) of every entry of the elements' r x r blocks
    U_stacked: np.ndarray  # 6 ne x (elements' coordinates): the U of every element, block-diagonal
    element_slices: tuple  # (element name, the slice of its coordinates among all elements' stacked), layout order
    element_first: np.ndarray  # each element's first coordinate
    identities: np.ndarray  # ne + 1 identity placements (4 x 4)


def _kinematic_plan(layout: ElasticLayout) -> KinematicPlan:
    model = layout.mech.model
    cols, ids, vs, jcols, after, weights = [], [], [], [], [], []
    carriers, local, echain, first, ecols, last, Us = [], [], [], [], [], [], []
    start = 0
    for c, cl in enumerate(layout.chains):
        cols.append(slice(start, start + cl.n))
        previous = None
        for i, (kind, it) in enumerate(cl.items):
            o = start + cl.offsets[i]
            if kind == "joint":
                j = cl.chain.joints[it]
                inertia = model.inertias[j.joint_id]
                if inertia.mass > 0:
                    weights.append((len(ids), c, i, float(inertia.mass), np.array(inertia.lever)))
                ids.append(j.joint_id)
                vs.append(j.idx_v)
                jcols.append(o)
                after.append(previous)
            elif kind == "element":
                el = it.element
                carriers.append(element_carrier(model, el))
                Us.append(np.pad(it.U, ((0, 0), (0, 6 - it.size))))
                local.append(el.placement.homogeneous)
                echain.append(c)
                first.append(previous is None)
                ecols.append(slice(o, o + it.size))
                previous = len(local) - 1
        last.append(previous)
        start += cl.n
    ne = len(local)
    ne = len(local)
    pairs = tuple((c, cols[c].start + cl.offsets[i], it) for c, cl in enumerate(layout.chains)
                  for i, (kind, it) in enumerate(cl.items) if kind == "pair")
    return KinematicPlan(
        chain_columns=tuple(cols), joint_ids=np.array(ids, dtype=int), joint_v=np.array(vs, dtype=int),
        joint_columns=np.array(jcols, dtype=int),
        joint_after=np.array([ne if a is None else a for a in after], dtype=int),
        weights=tuple(weights), carriers=tuple(carriers), local=np.array(local).reshape(-1, 4, 4),
        element_chain=np.array(echain, dtype=int),
        on_end_body=np.flatnonzero([ec.on_end_body for cl in layout.chains for _, ec in cl.elements]),
        previous=np.array([ne if f else e - 1 for e, f in enumerate(first)], dtype=int), levels=_levels(first),
        pairs=pairs, element_columns=tuple(ecols),
        last_element=np.array([ne if a is None else a for a in last], dtype=int),
        chain_index={cl.chain.name: c for c, cl in enumerate(layout.chains)},
        U=np.array(Us).reshape(-1, 6, 6),
        element_coordinates=_indices([(c.start + a, e, a) for e, c in enumerate(ecols) for a in _span(c)], 3),
        element_blocks=_indices([(c.start + a, c.start + b, e, a, b) for e, c in enumerate(ecols)
                                 for a in _span(c) for b in _span(c)], 5),
        U_stacked=block_diagonal([U[:, :c.stop - c.start] for U, c in zip(Us, ecols)]),
        element_slices=_element_slices(layout),
        element_first=np.array([c.start for c in ecols], dtype=int),
        identities=np.broadcast_to(np.eye(4), (ne + 1, 4, 4)).copy())


def _element_slices(layout: ElasticLayout) -> tuple:
    """(element name, the slice of its coordinates among all elements' coordinates stacked)."""
    out, start = [], 0
    for cl in layout.chains:
        for _, ec in cl.elements:
            out.append((ec.element.name, slice(start, start + ec.size)))
            start += ec.size
    return tuple(out)


def block_diagonal(blocks: list) -> np.ndarray:
    """The matrices of ``blocks`` along the diagonal of one matrix (zeros elsewhere)."""
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


def _levels(first: list) -> tuple:
    """The elements by their place in their chain (its first elements, its second, ...)."""
    place = []
    for e, f in enumerate(first):
        place.append(0 if f else place[e - 1] + 1)
    return tuple(np.flatnonzero(np.array(place) == p) for p in range(max(place, default=-1) + 1))


def _span(cols: slice) -> range:
    return range(cols.stop - cols.start)


def _indices(rows: list, width: int) -> tuple:
    """Columns of integer index arrays from a list of index tuples."""
    table = np.array(rows, dtype=int).reshape(-1, width)
    return tuple(table[:, i] for i in range(width))


_LAYOUTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def elastic_layout(mech: Mechanism, structural: bool = True, torsion: str | None = None) -> ElasticLayout:
    """The coordinates of the elastic model (cached per mechanism and options).

    A chain may have fewer coordinates than the analysis space (a lower-mobility chain without
    structural compliance): it is then rigid in its constrained directions, which a free body at
    one of its ends can follow (:func:`pm2e_pin.statics.equilibrium.system` refuses it between two
    held bodies).
    """
    key = (structural, torsion)
    cache = _LAYOUTS.setdefault(mech, {})
    if key not in cache:
        cache[key] = _layout(mech, structural, torsion)
    return cache[key]


def _layout(mech: Mechanism, structural: bool, torsion) -> ElasticLayout:
    rows = tuple(analysis_rows(mech.planar))
    chains = []
    for chain in mech.chains:
        elements = mech.elements_of(chain) if structural else ()
        items, offsets, item_of, joint_coordinate, n = [], [], [], [], 0
        pair = [("pair", a) for a in ((0, 1, 2) if chain.pair_dofs == 3 else (2,) if chain.pair_dofs else ())]
        for kind, it in chain_items(mech.model, chain, elements) + pair:
            offsets.append(n)
            if kind in ("joint", "pair"):
                items.append((kind, it))
                if kind == "joint":
                    joint_coordinate.append(n)
                item_of.append(len(items) - 1)
                n += 1
            else:
                ec = _element_coordinates(mech, chain, it, torsion, rows)
                items.append(("element", ec))
                item_of += [len(items) - 1] * ec.size
                n += ec.size
        layout = ChainLayout(chain, tuple(items), tuple(offsets), n, np.array(item_of, dtype=int),
                             tuple(joint_coordinate))
        chains.append(layout)
    return ElasticLayout(weakref.ref(mech), tuple(chains), structural, torsion, rows)


def _element_coordinates(mech: Mechanism, chain: Chain, el: StructuralElement, torsion, rows) -> ElementCoordinates:
    C = el.compliance(torsion)
    if mech.planar:  # in-plane deformations only, as a planar analysis keeps the rows rz x y
        data = pin.Data(mech.model)
        pin.framesForwardKinematics(mech.model, data, pin.neutral(mech.model))
        R = element_placement(mech.model, data, el).rotation
        basis = np.kron(np.eye(2), R.T) @ np.eye(6)[:, list(rows)]  # world rz, x, y in the element's axes
    else:
        basis = np.eye(6)
    w, V = np.linalg.eigh(basis.T @ C @ basis)
    keep = w > RIGID_DIRECTION * w.max()
    U = basis @ V[:, keep]
    return ElementCoordinates(el, U, np.diag(1.0 / w[keep]), _on_end_body(mech, chain, el))


def _on_end_body(mech: Mechanism, chain: Chain, el: StructuralElement) -> bool:
    """Is the element's frame carried by the chain's end body (not by a chain link or its start body)?"""
    model = mech.model
    carrier = model.parents[el.joint_id] if el.joint_id is not None else model.frames[el.frame_id].parentJoint
    chain_joints = {j.joint_id for j in chain.joints} | {model.parents[chain.joints[0].joint_id]}
    return carrier not in chain_joints


# ----------------------------------------------------------------------------- state


@dataclass(frozen=True, eq=False)
class ElasticState:
    """A state of the elastic model: the configuration (joint values, body placements), every
    element's deformation eta and every chain's wrench lambda on its end body (world origin). Its
    dicts are not to be changed once it is made (its stacked deformations are cached): a new state
    is made with :func:`dataclasses.replace`."""

    layout: ElasticLayout
    cfg: Configuration  # q: joints and bodies; ee: the end-effector placements
    eta: dict = field(default_factory=dict)  # element name -> eta (r)
    wrenches: dict = field(default_factory=dict)  # chain name -> lambda (6, thesis order, world origin)
    pairs: dict = field(default_factory=dict)  # chain name -> rotation (3x3, world) of its closure's pair

    @classmethod
    def from_stacked(cls, layout: ElasticLayout, cfg: Configuration, coordinates: np.ndarray, lambdas: np.ndarray,
                     pairs: dict) -> ElasticState:
        """A state from its elements' coordinates and its chain wrenches stacked
        (:attr:`deformation_coordinates`, :attr:`chain_wrenches`, which it keeps)."""
        eta = {name: coordinates[cols] for name, cols in layout.plan.element_slices}  # views of coordinates
        state = cls(layout, cfg, eta, {cl.chain.name: w for cl, w in zip(layout.chains, lambdas)}, pairs)
        # the cached properties, already known (a cached_property keeps its value in the instance's __dict__;
        # the arrays are shared with eta and wrenches, which is safe as a state is not changed once made)
        state.__dict__["deformation_coordinates"] = coordinates
        state.__dict__["chain_wrenches"] = lambdas
        return state

    @cached_property
    def chain_wrenches(self) -> np.ndarray:
        """lambda of every chain, stacked in the layout's order (chains x 6)."""
        return np.array([self.wrenches[cl.chain.name] for cl in self.layout.chains]).reshape(-1, 6)

    @cached_property
    def deformation_coordinates(self) -> np.ndarray:
        """eta of every element, stacked in the layout's order (chain after chain)."""
        slices = self.layout.plan.element_slices
        return np.concatenate([self.eta[name] for name, _ in slices]) if slices else np.zeros(0)

    @cached_property
    def deformations(self) -> np.ndarray:
        """delta = U eta of every element, in the layout's order (n_elements x 6)."""
        return (self.layout.plan.U_stacked @ self.deformation_coordinates).reshape(-1, 6)

    def deformation(self, name: str) -> np.ndarray:
        """delta = U eta of an element (6, its frame, thesis order)."""
        for c in self.layout.chains:
            for _, ec in c.elements:
                if ec.element.name == name:
                    return ec.U @ self.eta[name]
        raise KeyError(name)


def rigid_state(layout: ElasticLayout, cfg: Configuration) -> ElasticState:
    """The undeformed state at a configuration (no chain wrench yet); a closure's pair turns the
    chain's tip onto its end body's frame."""
    eta = {ec.element.name: np.zeros(ec.size) for c in layout.chains for _, ec in c.elements}
    pairs = {}
    model = layout.mech.model
    if any(c.chain.pair_dofs for c in layout.chains):
        data = pin.Data(model)
        pin.framesForwardKinematics(model, data, cfg.q)
        for c in layout.chains:
            if c.chain.pair_dofs:
                R = _goal(layout.mech, cfg, data, c.chain).rotation @ data.oMf[c.chain.tip_frame].rotation.T
                if c.chain.pair_dofs == 1:  # a revolute about z: keep only the in-plane turn
                    a = np.arctan2(R[1, 0], R[0, 0])
                    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
                pairs[c.chain.name] = R
    return ElasticState(layout, cfg, eta, {c.chain.name: np.zeros(6) for c in layout.chains}, pairs)


# ----------------------------------------------------------------------------- kinematics


@dataclass(frozen=True, eq=False)
class Kinematics:
    """The deformed mechanism at a state, all at the world origin, thesis order, every chain's
    coordinates stacked (:class:`KinematicPlan`): what the equilibrium equations need."""

    layout: ElasticLayout
    twists: np.ndarray  # 6 x coordinates: t_k, the twist of each coordinate
    closures: np.ndarray  # chains x 6: the twist taking each chain's end body frame to its tip (zero when closed)
    weights: list  # with gravity, per massive link of the plan: (weight wrench w at the origin, force f, COM c)
    element_adjoints: np.ndarray  # elements x 6 x 6: Ad of each one's downstream frame F_e exp(delta)

    def chain_twists(self, name: str) -> np.ndarray:
        """The twists of one chain's coordinates (6 x n)."""
        plan = self.layout.plan
        return self.twists[:, plan.chain_columns[plan.chain_index[name]]]


def _adjoints(H: np.ndarray) -> np.ndarray:
    """The adjoint (to the world origin, thesis order) of each placement (N x 4 x 4)."""
    return adjoint_to(H[:, :3, :3], H[:, :3, 3], ORIGIN)


def rigid_kinematics(model: pin.Model, data: pin.Data, q: np.ndarray) -> None:
    """The rigid placements of every joint and frame at q and the joints' twists (world origin), into
    ``data``."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)


def deformed_kinematics(state: ElasticState, data: pin.Data, gravity: np.ndarray | None = None) -> Kinematics:
    """The deformed mechanism at the state (:class:`Kinematics`).

    ``data`` holds the rigid kinematics at ``state.cfg.q`` (:func:`rigid_kinematics`). An element
    moves what is downstream of it by D_e = F_e exp(delta_e) F_e^-1 (F_e its frame at the rigid
    placement), so a frame downstream of the elements e1, e2, ... is D_e1 D_e2 ... times its rigid
    placement, and a joint's twist is the adjoint of that product applied to its rigid twist; an
    element's twists are Ad(D F_e exp(delta_e)) J_r(delta_e) U (Eq. 3.12's directions), D the
    product upstream of it. An element on the chain's end body is
    taken on the chain's last link at the same place relative to the loop frame (the same
    deformation: D_e does not depend on the side its frame is fixed to). All chains are computed
    at once (:class:`KinematicPlan`).
    """
    layout = state.layout
    mech = layout.mech
    plan = layout.plan
    goals = [_goal(mech, state.cfg, data, cl.chain) for cl in layout.chains]
    tips = [data.oMf[cl.chain.tip_frame] for cl in layout.chains]
    T = np.empty((6, layout.size))
    rigid = from_pinocchio(data.J[:, plan.joint_v]).T  # each joint's twist (world origin), rigid chain
    ne = len(plan.local)
    D = plan.identities.copy()  # D[e]: the product up to element e; D[ne] = I
    Ad_down = np.zeros((0, 6, 6))
    if ne:
        deltas = state.deformations
        undeformed = not deltas.any()  # the rigid assembly, where a solve starts: exp(0) = J_r(0) = I
        carrier = np.array([(data.oMf[i] if frame else data.oMi[i]).homogeneous for frame, i in plan.carriers])
        F = carrier @ plan.local
        for e in plan.on_end_body:
            c = plan.element_chain[e]  # on the last link, where the rigid chain's tip meets the loop frame
            F[e] = (tips[c] * goals[c].inverse()).homogeneous @ F[e]
        k, e, a = plan.element_coordinates
        if undeformed:
            Ad_down = _adjoints(F)
            T[:, k] = (Ad_down @ plan.U)[e, :, a].T
            T[:, plan.joint_columns] = rigid.T
        else:
            E = exps(deltas)
            G = F @ E @ se3_inverses(F)  # F exp(delta) F^-1
            for level in plan.levels:  # the first element of every chain, then the second, ...
                D[level] = D[plan.previous[level]] @ G[level]
            Ad_down = _adjoints(D[:ne] @ F)  # D_e F_e = (the product upstream of e) F_e exp(delta_e)
            T[:, k] = (Ad_down @ right_jacobians(deltas) @ plan.U)[e, :, a].T
            T[:, plan.joint_columns] = (_adjoints(D)[plan.joint_after] @ rigid[:, :, None])[:, :, 0].T
    else:
        T[:, plan.joint_columns] = rigid.T
    weights = []
    if gravity is not None:
        for jj, c, item, mass, lever in plan.weights:
            com = (D[plan.joint_after[jj]] @ np.append(data.oMi[int(plan.joint_ids[jj])].act(lever), 1.0))[:3]
            f = mass * gravity
            weights.append((np.concatenate((np.cross(com, f), f)), f, com))
    # each chain's deformed tip, relative to the frame it closes on: the closure log(goal^-1 tip), at the origin
    tip_h = D[plan.last_element] @ np.array([t.homogeneous for t in tips])
    for c, o, axis in plan.pairs:  # a rotation about a world axis through the tip point
        T[:3, o], T[3:, o] = np.eye(3)[axis], np.cross(tip_h[c, :3, 3], np.eye(3)[axis])
    for name, R in state.pairs.items():
        c = plan.chain_index[name]
        tip_h[c, :3, :3] = R @ tip_h[c, :3, :3]
    closures = np.array([g.act(pin.log6(g.actInv(pin.SE3(h)))).vector for g, h in zip(goals, tip_h)])
    closures = from_pinocchio(closures.T).T  # chain by chain: Pinocchio's SE3 ops beat stacked ones for a few chains
    return Kinematics(layout, T, closures, weights, Ad_down)


def _goal(mech: Mechanism, cfg: Configuration, data: pin.Data, chain: Chain) -> pin.SE3:
    """The frame the chain's tip closes on: its loop frame, or a serial arm's end-effector target."""
    if chain.end_frame is not None:
        return data.oMf[chain.end_frame]
    return cfg.ee[next(n for n, e in mech.end_effectors.items() if e.link == chain.end)]


# ----------------------------------------------------------------------------- bodies


@dataclass(frozen=True)
class BodyRef:
    """A body of the mechanism graph as the equations see it."""

    name: str  # link name
    joint_id: int  # its floating joint (0: the base, -1: a serial arm's end-effector target)
    ee: str | None  # the end-effector it carries


def graph_bodies(mech: Mechanism) -> dict:
    """Every body chains start or end on: the base, floating bodies, a serial arm's end-effector."""
    out = {b.name: BodyRef(b.name, b.joint_id, b.end_effector) for b in mech.bodies.values()}
    for name, e in mech.end_effectors.items():
        if e.link not in out:
            out[e.link] = BodyRef(e.link, -1, name)
    return out


def body_placement(mech: Mechanism, cfg: Configuration, data: pin.Data, body: BodyRef) -> pin.SE3:
    if body.joint_id > 0:
        return data.oMi[body.joint_id]
    if body.joint_id == 0:
        return pin.SE3.Identity()
    return cfg.ee[body.ee]


def body_weight(mech: Mechanism, data: pin.Data, body: BodyRef, gravity) -> tuple | None:
    """(weight wrench at the origin, force, COM) of a floating body, or None."""
    if gravity is None or body.joint_id <= 0:
        return None
    inertia = mech.model.inertias[body.joint_id]
    if inertia.mass <= 0:
        return None
    c = data.oMi[body.joint_id].act(inertia.lever)
    f = inertia.mass * gravity
    return np.concatenate((np.cross(c, f), f)), f, c


def weight_rate(f: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Gamma: the change of a weight's wrench at the origin, [c x f; f], as its body moves by a twist
    V = [w; v] (world origin): d(c x f) = (v + w x c) x f = [f]x[c]x w - [f]x v."""
    G = np.zeros((6, 6))
    F = skew(f)
    G[:3, :3] = F @ skew(c)
    G[:3, 3:] = -F
    return G
