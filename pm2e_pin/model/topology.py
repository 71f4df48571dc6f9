"""Bodies, joints, closures and serial chains of a mechanism, found from the tree and its loops (Fig. 5.3).

The mechanism is a kinematic tree plus closures: a ``<pm2e:loop>`` makes two frames of the tree
meet (any two links: bodies, joint frames, fixed frames; behind moving joints or not). Every
1-DoF joint of the tree has a role (:data:`ROLES`). This is all the elastic model needs
(:mod:`pm2e_pin.statics.elastic`).

The thesis's analyses (twists of permission, J_e^-1, the ``thesis`` loading) need more: the
mechanism as *legs*. Bodies are the root link (the inertial base) and every link attached to it by
a ``floating`` joint (the end-effectors and, for a PM2E, the terminal links). A serial chain is a
branch of 1-DoF joints that starts on one body and ends on another: either its last frame is welded
to a frame of that body by a ``<pm2e:loop>``, or, for a serial arm, its last link is itself the
end-effector. Where the tree does not decompose so (a loop between two moving links, a joint in
two loops), :func:`find_chains` raises :class:`TopologyError`, which names why: the mechanism has
no legs, and the analyses that need them say so.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .urdf import UrdfTree
from .extension import Extension, JointRole, Loop

CHAIN_JOINT_KINDS = {"revolute", "prismatic"}


class TopologyError(ModelError):
    """The mechanism does not decompose into the thesis's legs (the reason is the message)."""


@dataclass(frozen=True)
class Body:
    """A body of the mechanism graph: the base or a link with its own floating joint."""

    name: str
    joint_id: int  # Pinocchio joint id of its floating joint; 0 for the base
    frame_id: int
    end_effector: str | None = None

    @property
    def is_base(self) -> bool:
        return self.joint_id == 0


@dataclass(frozen=True)
class ChainJoint:
    name: str
    kind: str  # "revolute" or "prismatic"
    joint_id: int
    idx_q: int
    idx_v: int
    role: JointRole | None


@dataclass(frozen=True)
class Closure:
    """A closure of the tree: frame ``frame_a`` meets frame ``frame_b`` (Pinocchio frames of links;
    a weld: all axes, a planar one: x y rz, a ball or point: the origins)."""

    name: str
    kind: str  # "weld", "planar", "ball", "point"
    frame_a: int
    frame_b: int
    loop: Loop


@dataclass(frozen=True)
class Chain:
    """A serial chain (leg or internal chain) from ``start`` body to ``end`` body.

    ``tip_frame`` is the chain's last frame (on its last link, the thesis's attachment
    point, e.g. the centre of the leg's last joint); ``end_frame`` is the frame of the end
    body it is welded to, or ``None`` when the chain's last link is the end-effector.
    """

    name: str
    joints: tuple[ChainJoint, ...]
    start: str
    end: str
    tip_frame: int
    tip_joint: int
    end_frame: int | None
    loop: Loop | None

    @property
    def pair_dofs(self) -> int:
        """Freedoms of the pair a ball (3) or point (1) closure adds at the chain's tip."""
        return self.loop.pair_dofs if self.loop is not None else 0

    @property
    def connectivity(self) -> int:
        """C_i: the number of 1-DoF joints (Sect. 2.2.1), counting the rotations a ball or point
        closure leaves free at the chain's tip (a spherical pair, or a revolute about z)."""
        return len(self.joints) + self.pair_dofs

    @property
    def twist_names(self) -> list[str]:
        """Names of the chain's twists of permission: its joints, then its closure's pair."""
        pair = {3: ("rx", "ry", "rz"), 1: ("rz",)}.get(self.pair_dofs, ())
        return [j.name for j in self.joints] + [f"{self.loop.name}.{self.loop.kind}_{a}" for a in pair]

    @cached_property
    def idx_v(self) -> np.ndarray:
        """Velocity indices of the chain's joints, base to tip."""
        return np.array([j.idx_v for j in self.joints], dtype=int)

    @cached_property
    def idx_q(self) -> np.ndarray:
        return np.array([j.idx_q for j in self.joints], dtype=int)

    @cached_property
    def elastic(self) -> list[int]:
        """Positions (in the chain) of the joints with a non-zero stiffness."""
        return [k for k, j in enumerate(self.joints) if j.role.elastic]

    @property
    def base_joint(self) -> ChainJoint:
        return self.joints[0]


def _joint_kind(model: pin.Model, jid: int) -> str:
    short = model.joints[jid].shortname()
    if short.startswith("JointModelRUB"):  # a continuous joint built without pinocchio_urdf: two coordinates
        return "continuous (unbounded revolute)"
    if short == "JointModelFreeFlyer":
        return "floating"
    if short.startswith("JointModelR") and "UB" not in short:
        return "revolute"
    if short.startswith("JointModelP") and short != "JointModelPlanar":
        return "prismatic"
    return short


