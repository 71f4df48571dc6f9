"""The elastic model of a mechanism: a kinematic tree with closures, for batches of N poses.

The mechanism is Pinocchio's kinematic tree plus closures between pairs of frames (docs/loading-term.md).
Its coordinates y are

- ``joint``: every 1-DoF joint of the tree (revolute, prismatic), with the spring energy
  1/2 k (q - q0)^2 (Eq. 2.27; none for a zero-stiffness joint);
- ``body``: the six of every floating joint (a body of the mechanism graph), as a twist at the
  world origin, world axes: the body moves by exp(V), so these coordinates' twists are the unit
  twists, turned only by what is above the body;
- ``target``: the six of the target an end-effector that is a tree link (a serial arm's tool) is
  welded to, the same way;
- ``element``: the r compliant directions of every structural element (Eqs. 3.10-3.13): the part
  of the tree below the element's frame F is displaced by F exp(U eta) F^-1, eta in the
  exponential chart, energy 1/2 eta^T K_eta eta with K_eta = (U^T C U)^-1.

They hang on a tree of *nodes* (:class:`Node`): a Pinocchio joint, an element, a target. A
coordinate moves everything on the nodes at and below its own, and the twist t_k of coordinate k
turns with every coordinate l above it: d t_k / d y_l = [t_l, t_k] (the product of exponentials;
within an element, the change of its right Jacobian J_r). Frames sit on nodes: the closures'
frames, the end-effectors', each massive body's centre of mass (a link's mass sits above the
elements on it).

A closure makes two frames meet (a weld, a point) or two joint values (a coupling), and springs on
fixed tendons add energies over joint coordinates: :mod:`.closures`.

A structural element sits in a chain (:func:`pm2e_pin.model.elements.chain_items` orders them):
before the joint that follows it, or at the chain's end, before the frame the chain closes with;
an element whose frame is on the chain's end body is taken at the same place relative to the
closure on the chain's side (the same deformation in the loop).

This module gives the model's coordinates (:class:`ElasticModel`, cached per mechanism and
options) and its states (:class:`ElasticState`); :mod:`.deformed` their deformed kinematics;
:mod:`.equilibrium` writes the equilibrium equations, solves them and takes their tangent.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..labelled import analysis_rows
from ..model.elements import StructuralElement, chain_items
from ..model.mechanism import Mechanism
from ..model.topology import Chain
from .closures import Closure, joint_couplings, leg_closures, tendon_springs, tree_closures
from .options import DEFAULT_OPTIONS, AnalysisOptions
from .structural import element_carrier, element_placement

#: the compliance of an element below this fraction of its largest is a rigid direction
RIGID_DIRECTION = 1e-12
ORIGIN = np.zeros(3)


@dataclass(frozen=True)
class Node:
    """A node of the model's tree: what it is and the node above it (-1: the base)."""

    kind: str  # "joint", "element", "target"
    parent: int
    ref: object  # joint id | element index | end-effector name


@dataclass(frozen=True, eq=False)
class Element:
    """A structural element as coordinates of the elastic model."""

    element: StructuralElement
    U: np.ndarray  # 6 x r: the compliant directions (element frame, thesis order)
    stiffness: np.ndarray  # r x r: K_eta = (U^T C U)^-1
    chain: int  # the chain it sits in
    on_end_body: bool  # its frame is on the chain's end body
    first: int  # its first coordinate

    @property
    def size(self) -> int:
        return self.U.shape[1]


