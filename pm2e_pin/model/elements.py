"""Structural elements of links and flexures (Eqs. 3.10, 3.12, 3.13) and where they sit.

Each element's 6x6 compliance (thesis order: wrench ``[m; f]`` -> twist ``[dphi; dp]``, SI)
is written in a frame on its body; :func:`place_elements` attaches every element of the model
file to the chain that carries it, and :func:`chain_items` orders a chain's joints and
elements from its start body. :mod:`pm2e_pin.statics.structural` maps them to a point at a
configuration (Eqs. 2.36-2.39).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .extension import TORSION_RULES, Beam, CrossFlexure, Extension

# ----------------------------------------------------------------------------- element models


def torsion_constant(b: float, h: float, rule: str) -> float:
    """Torsion constant of a b x h rectangle (m^4).

    ``polar``: the polar moment I_x = bh(b^2 + h^2)/12, as Eq. 3.12 prints it.
    ``saint-venant``: the Saint-Venant torsion constant of a solid rectangle,
    J = (a^3 c / 3) [1 - (192 a / (pi^5 c)) sum_{n odd} tanh(n pi c / (2a)) / n^5], a <= c,
    which is what resists twisting (8.35x smaller for the 3 x 16 mm links of Mechanism II).
    """
    if rule == "polar":
        return b * h * (b * b + h * h) / 12.0
    if rule != "saint-venant":
        raise ValueError(f"torsion rule '{rule}' is not one of {TORSION_RULES}")
    a, c = min(b, h), max(b, h)
    series = sum(math.tanh(n * math.pi * c / (2 * a)) / n ** 5 for n in range(1, 200, 2))
    return a ** 3 * c / 3.0 * (1.0 - 192.0 * a / (math.pi ** 5 * c) * series)


def beam_compliance(beam: Beam, torsion: str | None = None) -> np.ndarray:
    """Eq. 3.12: tip compliance of a rectangular cantilever in its tip frame (x along the beam)."""
    L, E, G = beam.length, beam.E, beam.G
    A = beam.b * beam.h
    Iy = beam.b * beam.h ** 3 / 12.0  # h along z
    Iz = beam.b ** 3 * beam.h / 12.0  # b along y
    J = torsion_constant(beam.b, beam.h, torsion or beam.torsion)
    C = np.diag([L / (G * J), L / (E * Iy), L / (E * Iz), L / (A * E), L ** 3 / (3 * E * Iz), L ** 3 / (3 * E * Iy)])
    C[1, 5] = C[5, 1] = -L ** 2 / (2 * E * Iy)
    C[2, 4] = C[4, 2] = L ** 2 / (2 * E * Iz)
    return C


def flexure_stiffness(fl: CrossFlexure) -> float:
    """Eq. 3.10 (Trease et al.): kinematic stiffness of a cross-axis flexure, N m/rad."""
    return (fl.w / fl.t - 0.373) * 4.0 * fl.G * fl.t ** 4 / (3.0 * fl.L)


def flexure_compliance(fl: CrossFlexure) -> np.ndarray:
    """Structural compliance of a cross flexure in its frame (y = joint axis).

    Eq. 3.13 is labelled a compliance but lists the stiffnesses 8EI/L, 24EI/L^3 and 2AE/L
    (THESIS-NOTES.md): the compliance is their reciprocals, and zero about the joint axis,
    whose compliance is the kinematic one (Eq. 3.10).
    """
    I_ = (fl.w * fl.t ** 3 + fl.t * fl.w ** 3 - fl.t ** 4) / 12.0
    A = 2 * fl.w * fl.t - fl.t ** 2
    E, L = fl.E, fl.L
    stiff = [8 * E * I_ / L, 0.0, 8 * E * I_ / L, 24 * E * I_ / L ** 3, 2 * A * E / L, 24 * E * I_ / L ** 3]
    return np.diag([1.0 / k if k else 0.0 for k in stiff])


# ----------------------------------------------------------------------------- elements on a chain


@dataclass(frozen=True)
class StructuralElement:
    """An element placed on a chain: its compliance frame is ``parent * placement`` where
    ``parent`` is a Pinocchio frame (``frame_id``) or a joint's parent-side frame (``joint_id``)."""

    name: str
    kind: str  # "beam", "cross_flexure", "compliance"
    chain: str
    placement: pin.SE3
    spec: object  # Beam | CrossFlexure | ComplianceMatrix
    frame_id: int | None = None
    joint_id: int | None = None

    def compliance(self, torsion: str | None = None) -> np.ndarray:
        if self.kind == "beam":
            return beam_compliance(self.spec, torsion)
        if self.kind == "cross_flexure":
            return flexure_compliance(self.spec)
        return np.array(self.spec.matrix, dtype=float).reshape(6, 6)