def find_bodies(model: pin.Model, tree: UrdfTree, ext: Extension, file: str) -> dict[str, Body]:
    """The base and every child of a floating joint, keyed by link name."""
    ee_of_link = {ee.link: ee.name for ee in ext.end_effectors}
    bodies = {tree.root: Body(tree.root, 0, model.getFrameId(tree.root, pin.BODY), ee_of_link.get(tree.root))}
    for jid in range(1, model.njoints):
        kind = _joint_kind(model, jid)
        if kind == "floating":
            link = tree.joints[model.names[jid]].child
            bodies[link] = Body(link, jid, model.getFrameId(link, pin.BODY), ee_of_link.get(link))
        elif kind not in CHAIN_JOINT_KINDS:
            raise ModelError(file, tree.joints[model.names[jid]].where,
                             f"joint type {kind} is not supported: use revolute, prismatic, fixed, "
                             "or floating (for a body)")
    return bodies


def _walk(model: pin.Model, frame_id: int, bodies: dict[str, Body]) -> tuple[list[int], str]:
    """Joints from the frame up to the first body, tip first, and that body's name."""
    body_of_joint = {b.joint_id: b.name for b in bodies.values()}
    jid = model.frames[frame_id].parentJoint
    joints = []
    while jid not in body_of_joint:
        joints.append(jid)
        jid = model.parents[jid]
    return joints, body_of_joint[jid]


def _frame(model: pin.Model, link: str, file: str, where: str, what: str) -> int:
    if not model.existFrame(link, pin.BODY):
        raise ModelError(file, where, f"{what} '{link}' is not a link of the URDF")
    return model.getFrameId(link, pin.BODY)


def find_closures(model: pin.Model, ext: Extension, file: str) -> tuple[Closure, ...]:
    """Every loop of the extension as a closure between two frames of the tree."""
    out = []
    for loop in ext.loops:
        if loop.kind == "ball" and ext.planar:
            raise ModelError(file, loop.where, "a ball closure in a planar model: use type=\"point\" (the origins "
                             "coincide in the plane, a revolute about z)")
        if loop.kind == "point" and not ext.planar:
            raise ModelError(file, loop.where, "a point closure needs a planar model (<pm2e:mechanism "
                             "planar=\"true\">); in space use type=\"ball\"")
        fa = _frame(model, loop.link, file, loop.where, "link")
        fb = _frame(model, loop.to, file, loop.where, "to")
        if model.frames[fa].parentJoint == model.frames[fb].parentJoint:
            raise ModelError(file, loop.where, f"no joint between '{loop.link}' and '{loop.to}': nothing to close")
        out.append(Closure(loop.name, loop.kind, fa, fb, loop))
    return tuple(out)


def find_joints(model: pin.Model, ext: Extension, file: str,
                overrides: dict[str, JointRole] | None = None) -> tuple[ChainJoint, ...]:
    """Every revolute and prismatic joint of the tree (Pinocchio's order) with its role: from
    ``overrides`` (the command line), else the extension, else the override ``*``; None if none."""
    overrides = overrides or {}
    for name, role in overrides.items():
        if name != "*" and not model.existJointName(name):
            raise ModelError(file, role.where or None, f"joint '{name}' is not a joint of the URDF")
    for name, role in ext.joints.items():
        if not model.existJointName(name):
            raise ModelError(file, role.where, f"joint '{name}' is not a joint of the URDF")
    out = []
    for jid in range(1, model.njoints):
        kind = _joint_kind(model, jid)
        if kind in CHAIN_JOINT_KINDS:
            name = model.names[jid]
            role = overrides.get(name) or ext.joints.get(name) or overrides.get("*")
            out.append(ChainJoint(name, kind, jid, model.idx_qs[jid], model.idx_vs[jid], role))
    return tuple(out)


def carrying_joints(model: pin.Model, frames) -> set[int]:
    """The joints whose motion moves one of ``frames`` (frame ids): the joints above them in the tree."""
    out = set()
    for f in frames:
        jid = model.frames[f].parentJoint
        while jid > 0:
            out.add(jid)
            jid = model.parents[jid]
    return out


def detached_closures(model: pin.Model, closures, ee_frames) -> tuple:
    """The closures inside branches that carry nothing to an end-effector: a joint's subtree that holds
    no end-effector frame and that no closure crosses (both frames of each closure inside it, or both
    outside: the other leg of a biped analysed at one foot). Its loops close among themselves."""
    out = set()
    parent_of = {c.name: (model.frames[c.frame_a].parentJoint, model.frames[c.frame_b].parentJoint)
                 for c in closures}
    ees = [model.frames[f].parentJoint for f in ee_frames]
    for jid in range(1, model.njoints):
        inside = set(model.subtrees[jid])
        if any(e in inside for e in ees):
            continue
        sides = {c: ((a in inside), (b in inside)) for c, (a, b) in parent_of.items()}
        if any(a != b for a, b in sides.values()):
            continue
        out |= {c for c, (a, _) in sides.items() if a}
    out |= _detached_from_the_base(model, parent_of, ees)
    return tuple(c for c in closures if c.name in out)