@dataclass(frozen=True, eq=False)
class ElasticModel:
    """The elastic model's coordinates for one mechanism and one set of options (cached with the
    mechanism, which it refers to weakly, so that the cache does not keep it alive)."""

    mechanism: weakref.ReferenceType
    structural: bool
    torsion: str | None
    rows: tuple  # the analysis rows (planar: rz x y)
    nodes: tuple  # Node
    node_of_joint: dict  # Pinocchio joint id -> node
    kind: tuple  # per coordinate: "joint", "body", "target", "element"
    node: np.ndarray  # per coordinate, its node
    joint_coordinate: dict  # 1-DoF joint name -> its coordinate
    joints: tuple  # (coordinate, joint id, idx_q, idx_v) of every 1-DoF joint
    bodies: dict  # floating joint id -> its first coordinate
    targets: dict  # end-effector name -> (its node, its first coordinate)
    elements: tuple  # Element
    closures: tuple  # Closure
    weights: tuple  # (node, joint id) of every massive Pinocchio body (its COM on the joint's node)
    ee_nodes: dict  # end-effector name -> node of its body (floating joint or target)
    tendons: tuple = ()  # Tendon

    @property
    def mech(self) -> Mechanism:
        mech = self.mechanism()
        if mech is None:
            raise ReferenceError("the mechanism of this elastic model no longer exists (keep the Mechanism "
                                 "while using its equilibria)")
        return mech

    @property
    def n(self) -> int:
        return len(self.kind)

    @property
    def m(self) -> int:
        return len(self.rows)

    @cached_property
    def ancestry(self) -> np.ndarray:
        """[a, b] True where node b is node a or above it (nodes x nodes)."""
        N = len(self.nodes)
        out = np.eye(N, dtype=bool)
        for a in range(N):
            b = self.nodes[a].parent
            while b >= 0:
                out[a, b] = True
                b = self.nodes[b].parent
        return out

    @cached_property
    def moves(self) -> np.ndarray:
        """[node, k] 1 where coordinate k moves what sits on the node (nodes + 1 x coordinates; the
        last row, node -1, is the base, which nothing moves)."""
        return np.vstack((self.ancestry[:, self.node].astype(float), np.zeros((1, self.n))))

    @cached_property
    def upstream(self) -> np.ndarray:
        """[k, l] 1 where coordinate l turns coordinate k's twist: l's node strictly above k's, or the
        same element (n x n)."""
        A = self.ancestry[np.ix_(self.node, self.node)].copy()
        same = self.node[:, None] == self.node[None, :]
        element = np.array([k == "element" for k in self.kind])
        A[same & ~(element[:, None] & element[None, :])] = False
        return A.astype(float)

    @cached_property
    def roles(self) -> dict:
        """1-DoF joint name -> its role (None for a joint without one: on a branch that carries nothing)."""
        return {j.name: j.role for j in self.mech.joints}

    @cached_property
    def locked(self) -> tuple:
        """The joints of role ``locked``: held rigid (a locked motor, a brake)."""
        return tuple(name for name, role in self.roles.items() if role is not None and role.role == "locked")

    @cached_property
    def joint_stiffness(self) -> np.ndarray:
        """Per coordinate, its joint's own spring stiffness (Eq. 2.27; zero for other coordinates)."""
        k = np.zeros(self.n)
        for name, c in self.joint_coordinate.items():
            role = self.roles.get(name)
            if role is not None and role.elastic and role.stiffness is not None:  # None: held, carrying nothing
                k[c] = role.stiffness
        return k

    @cached_property
    def stiffness(self) -> np.ndarray:
        """H = -d tau / dy of the springs: joints (Eq. 2.27), elements (Eq. 3.12) and tendons, n x n."""
        H = np.diag(self.joint_stiffness)
        for e in self.elements:
            s = slice(e.first, e.first + e.size)
            H[s, s] = e.stiffness
        for t in self.tendons:  # 1/2 k (c . y - rest)^2: k c c^T
            H[np.ix_(t.coordinates, t.coordinates)] += t.stiffness * np.outer(t.coefs, t.coefs)
        return H

    @cached_property
    def dangling(self) -> tuple:
        """The 1-DoF joints on branches that hold no closure frame and no end-effector (a gripper's
        fingers on an arm analysed at its hand): they carry no load to an end-effector and are held
        rigid where they are (their links' weights still act)."""
        carrying = {cl.a_node for cl in self.closures} | {cl.b_node for cl in self.closures}
        carrying |= set(self.ee_nodes.values())
        carrying.discard(-1)
        below = self.ancestry[sorted(carrying)].any(axis=0) if carrying else np.zeros(len(self.nodes), dtype=bool)
        return tuple(name for name, k in self.joint_coordinate.items() if not below[self.node[k]])

    @cached_property
    def joints_by_coordinate(self) -> dict:
        """Joint coordinate -> its index in q."""
        return {k: iq for k, _, iq, _ in self.joints}

    @cached_property
    def element_coordinates(self) -> np.ndarray:
        return np.array([e.first + a for e in self.elements for a in range(e.size)], dtype=int)

    @cached_property
    def stiffest(self) -> float:
        """The largest joint or element stiffness (N m/rad, N/m): a scale for residuals."""
        values = [r.stiffness for r in self.roles.values() if r is not None and r.elastic and r.stiffness is not None]
        values += [t.stiffness * float(t.coefs @ t.coefs) for t in self.tendons]
        values += [float(np.abs(e.stiffness).max()) for e in self.elements]
        return max(values, default=0.0)

    @cached_property
    def element_plan(self) -> ElementPlan:
        return _element_plan(self)

    def first_coordinate(self, ee: str) -> int:
        """The first of the six coordinates of an end-effector's body (its floating joint or target)."""
        if ee in self.targets:
            return self.targets[ee][1]
        return self.bodies[self.mech.bodies[self.mech.end_effectors[ee].link].joint_id]

    @cached_property
    def cache(self) -> dict:
        """Per kind of problem, its layout (:mod:`.equilibrium` fills it)."""
        return {}