def _rotation_y_to(axis) -> np.ndarray:
    """A rotation taking e_y to the unit vector ``axis`` (the flexure frame's y = joint axis)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), a).matrix()


def place_elements(model: pin.Model, tree, ext: Extension, chains, file: str) -> tuple[StructuralElement, ...]:
    """Attach every structural element of the extension to the chain that carries it."""
    link_chain, joint_chain = {}, {}
    for c in chains:
        for j in c.joints:
            joint_chain[j.name] = c.name
            link_chain[tree.joints[j.name].child] = c.name
    # links rigidly fixed to a chain link belong to the same chain
    for name, joint in tree.joints.items():
        if joint.type == "fixed" and joint.parent in link_chain:
            link_chain.setdefault(joint.child, link_chain[joint.parent])
    out = []
    for spec in ext.beams + ext.compliances:
        kind = "beam" if isinstance(spec, Beam) else "compliance"
        if not model.existFrame(spec.link, pin.BODY):
            raise ModelError(file, spec.where, f"link '{spec.link}' is not a link of the URDF")
        chain = _element_chain(spec, link_chain, chains, tree, file)
        M = pin.SE3(pin.rpy.rpyToMatrix(*spec.rpy), np.array(spec.xyz))
        out.append(StructuralElement(spec.name, kind, chain, M, spec, frame_id=model.getFrameId(spec.link, pin.BODY)))
    for fl in ext.flexures:
        if fl.joint not in tree.joints:
            raise ModelError(file, fl.where, f"joint '{fl.joint}' is not a joint of the URDF")
        if fl.joint not in joint_chain:
            raise ModelError(file, fl.where, f"joint '{fl.joint}' is not a joint of a chain")
        if tree.joints[fl.joint].type != "revolute":
            raise ModelError(file, fl.where, f"joint '{fl.joint}' is not revolute")
        jid = model.getJointId(fl.joint)
        M = model.jointPlacements[jid] * pin.SE3(_rotation_y_to(tree.joints[fl.joint].axis), np.zeros(3))
        out.append(StructuralElement(fl.name, "cross_flexure", joint_chain[fl.joint], M, fl, joint_id=jid))
    return tuple(out)


def _element_chain(spec, link_chain: dict, chains, tree, file: str) -> str:
    """The chain an element on ``spec.link`` belongs to.

    On a chain link: that chain (``chain=`` may repeat it). On a terminal link of a PM2E (a
    body), ``chain=`` must name an internal chain that starts or ends on that body: e.g. the
    compliant part of a terminal link between its leg's attachment and the next joint of the
    loop (Mechanism IV, Sect. 5.5).
    """
    if spec.link in link_chain:
        if spec.chain is not None and spec.chain != link_chain[spec.link]:
            raise ModelError(file, spec.where, f"link '{spec.link}' belongs to chain '{link_chain[spec.link]}', "
                             f"not '{spec.chain}'")
        return link_chain[spec.link]
    body = _body_of_link(spec.link, tree, {c.start for c in chains} | {c.end for c in chains})
    touching = [c.name for c in chains if body in (c.start, c.end) and body != tree.root
                and tree.root not in (c.start, c.end)]
    if spec.chain is None or spec.chain not in touching:
        hint = f" (give chain= one of {touching})" if touching else ""
        raise ModelError(file, spec.where, f"link '{spec.link}' is not a link of a chain: the base and the "
                         f"end-effectors are rigid (Sect. 2.2.1){hint}")
    return spec.chain


def _body_of_link(link: str, tree, bodies: set) -> str | None:
    """The body a link is rigidly part of (following fixed joints up)."""
    while link not in bodies and link in tree.parent_joint:
        joint = tree.joints[tree.parent_joint[link]]
        if joint.type != "fixed":
            return None
        link = joint.parent
    return link if link in bodies else None


# ----------------------------------------------------------------------------- where elements sit


def chain_items(model: pin.Model, chain, elements) -> list[tuple]:
    """The chain's joints and its elements in order from its start body: ("joint", k) for its
    k-th joint, ("element", el) for an element, placed after the joints upstream of its carrier
    (a flexure's frame sits on its joint's parent side, i.e. just before that joint)."""
    ids = [j.joint_id for j in chain.joints]
    before = {k: [] for k in range(len(ids) + 1)}  # elements just before joint k (len: at the end)
    for el in elements:
        if el.joint_id is not None:
            before[ids.index(el.joint_id)].append(el)
            continue
        parent = model.frames[el.frame_id].parentJoint
        before[ids.index(parent) + 1 if parent in ids else (0 if _on_start(model, chain, parent) else len(ids))
               ].append(el)
    items = []
    for k in range(len(ids)):
        items += [("element", el) for el in before[k]]
        items.append(("joint", k))
    return items + [("element", el) for el in before[len(ids)]]


def _on_start(model: pin.Model, chain, joint_id: int) -> bool:
    """Is ``joint_id`` (the carrier of an element that is not on a chain link) the chain's start?"""
    first = chain.joints[0].joint_id
    return model.parents[first] == joint_id