def _detached_from_the_base(model: pin.Model, parent_of: dict, ees: list) -> set:
    """The closures of the parts that reach an end-effector only through the fixed base: the bodies
    joined to one another by joints and closures, the base (joint 0) left out; a part that holds no
    end-effector frame, and that no closure joins to the base, carries nothing to one (a leg whose hip
    motor hangs on the base beside it, its loops closing across the two, as Gepetto's two-legged
    kangaroo). A loop onto the base is kept, so that one that cannot close is still named."""
    part = list(range(model.njoints))  # union-find over the joints; 0 is the base, joined to nothing

    def root(j):
        while part[j] != j:
            part[j] = part[part[j]]
            j = part[j]
        return j

    def join(a, b):
        if a > 0 and b > 0:
            part[root(a)] = root(b)

    for j in range(1, model.njoints):
        join(j, model.parents[j])
    for a, b in parent_of.values():
        join(a, b)
    carrying = {root(e) for e in ees if e > 0}
    carrying |= {root(max(a, b)) for a, b in parent_of.values() if min(a, b) == 0}  # a loop onto the base: kept
    return {c for c, (a, b) in parent_of.items() if min(a, b) > 0 and root(a) not in carrying}


def check_roles(model: pin.Model, joints, carrying: set[int], file: str) -> None:
    """Every joint that carries a closure or an end-effector needs a role."""
    for j in joints:
        if j.role is None and j.joint_id in carrying:
            raise ModelError(file, f'<joint name="{j.name}">',
                             f"has no role: add <pm2e:joint name=\"{j.name}\" role=\"...\"/> (actuated, "
                             "passive_compliant, zero_stiffness or locked)")


def find_chains(model: pin.Model, ext: Extension, bodies: dict[str, Body], file: str,
                overrides: dict[str, JointRole] | None = None) -> list[Chain]:
    """The legs: one chain per loop, plus the chain of an end-effector that is not a body (serial
    arm); :class:`TopologyError` where the tree does not decompose so (:func:`find_closures` has
    checked the loops).

    ``overrides`` (e.g. from the command line) replace the roles of the named joints; the
    key ``*`` gives a role to every chain joint that has none.
    """
    overrides = overrides or {}
    chains: list[Chain] = []
    for loop in ext.loops:
        f1 = _frame(model, loop.link, file, loop.where, "link")
        f2 = _frame(model, loop.to, file, loop.where, "to")
        j1, b1 = _walk(model, f1, bodies)
        j2, b2 = _walk(model, f2, bodies)
        if j1 and j2:
            raise TopologyError(file, loop.where, f"both '{loop.link}' and '{loop.to}' sit behind moving joints "
                                "(a leg closes on a frame rigidly on a body: the base, an end-effector or a "
                                "floating link)")
        if not j1 and not j2:
            raise TopologyError(file, loop.where, f"'{loop.link}' and '{loop.to}' are on bodies joined by no leg")
        if j2:  # the chain is on the 'to' side: swap so that the chain side comes first
            f1, f2, j1, b1, b2 = f2, f1, j2, b2, b1
        if b1 == b2:
            raise TopologyError(file, loop.where, f"the chain starts and ends on the same body '{b1}'")
        chains.append(_chain(model, ext, overrides, loop.name, j1, b1, b2, f1, f2, loop, file))
    for ee in ext.end_effectors:
        if not model.existFrame(ee.link, pin.BODY):
            raise ModelError(file, ee.where, f"link '{ee.link}' is not a link of the URDF")
        if ee.link in bodies:
            continue
        fid = model.getFrameId(ee.link, pin.BODY)
        joints, start = _walk(model, fid, bodies)
        if not joints:
            raise ModelError(file, ee.where, f"link '{ee.link}' is rigidly fixed to body '{start}'")
        chains.append(_chain(model, ext, overrides, ee.name, joints, start, ee.link, fid, None, None, file))
    _check_shared_joints(model, chains, file)
    return chains


def _chain(model, ext, overrides, name, joints_tip_first, start, end, tip_frame, end_frame, loop, file) -> Chain:
    joints = []
    for jid in reversed(joints_tip_first):
        jname = model.names[jid]
        kind = _joint_kind(model, jid)
        if kind not in CHAIN_JOINT_KINDS:
            raise ModelError(file, f'<joint name="{jname}">',
                             f"chain '{name}' passes a {kind} joint; chains take revolute and prismatic joints")
        role = overrides.get(jname) or ext.joints.get(jname) or overrides.get("*")
        joints.append(ChainJoint(jname, kind, jid, model.idx_qs[jid], model.idx_vs[jid], role))
    return Chain(name, tuple(joints), start, end, tip_frame, joints_tip_first[0], end_frame, loop)


def _check_shared_joints(model: pin.Model, chains: list[Chain], file: str) -> None:
    owner: dict[str, str] = {}
    for chain in chains:
        for j in chain.joints:
            if j.name in owner:
                raise TopologyError(file, f'<joint name="{j.name}">',
                                    f"is shared by chains '{owner[j.name]}' and '{chain.name}' (a leg is a "
                                    "branch of its own)")
            owner[j.name] = chain.name
