"""MuJoCo's kinematic tree of an MJCF document, and the URDF tree that moves as it does.

MuJoCo's bodies, frames, joints and sites, as its compiler places them (:mod:`.mjcf_compiler`):

- a body's pose (``pos`` and one orientation) is in its parent body's frame, through the
  ``<frame>`` elements around it (MuJoCo 3's pose wrappers, nested, with ``childclass``); a joint's
  ``pos`` and ``axis`` and a site's pose are in their body's frame, through their frames too;
- the joints of a body move it in their order, each about (or along) its axis through its ``pos``
  in the body's frame as the previous joints left it; a hinge turns the body by ``q - ref``, a slide
  moves it by ``(q - ref) axis``, a ball by its quaternion about ``pos``; a free joint (top-level
  bodies only) places the body by its coordinates, the body's pose as written at ``qpos0``. So the
  file draws the model at MuJoCo's ``qpos0`` (every ``q = ref``);
- ``qpos`` lists the joints body by body, depth first, each body's in its order: a hinge or slide 1
  number, a ball 4 (w x y z), a free joint 7 (x y z, w x y z);
- joint limits: ``limited="auto"`` (the default) with ``autolimits`` means limited when
  ``range[0] < range[1]``.

The URDF: one link per body, named as the body (an unnamed one ``__bodyN``, N its MuJoCo id), a
fixed child link per named site (named as the site), the world ``world``. A hinge of ``ref`` r at
``pos`` p is the URDF revolute whose origin is ``T(p) R(axis, -r)`` after the body's pose (the
analogue for a slide), so that the URDF joint's value is MuJoCo's ``qpos``; its child link is at p
(named ``JOINT__link``, or the body itself for the body's last joint at its origin), the body
follows at ``T(-p)``. A ball is three revolutes about the x, y, z axes of its frame (``JOINT_x``,
``JOINT_y``, ``JOINT``), their values the quaternion's angles (:func:`ball_angles`). A free joint
becomes a ``floating`` joint from the world (a body the closures hold, placed by assembly) or,
held where the file puts it, a fixed one (the caller chooses).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.urdf import CONTINUOUS_LIMIT
from .mjcf_compiler import Compiler, Defaults, axis_rotation, number, numbers, pose, quaternion_rotation, z_to
from .mjcf_schema import where
from .tree import add_frame, add_joint, add_link

JOINT_TYPES = ("hinge", "slide", "ball", "free")
DOFS = {"hinge": 1, "slide": 1, "ball": 3, "free": 6}
QPOS = {"hinge": 1, "slide": 1, "ball": 4, "free": 7}
WORLD = "world"


@dataclass(frozen=True)
class MjJoint:
    name: str
    kind: str  # hinge, slide, ball or free
    body: str
    pos: np.ndarray  # in the body's frame
    axis: np.ndarray  # unit, in the body's frame
    ref: float  # a hinge's or slide's qpos0 (rad or m); 0 for a ball or free joint
    limits: tuple | None  # (lower, upper) in qpos units, or None (not limited)
    el: etree._Element
    stiffness: float = 0.0  # a linear spring's (N m/rad or N/m)
    springref: float = 0.0  # its rest value, qpos units

    @property
    def urdf_joints(self) -> tuple[str, ...]:
        """The names of its URDF joints (none for a free joint)."""
        return {"ball": (f"{self.name}_x", f"{self.name}_y", self.name), "free": ()}.get(self.kind, (self.name,))


@dataclass
class MjBody:
    name: str
    parent: str | None
    local: pin.SE3  # in the parent body's frame
    el: etree._Element
    joints: list = field(default_factory=list)
    sites: list = field(default_factory=list)  # (name, placement in the body's frame, element)
    world: pin.SE3 = field(default_factory=pin.SE3.Identity)  # at qpos0


@dataclass
class MjTree:
    bodies: dict  # name -> MjBody, MuJoCo's order (the world first)
    joints: dict  # name -> MjJoint, MuJoCo's order (qpos's)
    sites: dict  # name -> (body name, placement in the body's frame, element)

    @property
    def nq(self) -> int:
        return sum(QPOS[j.kind] for j in self.joints.values())

    def qpos0(self) -> np.ndarray:
        out = []
        for j in self.joints.values():
            if j.kind == "free":
                M = self.bodies[j.body].world
                out += list(M.translation) + list(_wxyz(M.rotation))
            else:
                out += [j.ref] if j.kind in ("hinge", "slide") else [1.0, 0.0, 0.0, 0.0]
        return np.array(out)

    def placement(self, name: str) -> pin.SE3:
        """The world placement at qpos0 of a body or a site."""
        if name in self.bodies:
            return self.bodies[name].world
        body, M, _ = self.sites[name]
        return self.bodies[body].world * M

    def subtree(self, body: str) -> set[str]:
        """``body`` and the bodies below it."""
        out = {body}
        for b in self.bodies.values():  # parents come first
            if b.parent in out:
                out.add(b.name)
        return out

    def joint_values(self, qpos) -> dict[str, float]:
        """The URDF joints' values of a MuJoCo ``qpos`` (free joints have none)."""
        out, adr = {}, 0
        for j in self.joints.values():
            if j.kind in ("hinge", "slide"):
                out[j.name] = float(qpos[adr])
            elif j.kind == "ball":
                out.update(zip(j.urdf_joints, ball_angles(quaternion_rotation(qpos[adr:adr + 4]))))
            adr += QPOS[j.kind]
        return out