@dataclass(frozen=True, eq=False)
class ElementPlan:
    """Where the elements sit, for computing all of them for a batch at once."""

    carriers: tuple  # per element: (True, frame id) or (False, joint id)
    local: np.ndarray  # ne x 4 x 4: each element's frame on its carrier
    previous: np.ndarray  # the element above it (ne: none)
    levels: tuple  # the elements with no element above, one above, ...
    deformation_of_node: np.ndarray  # per node (the base last), the element whose product D moves it (ne: none)
    U: np.ndarray  # ne x 6 x 6, padded with zero columns
    coordinates: tuple  # (coordinate, element, column of U) of every element coordinate


_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def elastic_model(mech: Mechanism, options: AnalysisOptions = DEFAULT_OPTIONS) -> ElasticModel:
    """The coordinates of the elastic model with ``options``' structural compliance and torsion rule
    (:class:`~pm2e_pin.statics.options.AnalysisOptions`; cached per mechanism and those two)."""
    cache = _MODELS.setdefault(mech, {})
    key = (options.structural, options.torsion)
    if key not in cache:
        cache[key] = _build(mech, options)
    return cache[key]


def _chain_elements(mech: Mechanism, structural: bool) -> tuple[dict, dict]:
    """The elements of each chain: keyed by the joint id they sit before, and those at its end."""
    before, at_end = {}, {}
    for c, chain in enumerate(mech.chains):
        pending = []
        for kind, it in chain_items(mech.model, chain, mech.elements_of(chain) if structural else ()):
            if kind == "joint":
                before[chain.joints[it].joint_id] = [(c, el) for el in pending]
                pending = []
            else:
                pending.append(it)
        at_end[c] = pending
    return before, at_end


