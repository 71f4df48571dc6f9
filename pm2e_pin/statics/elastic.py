"""The elastic model of a mechanism: a kinematic tree with closures, for stacks of N poses.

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

A closure makes two frames meet: a *weld* all their axes (the analysis rows: ``rz x y`` in a
planar model), transmitting a wrench; a *point* (a ball, or a planar model's point) only their
origins, transmitting a force through the point.

A structural element sits in a chain (:func:`pm2e_pin.model.elements.chain_items` orders them):
before the joint that follows it, or at the chain's end, before the frame the chain closes with;
an element whose frame is on the chain's end body is taken at the same place relative to the
closure on the chain's side (the same deformation in the loop).

This module gives the model's coordinates (:class:`ElasticModel`, cached per mechanism and
options), its states and their deformed kinematics (:func:`deformed_kinematics`);
:mod:`.equilibrium` writes the equilibrium equations, solves them and takes their tangent.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..kinematics.screws import from_pinocchio
from ..kinematics.stacked import adjoint_to, exps, right_jacobians, se3_inverses
from ..labelled import analysis_rows
from ..model.elements import StructuralElement, chain_items
from ..model.mechanism import Mechanism
from ..model.topology import Chain
from .structural import element_carrier, element_placement

#: the compliance of an element below this fraction of its largest is a rigid direction
RIGID_DIRECTION = 1e-12
ORIGIN = np.zeros(3)
#: the rows of the 6-vector (thesis order rx ry rz x y z) a point closure constrains
POINT_ROWS = {False: (3, 4, 5), True: (3, 4)}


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


@dataclass(frozen=True)
class Closure:
    """A closure: frame ``a`` (on node ``a_node``) meets frame ``b`` (on ``b_node``); ``b`` is a
    Pinocchio frame id, or None for an end-effector's target (``target``). A *coupling* (kind
    ``coupling``, one row) makes joint values meet instead: ``a`` and ``b`` are then the coordinates
    of the coupled joint and of the joint it follows (None: held at a value), ``coupling`` the
    file's :class:`~pm2e_pin.model.file_format.Coupling` (q_a = poly(q_b))."""

    name: str
    a: int
    a_node: int
    b: int | None
    b_node: int
    chain: int  # the chain it closes (-1: none)
    kind: str  # "weld" or "point"
    rows: tuple  # the rows of the 6-vector it constrains (and its wrench has)
    target: str | None = None
    coupling: object = None  # a coupling's Coupling


@dataclass(frozen=True)
class Tendon:
    """A spring on a fixed tendon, 1/2 k (c . y - rest)^2 over joint coordinates (MuJoCo's fixed
    tendon: a servo's kp on the tendon, or the tendon's own stiffness)."""

    name: str
    coordinates: np.ndarray  # the joint coordinates it spans
    coefs: np.ndarray  # c, their coefficients
    stiffness: float  # k
    rest: float | None  # None: its length at the analysed pose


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
    """Where the elements sit, for computing all of them for a stack at once."""

    carriers: tuple  # per element: (True, frame id) or (False, joint id)
    local: np.ndarray  # ne x 4 x 4: each element's frame on its carrier
    previous: np.ndarray  # the element above it (ne: none)
    levels: tuple  # the elements with no element above, one above, ...
    deformation_of_node: np.ndarray  # per node (the base last), the element whose product D moves it (ne: none)
    U: np.ndarray  # ne x 6 x 6, padded with zero columns
    coordinates: tuple  # (coordinate, element, column of U) of every element coordinate


_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def elastic_model(mech: Mechanism, structural: bool = True, torsion: str | None = None) -> ElasticModel:
    """The coordinates of the elastic model (cached per mechanism and options)."""
    cache = _MODELS.setdefault(mech, {})
    key = (structural, torsion)
    if key not in cache:
        cache[key] = _build(mech, structural, torsion)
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


def _build(mech: Mechanism, structural: bool, torsion) -> ElasticModel:
    model = mech.model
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
        closures = _leg_closures(mech, node_of_joint, target_nodes, at_end, add, placed, rows)
    else:
        closures = _tree_closures(mech, node_of_joint, target_nodes, rows)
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
    closures += _couplings(mech, joint_coordinate, node_of)
    return ElasticModel(weakref.ref(mech), structural, torsion, rows, tuple(nodes), node_of_joint, tuple(kind),
                        np.array(node_of, dtype=int), joint_coordinate, tuple(joints), bodies, targets,
                        tuple(elements), tuple(closures), weights, ee_nodes, _tendons(mech, joint_coordinate))