def _wxyz(R) -> tuple:
    q = pin.Quaternion(R)
    return (q.w, q.x, q.y, q.z)


def ball_angles(R) -> tuple[float, float, float]:
    """(a, b, c) with ``R = Rx(a) Ry(b) Rz(c)``: a ball joint's rotation as its three revolutes
    (``R^T = Rz(-c) Ry(-b) Rx(-a)``: Pinocchio's roll-pitch-yaw of ``R^T``, which holds at b = +-90 deg)."""
    a, b, c = -pin.rpy.matrixToRpy(np.asarray(R).T)
    return float(a), float(b), float(c)


def read_tree(doc: etree._Element, compiler: Compiler, defaults: Defaults, path: str) -> MjTree:
    """The bodies, joints and sites of ``<worldbody>`` (or of several, in their order; module docstring)."""
    worldbody = doc.find("worldbody")
    bodies = {WORLD: MjBody(WORLD, None, pin.SE3.Identity(), worldbody if worldbody is not None else doc)}
    joints, sites = {}, {}

    def visit(container, body: MjBody, frame: pin.SE3):
        for el in container:
            if not isinstance(el.tag, str):
                continue
            if el.tag == "frame":
                visit(el, body, frame * pose(el, compiler, path))
            elif el.tag == "body":
                name = el.get("name") or f"__body{len(bodies)}"
                if name in bodies:
                    raise ModelError(path, where(el), f"a second body named '{name}' (MuJoCo refuses it too)")
                bodies[name] = child = MjBody(name, body.name, frame * pose(el, compiler, path), el)
                child.world = body.world * child.local
                visit(el, child, pin.SE3.Identity())
            elif el.tag in ("joint", "freejoint"):
                joint = _read_joint(el, body, frame, compiler, defaults, path)
                if joint.name in joints:
                    raise ModelError(path, where(el), f"a second joint named '{joint.name}' (MuJoCo refuses it too)")
                joints[joint.name] = joint
                body.joints.append(joint)
            elif el.tag == "site" and el.get("name"):
                if el.get("name") in sites:
                    raise ModelError(path, where(el), f"a second site named '{el.get('name')}' (MuJoCo refuses it "
                                     "too)")
                sites[el.get("name")] = (body.name, frame * _site_pose(el, compiler, defaults, path), el)
                body.sites.append((el.get("name"),) + sites[el.get("name")][1:])
    for part in doc.findall("worldbody"):  # several (an include's) add up
        visit(part, bodies[WORLD], pin.SE3.Identity())
    _check_joints(bodies, path)
    for site, (_, _, el) in sites.items():
        if site in bodies:
            raise ModelError(path, where(el), f"a site named as a body ('{site}'): pm2e-pin names the URDF links "
                             "after both, so they must differ")
    return MjTree(bodies, joints, sites)