def _build(mech: Mechanism, options: AnalysisOptions) -> ElasticModel:
    model, structural, torsion = mech.model, options.structural, options.torsion
    rows = tuple(analysis_rows(mech.planar))
    nodes: list[Node] = []
    node_of_joint: dict[int, int] = {}
    before, at_end = _chain_elements(mech, structural)
    placed = []  # (element, chain) in node order

    def add(kind, parent, ref) -> int:
        nodes.append(Node(kind, parent, ref))
        return len(nodes) - 1

    for jid in range(1, model.njoints):  # Pinocchio's order: a parent before its children
        parent = node_of_joint.get(model.parents[jid], -1)
        for c, el in before.get(jid, ()):
            parent = add("element", parent, len(placed))
            placed.append((el, c))
        node_of_joint[jid] = add("joint", parent, jid)
    ee_nodes, target_nodes = {}, {}
    for name, ee in mech.end_effectors.items():
        body = mech.bodies.get(ee.link)
        ee_nodes[name] = node_of_joint.get(body.joint_id, -1) if body is not None else add("target", -1, name)
        if body is None:
            target_nodes[name] = ee_nodes[name]
    if mech.has_legs:
        closures = leg_closures(mech, node_of_joint, target_nodes, at_end, add, placed, rows)
    else:
        closures = tree_closures(mech, node_of_joint, target_nodes, rows)
    kind, node_of, joint_coordinate, joints, bodies, targets, elements = [], [], {}, [], {}, {}, []
    floating = {b.joint_id for b in mech.bodies.values() if not b.is_base}
    for i, nd in enumerate(nodes):  # the coordinates, node by node
        k = len(kind)
        if nd.kind == "joint" and nd.ref in floating:
            bodies[nd.ref] = k
            kind += ["body"] * 6
            node_of += [i] * 6
        elif nd.kind == "joint":
            joint_coordinate[model.names[nd.ref]] = k
            joints.append((k, nd.ref, model.idx_qs[nd.ref], model.idx_vs[nd.ref]))
            kind.append("joint")
            node_of.append(i)
        elif nd.kind == "target":
            targets[nd.ref] = (i, k)
            kind += ["target"] * 6
            node_of += [i] * 6
        else:
            el, c = placed[nd.ref]
            U, K = _element_coordinates(mech, el, torsion, rows)
            elements.append(Element(el, U, K, c, _on_end_body(mech, mech.chains[c], el), k))
            kind += ["element"] * U.shape[1]
            node_of += [i] * U.shape[1]
    weights = tuple((node_of_joint[jid], jid) for jid in range(1, model.njoints) if model.inertias[jid].mass > 0)
    closures += joint_couplings(mech, joint_coordinate, node_of)
    return ElasticModel(weakref.ref(mech), structural, torsion, rows, tuple(nodes), node_of_joint, tuple(kind),
                        np.array(node_of, dtype=int), joint_coordinate, tuple(joints), bodies, targets,
                        tuple(elements), tuple(closures), weights, ee_nodes, tendon_springs(mech, joint_coordinate))


