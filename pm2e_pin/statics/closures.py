"""The closures of the elastic model (:mod:`.elastic`): what makes two frames meet, or two joint values.

A *weld* makes two frames meet in all their axes (the analysis rows: ``rz x y`` in a planar model),
transmitting a wrench; a *point* (a ball, or a planar model's point) only their origins, transmitting
a force through the point; a *coupling* (MuJoCo's joint equality) a joint's value a polynomial of
another's, q_a = poly(q_b), with its force on the two joints. A mechanism of legs closes each leg's tip
on the frame it closes on (its elements at its end between them); any other mechanism every loop's two
frames, and each end-effector that is a link of the tree on its target. Springs on fixed tendons
(:class:`Tendon`) are energies over joint coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..model.mechanism import Mechanism

#: the rows of the 6-vector (thesis order rx ry rz x y z) a point closure constrains
POINT_ROWS = {False: (3, 4, 5), True: (3, 4)}


@dataclass(frozen=True)
class Closure:
    """A closure: frame ``a`` (on node ``a_node``) meets frame ``b`` (on ``b_node``); ``b`` is a
    Pinocchio frame id, or None for an end-effector's target (``target``). A *coupling* (kind
    ``coupling``, one row) makes joint values meet instead: ``a`` and ``b`` are then the coordinates
    of the coupled joint and of the joint it follows (None: held at a value), ``coupling`` the
    file's :class:`~pm2e_pin.model.extension.Coupling` (q_a = poly(q_b))."""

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


def joint_couplings(mech: Mechanism, joint_coordinate: dict, node_of: list) -> list[Closure]:
    """The joint couplings of the file (MuJoCo's joint equality): one row each, on joint coordinates."""
    out = []
    for c in mech.couplings:
        a = joint_coordinate[c.joint]
        b = joint_coordinate[c.to] if c.to is not None else None
        out.append(Closure(c.name, a, node_of[a], b, node_of[b] if b is not None else -1, -1, "coupling", (0,),
                           coupling=c))
    return out


def tendon_springs(mech: Mechanism, joint_coordinate: dict) -> tuple:
    return tuple(Tendon(t.name, np.array([joint_coordinate[j] for j, _ in t.terms], dtype=int),
                        np.array([c for _, c in t.terms], dtype=float), t.stiffness, t.rest) for t in mech.tendons)


def leg_closures(mech: Mechanism, node_of_joint: dict, target_nodes: dict, at_end: dict, add, placed: list,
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


def tree_closures(mech: Mechanism, node_of_joint: dict, target_nodes: dict, rows: tuple) -> list[Closure]:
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