def _site_pose(el, compiler: Compiler, defaults: Defaults, path: str) -> pin.SE3:
    """A site's placement: its pose, or its ``fromto`` (at the middle, z along from - to, as MuJoCo)."""
    if el.get("fromto") is None:
        return pose(el, compiler, path, defaults)
    ends = numbers(el.get("fromto"), 6, el, "fromto", path)
    if not np.linalg.norm(ends[:3] - ends[3:]) > 0:
        raise ModelError(path, where(el), "fromto: the two points are the same")
    return pin.SE3(z_to(ends[:3] - ends[3:]), (ends[:3] + ends[3:]) / 2)


def _read_joint(el, body: MjBody, frame: pin.SE3, compiler: Compiler, defaults: Defaults, path: str) -> MjJoint:
    kind = "free" if el.tag == "freejoint" else defaults.get(el, "type") or "hinge"
    if kind not in JOINT_TYPES:
        raise ModelError(path, where(el), f"type='{kind}' is not a MuJoCo joint type ({', '.join(JOINT_TYPES)})")
    name = el.get("name")
    if kind == "free":
        if body.parent != WORLD:
            raise ModelError(path, where(el), "a free joint in a body that is not a child of <worldbody> (MuJoCo "
                             "refuses it: free joints are for top-level bodies)")
        return MjJoint(name or f"{body.name}__free", kind, body.name, np.zeros(3), np.array([0.0, 0, 1]), 0.0, None,
                       el)
    if not name:
        raise ModelError(path, where(el), "give every joint a name (the pm2e roles refer to it)")
    if body.name == WORLD:
        raise ModelError(path, where(el), "a joint of the world body (MuJoCo refuses it: joints belong to bodies)")
    text = defaults.get(el, "pos")
    pos = frame.act(numbers(text, 3, el, "pos", path) if text is not None else np.zeros(3))
    text = defaults.get(el, "axis")
    axis = frame.rotation @ (numbers(text, 3, el, "axis", path) if text is not None else np.array([0.0, 0, 1]))
    axis = axis / np.linalg.norm(axis)
    scale = compiler.angle if kind in ("hinge", "ball") else 1.0
    ref = number(defaults.get(el, "ref") or "0", el, "ref", path) * scale if kind != "ball" else 0.0
    stiffness, springref = _spring(el, defaults, path)
    return MjJoint(name, kind, body.name, pos, axis, ref, _limits(el, kind, scale, compiler, defaults, path), el,
                   stiffness, springref * scale if kind != "ball" else 0.0)


def _spring(el, defaults: Defaults, path: str) -> tuple[float, float]:
    """(stiffness, springref as written) of a joint: a linear spring, or none (0)."""
    values = numbers(defaults.get(el, "stiffness") or "0", (1, 3), el, "stiffness", path)
    if any(values[1:]):
        raise ModelError(path, where(el), "a nonlinear spring (stiffness with polynomial terms) cannot be represented: "
                         "pm2e-pin's joint springs are linear")
    if values[0] < 0:
        raise ModelError(path, where(el), f"stiffness={values[0]:g} is negative")
    damper = defaults.get(el, "springdamper")
    if damper is not None and any(numbers(damper, 2, el, "springdamper", path)):
        raise ModelError(path, where(el), "springdamper sets the stiffness from the bodies' masses and a time "
                         "constant: give the joint's stiffness instead")
    return float(values[0]), number(defaults.get(el, "springref") or "0", el, "springref", path)


