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

This module gives the model's coordinates (:class:`ElasticLayout`), a state
(:class:`ElasticState`: joint values, element deformations, chain wrenches) with its deformed
kinematics (:func:`chain_kinematics`) and its equilibrium residuals (:func:`residuals`);
:mod:`.equilibrium` solves it and :mod:`.tangent` differentiates it.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..kinematics.assembly import Configuration
from ..kinematics.screws import adjoint, exp_twist, from_pinocchio, log_twist, right_jacobian, skew
from ..labelled import analysis_rows
from ..model.elements import StructuralElement, chain_items
from ..model.mechanism import Mechanism
from ..model.topology import Chain
from .structural import element_placement

#: the compliance of an element below this fraction of its largest is a rigid direction
RIGID_DIRECTION = 1e-12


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
    joint_axes: tuple  # each real joint's motion in its own frame (Pinocchio order, 6)

    @property
    def elements(self) -> list[tuple[int, ElementCoordinates]]:
        return [(i, it) for i, (kind, it) in enumerate(self.items) if kind == "element"]


@dataclass(frozen=True, eq=False)
class ElasticLayout:
    """The elastic model's coordinates for one mechanism, one set of options."""

    mech: Mechanism
    chains: tuple  # ChainLayout, in the mechanism's chain order
    structural: bool
    torsion: str | None
    rows: tuple  # the analysis rows (planar: rz x y)

    @property
    def size(self) -> int:
        return sum(c.n for c in self.chains)

    @property
    def stiffest(self) -> float:
        """The largest joint stiffness or element stiffness (N m/rad, N/m): a scale for residuals."""
        values = [j.role.stiffness for c in self.chains for j in c.chain.joints if j.role.elastic]
        values += [float(np.abs(ec.stiffness).max()) for c in self.chains for _, ec in c.elements]
        return max(values, default=0.0)

    def chain(self, name: str) -> ChainLayout:
        return next(c for c in self.chains if c.chain.name == name)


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
        axes = tuple(joint_axis_local(mech.model, j.joint_id)[:, 0] for j in chain.joints)
        layout = ChainLayout(chain, tuple(items), tuple(offsets), n, np.array(item_of, dtype=int),
                             tuple(joint_coordinate), axes)
        chains.append(layout)
    return ElasticLayout(mech, tuple(chains), structural, torsion, rows)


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
    element's deformation eta and every chain's wrench lambda on its end body (world origin)."""

    layout: ElasticLayout
    cfg: Configuration  # q: joints and bodies; ee: the end-effector placements
    eta: dict = field(default_factory=dict)  # element name -> eta (r)
    wrenches: dict = field(default_factory=dict)  # chain name -> lambda (6, thesis order, world origin)
    pairs: dict = field(default_factory=dict)  # chain name -> rotation (3x3, world) of its closure's pair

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


def joint_axis_local(model: pin.Model, joint_id: int) -> np.ndarray:
    """The joint's motion subspace in its own frame (Pinocchio order, 6 x nv)."""
    jm = model.joints[joint_id]
    jd = jm.createData()
    jm.calc(jd, pin.neutral(model)[jm.idx_q:jm.idx_q + jm.nq])
    return np.asarray(jd.S).reshape(6, -1)


# ----------------------------------------------------------------------------- kinematics


@dataclass(frozen=True, eq=False)
class ChainKinematics:
    """One chain at a state, all at the world origin, thesis order: what its equilibrium needs."""

    layout: ChainLayout
    twists: np.ndarray  # 6 x n: t_k, the twist of each coordinate
    closure: np.ndarray  # 6: the twist taking the chain's end body frame to the chain's tip (zero when closed)
    weights: list  # (item index, weight wrench w at the origin, force f, COM c) of the chain's links
    element_frames: dict  # element name -> world placement of its downstream frame F_e exp(delta)
    jr: dict  # element name -> J_r(delta_e)


def chain_kinematics(state: ElasticState, data: pin.Data, gravity: np.ndarray | None = None) -> dict:
    """Per chain (name -> :class:`ChainKinematics`): the deformed chain at the state.

    ``data`` holds the rigid kinematics at ``state.cfg.q`` (forward kinematics and frame
    placements). An element moves what is downstream of it by D_e = F_e exp(delta_e) F_e^-1 (F_e its
    frame at the rigid placement), so a frame downstream of the elements e1, e2, ... is
    D_e1 D_e2 ... times its rigid placement, and a joint's twist is the adjoint of that product
    applied to its rigid twist. An element on the chain's end body is taken on the chain's last
    link at the same place relative to the loop frame (the same deformation: D_e does not depend on
    the side its frame is fixed to).
    """
    mech = state.layout.mech
    model = mech.model
    out = {}
    for cl in state.layout.chains:
        chain = cl.chain
        goal = _goal(mech, state.cfg, data, chain)
        D = pin.SE3.Identity()
        twists = np.zeros((6, cl.n))
        weights, frames, jrs = [], {}, {}
        for i, (kind, it) in enumerate(cl.items):
            o = cl.offsets[i]
            if kind == "pair":  # a rotation about a world axis through the tip point
                axis = np.eye(3)[:, it]
                twists[:, o] = np.concatenate((axis, np.cross((D * data.oMf[chain.tip_frame]).translation, axis)))
            elif kind == "joint":
                j = chain.joints[it]
                rigid = from_pinocchio(data.oMi[j.joint_id].act(pin.Motion(cl.joint_axes[it])).vector)
                twists[:, o] = adjoint(D) @ rigid
                inertia = model.inertias[j.joint_id]
                if gravity is not None and inertia.mass > 0:
                    c = D.act(data.oMi[j.joint_id].act(inertia.lever))
                    f = inertia.mass * gravity
                    weights.append((i, np.concatenate((np.cross(c, f), f)), f, c))
            else:
                ec = it
                name = ec.element.name
                delta = ec.U @ state.eta[name]
                F = element_placement(model, data, ec.element)
                if ec.on_end_body:  # on the last link, where the rigid chain's tip meets the loop frame
                    F = data.oMf[chain.tip_frame] * (goal.inverse() * F)
                E = exp_twist(delta)
                jr = right_jacobian(delta)
                F_down = D * F * E
                twists[:, o:o + ec.size] = adjoint(F_down) @ jr @ ec.U
                D = D * F * E * F.inverse()
                frames[name], jrs[name] = F_down, jr
        tip = D * data.oMf[chain.tip_frame]
        if chain.name in state.pairs:
            tip = pin.SE3(state.pairs[chain.name] @ tip.rotation, tip.translation)
        closure = adjoint(goal) @ log_twist(goal.inverse() * tip)
        out[chain.name] = ChainKinematics(cl, twists, closure, weights, frames, jrs)
    return out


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