def _couplings(mech: Mechanism, joint_coordinate: dict, node_of: list) -> list[Closure]:
    """The joint couplings of the file (MuJoCo's joint equality): one row each, on joint coordinates."""
    out = []
    for c in mech.couplings:
        a = joint_coordinate[c.joint]
        b = joint_coordinate[c.to] if c.to is not None else None
        out.append(Closure(c.name, a, node_of[a], b, node_of[b] if b is not None else -1, -1, "coupling", (0,),
                           coupling=c))
    return out


def _tendons(mech: Mechanism, joint_coordinate: dict) -> tuple:
    return tuple(Tendon(t.name, np.array([joint_coordinate[j] for j, _ in t.terms], dtype=int),
                        np.array([c for _, c in t.terms], dtype=float), t.stiffness, t.rest) for t in mech.tendons)


def coupling_terms(em: ElasticModel, cl: Closure, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A coupling's residual g = q_a - poly(q_b - b_ref) - a_ref, its first derivative along
    coordinate b (-poly') and its second (-poly''), for the stack of joint values ``q`` (N x nq)."""
    c = cl.coupling
    iq = em.joints_by_coordinate
    qa = q[:, iq[cl.a]]
    d = q[:, iq[cl.b]] - c.to_ref if cl.b is not None else np.zeros(len(q))
    coef = np.asarray(c.polycoef, dtype=float)
    value = np.polynomial.polynomial.polyval(d, coef)
    first = np.polynomial.polynomial.polyval(d, np.polynomial.polynomial.polyder(coef)) if len(coef) > 1 else 0 * d
    second = np.polynomial.polynomial.polyval(d, np.polynomial.polynomial.polyder(coef, 2)) if len(coef) > 2 else 0 * d
    return qa - value - c.joint_ref, -first, -second


def _leg_closures(mech: Mechanism, node_of_joint: dict, target_nodes: dict, at_end: dict, add, placed: list,
                  rows: tuple) -> list[Closure]:
    """The closures of a mechanism of legs: each chain's tip meets the frame it closes on (its
    elements at its end between them), a serial arm's tip its target."""
    model = mech.model
    out = []
    for c, chain in enumerate(mech.chains):
        a_node = node_of_joint[chain.tip_joint]
        for el in at_end[c]:
            a_node = add("element", a_node, len(placed))
            placed.append((el, c))
        if chain.end_frame is not None:
            b, target = chain.end_frame, None
            b_node = node_of_joint.get(model.frames[chain.end_frame].parentJoint, -1)
        else:
            target = next(n for n, e in mech.end_effectors.items() if e.link == chain.end)
            b, b_node = None, target_nodes[target]
        point = chain.pair_dofs > 0
        out.append(Closure(chain.loop.name if chain.loop is not None else chain.name, chain.tip_frame, a_node,
                           b, b_node, c, "point" if point else "weld", POINT_ROWS[mech.planar] if point else rows,
                           target))
    return out


def _tree_closures(mech: Mechanism, node_of_joint: dict, target_nodes: dict, rows: tuple) -> list[Closure]:
    """The closures of any mechanism: every loop's two frames, and each end-effector that is a link of
    the tree (not a body) welded to its target."""
    model = mech.model

    def node(frame):
        return node_of_joint.get(model.frames[frame].parentJoint, -1)

    out = []
    for cl in mech.closures:
        point = cl.kind in ("ball", "point")
        out.append(Closure(cl.name, cl.frame_a, node(cl.frame_a), cl.frame_b, node(cl.frame_b), -1,
                           "point" if point else "weld", POINT_ROWS[mech.planar] if point else rows))
    for name, ee in mech.end_effectors.items():
        if name in target_nodes:
            frame = model.getFrameId(ee.link, pin.BODY)
            kind, held = target_closure(mech, name, rows)
            out.append(Closure(f"{name} (held)", frame, node(frame), None, target_nodes[name], -1, kind, held, name))
    return out


def target_closure(mech: Mechanism, ee: str, rows: tuple) -> tuple[str, tuple]:
    """How an end-effector that is a link of the tree is held on its target: a weld in every direction,
    or, where it declares translations only, a point closure of those (its rotations are the links')."""
    if ee not in mech.directions:
        return "weld", rows
    axes = mech.directions[ee]
    names = ("rx", "ry", "rz", "x", "y", "z")
    if any(a.startswith("r") for a in axes):
        raise ModelError(mech.files, mech.end_effectors[ee].where, "an end-effector that is a link of the tree can "
                         "declare translations only (its rotations follow the links), or no directions")
    return "point", tuple(names.index(a) for a in axes)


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
    """States of the elastic model for a stack of N poses: the tree's joint values, every element's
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


@dataclass(frozen=True, eq=False)
class Kinematics:
    """The deformed mechanism for a stack of states, at the world origin, thesis order."""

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
    """The deformed mechanism for the stack of states (:class:`Kinematics`), from Pinocchio's rigid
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
    """Each end-effector's placement in each state of the stack (N x ees x 4 x 4, the model's order)."""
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