def _limits(el, kind: str, scale: float, compiler: Compiler, defaults: Defaults, path: str) -> tuple | None:
    limited = defaults.get(el, "limited") or "auto"
    if limited not in ("true", "false", "auto"):
        raise ModelError(path, where(el), f"limited='{limited}' is not true, false or auto")
    text = defaults.get(el, "range")
    if limited == "false" or text is None:
        return None
    lo, hi = numbers(text, 2, el, "range", path) * scale
    if kind == "ball" and limited != "false" and lo != 0 and (limited == "true" or lo < hi):
        raise ModelError(path, where(el), f"range='{text}': a ball joint's range starts at 0 (MuJoCo refuses it too)")
    if limited == "auto" and not compiler.autolimits:
        raise ModelError(path, where(el), "a range without limited= while autolimits is false (MuJoCo refuses it): "
                         "set limited, or autolimits='true'")
    if limited == "true" and not lo < hi:
        raise ModelError(path, where(el), f"range='{text}': the lower limit must be below the upper (MuJoCo "
                         "refuses it too)")
    return (float(lo), float(hi)) if lo < hi else None


def _check_joints(bodies: dict, path: str) -> None:
    for b in bodies.values():
        kinds = [j.kind for j in b.joints]
        if sum(DOFS[k] for k in kinds) > 6:
            raise ModelError(path, where(b.el), "more than 6 freedoms in one body (MuJoCo refuses it too)")
        if "ball" in kinds and any(k in ("hinge", "ball") for k in kinds[kinds.index("ball") + 1:]):
            raise ModelError(path, where(b.el), "a rotation after a ball joint in one body (MuJoCo refuses it too)")


def write_urdf(tree: MjTree, floating: set[str], name: str, path: str) -> etree._Element:
    """The URDF tree of ``tree`` (module docstring); free joints named in ``floating`` become
    floating joints, the others fixed ones."""
    root = etree.Element("robot", name=name)
    add_link(root, WORLD)
    for body in tree.bodies.values():
        free = [j for j in body.joints if j.kind == "free"]
        if body.name != WORLD:
            add_link(root, body.name)
        if free:
            kind = "floating" if free[0].name in floating else "fixed"
            add_joint(root, free[0].name, kind, body.parent, body.name, body.local)
        elif body.name != WORLD:
            _write_joints(root, body)
        for site, M, el in body.sites:
            fixed_frame(root, body.name, site, M, path, el)
    return root


def fixed_frame(root: etree._Element, parent: str, name: str, M: pin.SE3, path: str, el: etree._Element) -> str:
    """:func:`~.tree.add_frame`, a name the tree has already being an error naming ``el``."""
    if any(link.get("name") == name for link in root.findall("link")):
        raise ModelError(path, where(el), f"the URDF link '{name}' the importer makes for it exists already (a body, a "
                         "site or a joint's link of that name): rename one")
    return add_frame(root, parent, name, M)


def _write_joints(root: etree._Element, body: MjBody) -> None:
    """The chain of URDF joints from the parent's link to the body's: one per hinge or slide,
    three per ball; a fixed joint for a body without joints."""
    parent, offset = body.parent, body.local
    for k, j in enumerate(body.joints):
        last = k == len(body.joints) - 1
        child = body.name if last and not np.any(j.pos) else f"{j.name}__link"
        if child != body.name:
            add_link(root, child)
        at = offset * pin.SE3(np.eye(3), j.pos)
        if j.kind == "ball":
            links = [f"{j.name}__x", f"{j.name}__y", child]
            for link in links[:2]:
                add_link(root, link)
            for axis, (joint, link) in enumerate(zip(j.urdf_joints, links)):
                add_joint(root, joint, "continuous", parent, link, at if axis == 0 else None, np.eye(3)[axis])
                parent = link
        elif j.kind == "hinge":
            origin = at * pin.SE3(axis_rotation(j.axis, -j.ref), np.zeros(3))
            add_joint(root, j.name, "revolute" if j.limits else "continuous", parent, child, origin, j.axis, j.limits)
        else:
            origin = at * pin.SE3(np.eye(3), -j.ref * j.axis)
            add_joint(root, j.name, "prismatic", parent, child, origin, j.axis,
                      j.limits or (-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT))
        parent, offset = child, pin.SE3(np.eye(3), -j.pos)
    if parent != body.name:
        add_joint(root, f"{body.name}__fixed", "fixed", parent, body.name, offset)