def coupling_terms(em: ElasticModel, cl: Closure, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A coupling's residual g = q_a - poly(q_b - b_ref) - a_ref, its first derivative along
    coordinate b (-poly') and its second (-poly''), for the batch of joint values ``q`` (N x nq)."""
    c = cl.coupling
    iq = em.joints_by_coordinate
    qb = q[:, iq[cl.b]] if cl.b is not None else np.zeros(len(q))
    return q[:, iq[cl.a]] - c.value(qb), -c.value(qb, 1), -c.value(qb, 2)


def _element_coordinates(mech: Mechanism, el: StructuralElement, torsion, rows) -> tuple[np.ndarray, np.ndarray]:
    """U (the compliant directions) and K_eta of an element (Eq. 3.12); a planar analysis keeps the
    in-plane deformations only."""
    C = el.compliance(torsion)
    if mech.planar:
        data = pin.Data(mech.model)
        pin.framesForwardKinematics(mech.model, data, pin.neutral(mech.model))
        R = element_placement(mech.model, data, el).rotation
        basis = np.kron(np.eye(2), R.T) @ np.eye(6)[:, list(rows)]  # world rz, x, y in the element's axes
    else:
        basis = np.eye(6)
    w, V = np.linalg.eigh(basis.T @ C @ basis)
    keep = w > RIGID_DIRECTION * w.max()
    return basis @ V[:, keep], np.diag(1.0 / w[keep])


def _on_end_body(mech: Mechanism, chain: Chain, el: StructuralElement) -> bool:
    """Is the element's frame carried by the chain's end body (not by a chain link or its start body)?"""
    model = mech.model
    carrier = model.parents[el.joint_id] if el.joint_id is not None else model.frames[el.frame_id].parentJoint
    chain_joints = {j.joint_id for j in chain.joints} | {model.parents[chain.joints[0].joint_id]}
    return carrier not in chain_joints


def _element_plan(em: ElasticModel) -> ElementPlan:
    ne = len(em.elements)
    deformation = np.full(len(em.nodes) + 1, ne, dtype=int)  # the nearest element at or above each node
    for i, nd in enumerate(em.nodes):  # a parent comes before its children
        deformation[i] = nd.ref if nd.kind == "element" else deformation[nd.parent]
    element_nodes = sorted((nd.ref, i) for i, nd in enumerate(em.nodes) if nd.kind == "element")
    previous = np.array([deformation[em.nodes[i].parent] for _, i in element_nodes], dtype=int).reshape(-1)
    depth = np.zeros(ne, dtype=int)
    for e in range(ne):
        depth[e] = 0 if previous[e] == ne else depth[previous[e]] + 1
    levels = tuple(np.flatnonzero(depth == d) for d in range(int(depth.max(initial=-1)) + 1))
    U = np.array([np.pad(e.U, ((0, 0), (0, 6 - e.size))) for e in em.elements]).reshape(-1, 6, 6)
    table = np.array([(e.first + a, i, a) for i, e in enumerate(em.elements) for a in range(e.size)],
                     dtype=int).reshape(-1, 3)
    return ElementPlan(tuple(element_carrier(em.mech.model, e.element) for e in em.elements),
                       np.array([e.element.placement.homogeneous for e in em.elements]).reshape(-1, 4, 4),
                       previous, levels, deformation, U, tuple(table[:, i] for i in range(3)))


# ----------------------------------------------------------------------------- states


@dataclass(frozen=True, eq=False)
class ElasticState:
    """States of the elastic model for a batch of N poses: the tree's joint values, every element's
    deformation (element after element), every closure's wrench (world origin, thesis order: a
    weld's in its rows, a point's force in its rows), every end-effector target's placement. Not
    changed once made."""

    q: np.ndarray  # N x nq
    eta: np.ndarray  # N x (element coordinates)
    lam: np.ndarray  # N x closures x 6
    targets: np.ndarray  # N x targets x 4 x 4 (the model's order of targets)

    @property
    def size(self) -> int:
        return len(self.q)

    def take(self, idx) -> ElasticState:
        return ElasticState(self.q[idx], self.eta[idx], self.lam[idx], self.targets[idx])


def rigid_states(em: ElasticModel, cfgs: list) -> ElasticState:
    """The undeformed states at assembled configurations, no closure wrench yet."""
    N, nc = len(cfgs), len(em.closures)
    targets = np.array([[cfg.ee[name].homogeneous for name in em.targets] for cfg in cfgs]).reshape(N, -1, 4, 4)
    ne = sum(e.size for e in em.elements)
    return ElasticState(np.array([cfg.q for cfg in cfgs]), np.zeros((N, ne)), np.zeros((N, nc, 6)), targets)


def rest_values(mech: Mechanism, cfg) -> dict:
    """Each elastic joint's rest value; a joint without one holds the value it has at ``cfg``. Each
    tendon spring's (key ``("tendon", NAME)``): its rest length, or its length at ``cfg``."""
    out = {}
    for j in mech.joints:
        if j.role is not None and j.role.elastic:
            out[j.name] = j.role.rest if j.role.rest is not None else float(cfg.q[j.idx_q])
    for t in mech.tendons:
        out[("tendon", t.name)] = t.rest if t.rest is not None else t.length(
            {j.name: float(cfg.q[j.idx_q]) for j in mech.joints})
    return out


def rest_array(em: ElasticModel, rests: list) -> np.ndarray:
    """The rest values (one dict per pose) at the joints' coordinates, then the tendons' rest lengths:
    N x (n + tendons) (zero elsewhere)."""
    out = np.zeros((len(rests), em.n + len(em.tendons)))
    tendon = {t.name: em.n + i for i, t in enumerate(em.tendons)}
    for n, rest in enumerate(rests):
        for name, value in rest.items():
            if name in em.joint_coordinate:
                out[n, em.joint_coordinate[name]] = value
            elif isinstance(name, tuple) and name[1] in tendon:
                out[n, tendon[name[1]]] = value
    return out


def chain_coordinates(em: ElasticModel, chain: int) -> int:
    """How many coordinates chain ``chain`` has: its joints and its elements'."""
    return len(em.mech.chains[chain].joints) + sum(e.size for e in em.elements if e.chain == chain)


# ----------------------------------------------------------------------------- kinematics
