"""The pm2e model format: a URDF tree plus namespaced mechanism elements.

URDF has no loops, so a mechanism file is a URDF whose tree holds every serial chain as a
branch, plus elements in the ``pm2e`` namespace (:data:`NS`) that plain URDF parsers
(Pinocchio, yourdfpy, check_urdf) skip: loop closures, joint roles with stiffness and
rest value, end-effectors and their reference points, the planar flag and named poses.
The same elements may instead live in a sidecar file whose root is
``<pm2e:extension urdf="...">`` next to an unmodified URDF (e.g. a robot from
example-robot-data). See ``docs/model-format.md``.

This module only reads and checks the XML; :mod:`pm2e_pin.mechanism` ties it to the
Pinocchio model. The parser is lxml with entity resolution and network access off.
"""
from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lxml import etree

from ..errors import ModelError, printable
from ..files import read_bytes

NS = "https://pm2e-pin.github.io/ns/mechanism/1"
ROLES = ("actuated", "passive_compliant", "zero_stiffness", "locked")
LOOP_TYPES = ("weld", "planar", "ball", "point")
#: the closure types: what each makes coincide, and the pair it leaves free at the closure point
CLOSURE_TEXT = {"weld": "all six coordinates (6-D)", "planar": "x, y and rz (planar 3-D)",
                "ball": "the frames' origins, x y z (3-D point: a spherical pair)",
                "point": "the frames' origins in the plane, x y (2-D point: a revolute about z)"}
#: words of ``<pm2e:end_effector directions="...">`` besides axis names
DIRECTION_WORDS = ("translations", "rotations")
MOVABLE_TYPES = ("revolute", "continuous", "prismatic", "floating", "planar")
URDF_JOINT_TYPES = MOVABLE_TYPES + ("fixed",)


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class JointRole:
    """Role of one real joint (Sect. 2.2.3): actuated, passive compliant or zero stiffness; or locked
    (held rigid: a locked motor, a brake; it takes no stiffness or rest)."""

    name: str
    role: str
    stiffness: float | None = None  # N/m or N m/rad
    rest: float | None = None  # m or rad
    seed: float | None = None  # starting value for the first assembly
    where: str = ""

    @property
    def elastic(self) -> bool:
        """Has it a spring (an actuator's servo or a passive spring)? A zero-stiffness joint has none; a
        locked one is held rigid."""
        return self.role in ("actuated", "passive_compliant")


@dataclass(frozen=True)
class Loop:
    """A loop closure: frame ``link`` (end of a chain) coincides with frame ``to``."""

    name: str
    kind: str  # "weld" (6D), "planar" (x, y, rz), "ball" (x, y, z) or "point" (planar x, y)
    link: str
    to: str
    where: str = ""

    @property
    def pair_dofs(self) -> int:
        """Freedoms the closure leaves at its point: a spherical pair (ball, 3) or a revolute about z
        (point, 1); a weld or planar closure leaves none."""
        return {"ball": 3, "point": 1}.get(self.kind, 0)


@dataclass(frozen=True)
class Coupling:
    """A joint coupled to another, as MuJoCo's joint equality (``<equality><joint>``) couples them:

        q_joint = sum_k polycoef[k] * (q_to - to_ref)^k + joint_ref

    (k from 0; ``joint_ref``, ``to_ref``: the two joints' reference values, MuJoCo's qpos0). Without
    ``to`` the joint is held at ``polycoef[0] + joint_ref``."""

    name: str
    joint: str
    to: str | None
    polycoef: tuple  # 1 to 5 numbers, k = 0, 1, ...
    where: str = ""
    joint_ref: float = 0.0
    to_ref: float = 0.0

    def value(self, q_to, derivative: int = 0):
        """The coupled joint's value when ``to`` is at ``q_to`` (a number or an array), or its
        ``derivative``-th derivative along ``q_to`` (zero without ``to``)."""
        q_to = np.asarray(q_to, dtype=float)
        if self.to is None and derivative:
            out = np.zeros_like(q_to)
        else:
            d = q_to - self.to_ref if self.to is not None else np.zeros_like(q_to)
            coef = np.polynomial.polynomial.polyder(np.asarray(self.polycoef, dtype=float), derivative)
            out = np.polynomial.polynomial.polyval(d, coef) + (self.joint_ref if derivative == 0 else 0.0)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class TendonSpring:
    """A spring on a fixed tendon (a linear combination of joint values), energy
    ``1/2 stiffness (sum_i coef_i q_i - rest)^2``: a servo on the tendon (an actuator's stiffness) or
    the tendon's own spring. ``rest`` None: the tendon's length at the analysed pose (a servo whose
    reference is where the pose puts it: no preload)."""

    name: str
    terms: tuple  # ((joint, coef), ...)
    stiffness: float  # N/m or N m/rad per unit of the tendon's length
    rest: float | None = None
    where: str = ""

    def length(self, q: dict) -> float:
        """The tendon's length at joint values ``q`` (name -> value)."""
        return sum(coef * q[joint] for joint, coef in self.terms)


@dataclass(frozen=True)
class EndEffector:
    """An end-effector body and its reference point.

    ``reference`` is a point fixed on the EE body, in the EE link frame. When
    ``reference_world`` is given instead, the reference point is the EE point that
    coincides with that world point at the analysed pose (Sect. 4.2.1, App. E.2).
    """

    name: str
    link: str
    reference: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reference_world: tuple[float, float, float] | None = None
    where: str = ""
    measurement: tuple | None = None  # (xyz, rpy) of the measurement frame in the EE link frame
    directions: str | None = None  # the declared directions as written (resolved by resolve_directions)


@dataclass(frozen=True)
class NamedPose:
    """A named pose: EE placements (xyz, rpy in the world) and optional joint values."""

    name: str
    ee: dict = field(default_factory=dict)  # ee name -> (xyz, rpy)
    joints: dict = field(default_factory=dict)  # joint name -> value (seeds)
    where: str = ""
    seeds: dict = field(default_factory=dict)  # joint name -> value: where assembly starts, not held


TORSION_RULES = ("polar", "saint-venant")


@dataclass(frozen=True)
class Beam:
    """A rectangular beam link (Eq. 3.12): compliance of its frame's origin relative to its root.

    The frame sits on ``link`` at ``origin`` (xyz, rpy in the link frame): at the beam's
    distal end, x along the beam from its proximal end, the side ``b`` along y and ``h``
    along z. ``torsion`` is ``polar`` (the thesis's I_x = bh(b^2+h^2)/12) or
    ``saint-venant`` (the torsion constant of a rectangle).
    """

    name: str
    link: str
    xyz: tuple
    rpy: tuple
    length: float
    b: float
    h: float
    E: float
    G: float
    torsion: str
    where: str = ""
    chain: str | None = None  # for an element on a terminal link: the internal chain it belongs to


@dataclass(frozen=True)
class CrossFlexure:
    """A Trease cross-axis flexure realising revolute ``joint`` (Eqs. 3.10, 3.13).

    Its kinematic stiffness (Eq. 3.10) is the joint's stiffness; its structural compliance
    (the reciprocals of the stiffnesses Eq. 3.13 lists, zero about the joint axis) sits in
    the joint frame with y along the joint axis.
    """

    name: str
    joint: str
    w: float
    t: float
    L: float
    E: float
    G: float
    where: str = ""


@dataclass(frozen=True)
class ComplianceMatrix:
    """An explicit 6x6 compliance (thesis order, wrench [m; f] -> twist [dphi; dp], SI) in a
    frame on ``link``."""

    name: str
    link: str
    xyz: tuple
    rpy: tuple
    matrix: tuple  # 36 numbers, row-major
    where: str = ""
    chain: str | None = None


@dataclass(frozen=True)
class Restriction:
    """Twists of restriction of one chain, at the reference point in EE-frame axes (Eq. 2.3)."""

    chain: str
    twists: tuple  # of 6-tuples, thesis order [rx ry rz x y z]
    where: str = ""


@dataclass(frozen=True)
class Extension:
    """Everything the pm2e namespace says about a mechanism."""

    planar: bool = False
    home: str | None = None
    end_effectors: tuple[EndEffector, ...] = ()
    loops: tuple[Loop, ...] = ()
    joints: dict = field(default_factory=dict)  # name -> JointRole
    poses: dict = field(default_factory=dict)  # name -> NamedPose (file order)
    description: str = ""
    beams: tuple = ()
    flexures: tuple = ()
    compliances: tuple = ()
    restrictions: tuple = ()
    couplings: tuple = ()  # Coupling
    tendons: tuple = ()  # TendonSpring

    @property
    def structural_elements(self) -> tuple:
        return self.beams + self.flexures + self.compliances


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    lower: float | None
    upper: float | None
    where: str
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass(frozen=True)
class UrdfTree:
    """The checked URDF tree: links, joints and the root."""

    name: str
    links: tuple[str, ...]
    joints: dict  # name -> UrdfJoint
    root: str
    parent_joint: dict  # link -> joint name


# ----------------------------------------------------------------------------- XML


MAX_XML_BYTES = 256 << 20


def _parser() -> etree.XMLParser:
    return etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True,
                           huge_tree=False)


def read_xml(path: str | os.PathLike) -> etree._ElementTree:
    """Parse an XML file safely; a file that cannot be read or is malformed raises :class:`ModelError`."""
    path = str(path)
    data = read_bytes(path, "model file", ModelError, MAX_XML_BYTES)  # a bound: /dev/zero is not a model
    try:
        return etree.fromstring(data, _parser(), base_url=printable(path)).getroottree()  # lxml wants UTF-8
    except etree.XMLSyntaxError as exc:
        raise ModelError(path, f"line {exc.lineno}", f"not well-formed XML ({exc.msg})") from None


def describe(el: etree._Element) -> str:
    """``line N: <tag name="...">`` for error messages (``<tag name="...">`` for an element of a
    document built in memory, such as an expanded xacro file: it has no line of the user's file)."""
    tag = etree.QName(el).localname
    prefix = "pm2e:" if etree.QName(el).namespace == NS else ""
    name = el.get("name")
    label = f'<{prefix}{tag} name="{name}">' if name is not None else f"<{prefix}{tag}>"
    return f"line {el.sourceline}: {label}" if el.sourceline else label


def read_numbers(text: str | None, n: int | tuple[int, int], file: str, where: str, attr: str) -> tuple[float, ...]:
    """The finite numbers of an attribute, ``n`` of them (or ``(least, most)``); an attribute that
    is missing, not numeric (``1_000``, Python's own spelling, is not a number of an XML file
    either), of another length or not finite raises :class:`ModelError` naming ``where``."""
    if text is None:
        raise ModelError(file, where, f"missing attribute '{attr}'")
    shown = text if len(text) <= 60 else f"{text[:60]}..."
    try:
        if "_" in text:
            raise ValueError(text)
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise ModelError(file, where, f"attribute {attr}='{shown}' is not numeric") from None
    least, most = (n, n) if isinstance(n, int) else n
    if not least <= len(values) <= most:
        count = f"{least}" if least == most else f"{least} to {most}"
        raise ModelError(file, where, f"attribute {attr}='{shown}' needs {count} number{'s' if most > 1 else ''}")
    if not all(np.isfinite(values)):
        raise ModelError(file, where, f"attribute {attr}='{shown}' is not finite")
    return values


def _floats(text: str | None, n: int, file: str, el, attr: str, owner=None) -> tuple[float, ...]:
    """``n`` finite numbers from an attribute (:func:`read_numbers`); ``owner`` (e.g. the <joint>
    of an <origin>) is named in the message too."""
    where = describe(el) if owner is None else f"{describe(el)} in <{owner.tag} name=\"{owner.get('name')}\">"
    return read_numbers(text, n, file, where, attr)


def _float(el, attr: str, file: str, required: bool = False) -> float | None:
    text = el.get(attr)
    if text is None:
        if required:
            raise ModelError(file, describe(el), f"missing attribute '{attr}'")
        return None
    return _floats(text, 1, file, el, attr)[0]


def _required(el, attr: str, file: str) -> str:
    value = el.get(attr)
    if value is None or value == "":
        raise ModelError(file, describe(el), f"missing attribute '{attr}'")
    return value


def _check_attributes(el, allowed: set[str], file: str) -> None:
    for attr in el.attrib:
        if etree.QName(attr).localname not in allowed:
            raise ModelError(file, describe(el), f"unknown attribute '{attr}'")


# ----------------------------------------------------------------------------- URDF tree

#: the numeric attributes URDF parsers read, by element, and how many numbers each holds
#: (elements of a <link>, of a <joint> and of a top-level <material>)
URDF_NUMBERS = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "dynamics": {"damping": 1, "friction": 1},
    "safety_controller": {"soft_lower_limit": 1, "soft_upper_limit": 1, "k_position": 1, "k_velocity": 1},
    "calibration": {"rising": 1, "falling": 1},
    "mimic": {"multiplier": 1, "offset": 1},
    "mass": {"value": 1},
    "inertia": {k: 1 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "capsule": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
    "color": {"rgba": 4},
}
#: attributes of a <joint>'s elements that urdfdom requires (all of one tuple, or one of a set)
URDF_REQUIRED = {"limit": ("effort", "velocity"), "safety_controller": ("k_velocity",), "mimic": ("joint",),
                 "dynamics": {"damping", "friction"}}
#: joint types whose <axis> is used (and must not be of zero length)
AXIS_JOINT_TYPES = ("revolute", "continuous", "prismatic", "planar")


def check_urdf_numbers(root: etree._Element, file: str) -> None:
    """Every numeric attribute of the URDF's links, joints and materials is a finite number,
    with as many numbers as URDF wants: checked here, so that an error names the element and
    its line, before Pinocchio (urdfdom) sees the file."""
    for top in root:
        if not isinstance(top.tag, str) or top.tag not in ("link", "joint", "material"):
            continue
        for el in top.iter():
            if not isinstance(el.tag, str):
                continue
            owner = top if el is not top else None
            for attr, n in URDF_NUMBERS.get(el.tag, {}).items():
                if el.get(attr) is not None:
                    _floats(el.get(attr), n, file, el, attr, owner=owner)
            required = URDF_REQUIRED.get(el.tag, ()) if top.tag == "joint" and el.getparent() is top else ()
            if isinstance(required, set) and not any(el.get(a) is not None for a in required):
                raise ModelError(file, f"{describe(el)} in <joint name=\"{top.get('name')}\">",
                                 f"needs {' or '.join(sorted(required))}")
            for attr in required if isinstance(required, tuple) else ():
                if el.get(attr) is None:
                    raise ModelError(file, f"{describe(el)} in <joint name=\"{top.get('name')}\">",
                                     f"missing attribute '{attr}' (URDF requires it)")


def read_urdf_tree(root: etree._Element, file: str) -> UrdfTree:
    """Check the URDF tree: unique links, known parents and children, one parent per link,
    numeric attributes, joint axes and limits."""
    if root.tag != "robot":
        raise ModelError(file, describe(root), "the root element must be <robot>")
    check_urdf_numbers(root, file)
    links = []
    for el in root.findall("link"):
        name = _required(el, "name", file)
        if name in links:
            raise ModelError(file, describe(el), f"link '{name}' is defined twice")
        links.append(name)
    if not links:
        raise ModelError(file, describe(root), "the URDF has no <link>")
    joints: dict[str, UrdfJoint] = {}
    parent_joint: dict[str, str] = {}
    for el in root.findall("joint"):
        name = _required(el, "name", file)
        if name in joints:
            raise ModelError(file, describe(el), f"joint '{name}' is defined twice")
        jtype = _required(el, "type", file)
        if jtype not in URDF_JOINT_TYPES:
            raise ModelError(file, describe(el), f"unknown joint type '{jtype}'")
        parent_el, child_el = el.find("parent"), el.find("child")
        if parent_el is None or child_el is None:
            raise ModelError(file, describe(el), "a joint needs <parent link=...> and <child link=...>")
        parent, child = _required(parent_el, "link", file), _required(child_el, "link", file)
        for role, link in (("parent", parent), ("child", child)):
            if link not in links:
                raise ModelError(file, describe(el), f"{role} link '{link}' does not exist")
        if child in parent_joint:
            raise ModelError(file, f"<link name=\"{child}\">",
                             f"has two parent joints, '{parent_joint[child]}' and '{name}' "
                             "(write a closed loop as a <pm2e:loop>, not as a second parent)")
        limit = el.find("limit")
        lower = upper = None
        if limit is None and jtype in ("revolute", "prismatic"):
            raise ModelError(file, describe(el), f"a {jtype} joint needs a <limit lower=... upper=... effort=... "
                             "velocity=...>")
        if limit is not None and jtype in ("revolute", "prismatic"):
            lower, upper = _float(limit, "lower", file), _float(limit, "upper", file)
            if lower is not None and upper is not None and lower > upper:
                raise ModelError(file, describe(el), f"<limit> lower={lower:g} is above upper={upper:g}")
        axis_el = el.find("axis")
        axis = _floats(axis_el.get("xyz", "1 0 0"), 3, file, axis_el, "xyz") if axis_el is not None else (1.0, 0.0, 0.0)
        if jtype in AXIS_JOINT_TYPES and not np.linalg.norm(axis) > 0:
            raise ModelError(file, describe(el), f"<axis xyz=\"{axis_el.get('xyz')}\"> has zero length: a {jtype} "
                             "joint needs a direction")
        joints[name] = UrdfJoint(name, jtype, parent, child, lower, upper, describe(el), axis)
        parent_joint[child] = name
    roots = [link for link in links if link not in parent_joint]
    if len(roots) != 1:
        raise ModelError(file, describe(root), f"the tree must have exactly one root link, found {roots}")
    # cycles: every link must reach the root
    for link in links:
        seen = set()
        while link in parent_joint:
            if link in seen:
                raise ModelError(file, f"<link name=\"{link}\">", "the joints form a cycle")
            seen.add(link)
            link = joints[parent_joint[link]].parent
    return UrdfTree(root.get("name", ""), tuple(links), joints, roots[0], parent_joint)


# ----------------------------------------------------------------------------- extension


def _pm2e(el) -> str | None:
    q = etree.QName(el)
    return q.localname if q.namespace == NS else None


#: pm2e elements that hold others, and which (every other pm2e element takes no child element)
PM2E_CHILDREN = {"end_effector": ("reference", "measurement"), "pose": ("ee", "joint"), "beam": ("origin",),
                 "compliance": ("origin",), "tendon": ("term",)}


def check_placement(container: etree._Element, file: str) -> None:
    """pm2e elements sit directly in ``container`` (a <robot> or <pm2e:extension>) or in the
    pm2e element that holds them: one anywhere else (inside a <link>, a <joint>, a <pm2e:loop>)
    would be ignored by every parser, so it is an error; so is anything but pm2e elements in a
    sidecar <pm2e:extension>."""
    sidecar = _pm2e(container) == "extension"
    for el in container.iter():
        if not isinstance(el.tag, str) or el is container:
            continue
        parent = el.getparent()
        tag, parent_tag = _pm2e(el), _pm2e(parent)
        if parent is container:
            if sidecar and tag is None:
                raise ModelError(file, describe(el), "only pm2e elements belong in a <pm2e:extension> (the URDF's "
                                 "own elements stay in the URDF it names)")
            continue
        if tag is None and parent_tag is None:
            continue  # URDF content
        if tag is not None and parent_tag is None:
            raise ModelError(file, describe(el), f"a pm2e element inside {describe(parent)} is ignored: put it "
                             f"directly in {describe(container)}")
        allowed = PM2E_CHILDREN.get(parent_tag, ()) if parent.getparent() is container else ()
        if tag is None and allowed:
            continue  # the reader of the holding element names what it holds
        if tag not in allowed:
            holds = f"holds only {', '.join(f'<pm2e:{t}>' for t in allowed)}" if allowed else "takes no child elements"
            raise ModelError(file, describe(el), f"inside {describe(parent)}, which {holds}")


def read_extension(container: etree._Element, file: str) -> Extension:
    """Read every ``pm2e:`` element directly below ``container`` (a <robot> or <pm2e:extension>)."""
    check_placement(container, file)
    planar, home, description = False, None, ""
    end_effectors: list[EndEffector] = []
    loops: list[Loop] = []
    joints: dict[str, JointRole] = {}
    poses: dict[str, NamedPose] = {}
    beams, flexures, compliances, restrictions, couplings, tendons = [], [], [], [], [], []
    seen_mechanism = False
    for el in container:
        if not isinstance(el.tag, str):
            continue
        if el.prefix == "pm2e" and etree.QName(el).namespace != NS:
            raise ModelError(file, describe(el), f"the pm2e prefix is bound to '{etree.QName(el).namespace}'; "
                             f"the pm2e namespace is {NS}")
        tag = _pm2e(el)
        if tag is None:
            continue
        if tag == "mechanism":
            if seen_mechanism:
                raise ModelError(file, describe(el), "only one <pm2e:mechanism> is allowed")
            seen_mechanism = True
            _check_attributes(el, {"planar", "home", "description"}, file)
            planar_text = el.get("planar", "false")
            if planar_text not in ("true", "false"):
                raise ModelError(file, describe(el), f"planar='{planar_text}' must be 'true' or 'false'")
            planar = planar_text == "true"
            home = el.get("home")
            description = el.get("description", "")
        elif tag == "end_effector":
            end_effectors.append(_read_end_effector(el, file))
        elif tag == "loop":
            _check_attributes(el, {"name", "type", "link", "to"}, file)
            kind = el.get("type", "weld")
            if kind not in LOOP_TYPES:
                raise ModelError(file, describe(el), f"loop type '{kind}' is not one of {LOOP_TYPES}")
            loops.append(Loop(_required(el, "name", file), kind, _required(el, "link", file),
                              _required(el, "to", file), describe(el)))
        elif tag == "joint":
            role = _read_joint_role(el, file)
            if role.name in joints:
                raise ModelError(file, describe(el), f"joint '{role.name}' has two <pm2e:joint> entries")
            joints[role.name] = role
        elif tag == "pose":
            pose = _read_pose(el, file)
            if pose.name in poses:
                raise ModelError(file, describe(el), f"pose '{pose.name}' is defined twice")
            poses[pose.name] = pose
        elif tag == "beam":
            beams.append(_read_beam(el, file))
        elif tag == "cross_flexure":
            flexures.append(_read_flexure(el, file))
        elif tag == "compliance":
            compliances.append(_read_compliance(el, file))
        elif tag == "restriction":
            restrictions.append(_read_restriction(el, file))
        elif tag == "coupling":
            couplings.append(_read_coupling(el, file))
        elif tag == "tendon":
            tendons.append(_read_tendon(el, file))
        else:
            raise ModelError(file, describe(el), f"unknown element <pm2e:{tag}>")
    elements = [e.name for e in beams + flexures + compliances]
    dup = {n for n in elements if elements.count(n) > 1}
    if dup:
        raise ModelError(file, None, f"structural element name(s) {sorted(dup)} used twice")
    for kind, names in (("end-effector", [e.name for e in end_effectors]), ("loop", [lp.name for lp in loops]),
                        ("coupling", [c.name for c in couplings]), ("tendon", [t.name for t in tendons])):
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ModelError(file, None, f"{kind} name(s) {sorted(dup)} used twice")
    if home is not None and home not in poses:
        raise ModelError(file, "<pm2e:mechanism>", f"home pose '{home}' is not a named pose")
    return Extension(planar, home, tuple(end_effectors), tuple(loops), joints, poses, description,
                     tuple(beams), tuple(flexures), tuple(compliances), tuple(restrictions), tuple(couplings),
                     tuple(tendons))


def _positive(el, attr: str, file: str) -> float:
    value = _float(el, attr, file, required=True)
    if not value > 0:
        raise ModelError(file, describe(el), f"{attr}={value:g} must be positive")
    return value


def _origin(el, file: str) -> tuple[tuple, tuple]:
    children = [c for c in el if isinstance(c.tag, str)]
    origins = [c for c in children if _pm2e(c) == "origin"]
    for c in children:
        if _pm2e(c) != "origin":
            raise ModelError(file, describe(c), f"only <pm2e:origin> may appear in {describe(el)}")
    if len(origins) > 1:
        raise ModelError(file, describe(el), "give at most one <pm2e:origin>")
    if not origins:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    o = origins[0]
    _check_attributes(o, {"xyz", "rpy"}, file)
    return (_floats(o.get("xyz", "0 0 0"), 3, file, o, "xyz"), _floats(o.get("rpy", "0 0 0"), 3, file, o, "rpy"))


def _moduli(el, file: str) -> tuple[float, float]:
    """E, and G given directly or from Poisson's ratio nu (G = E / (2 + 2 nu))."""
    E = _positive(el, "E", file)
    if (el.get("G") is None) == (el.get("nu") is None):
        raise ModelError(file, describe(el), "give exactly one of G= (shear modulus) or nu= (Poisson's ratio)")
    if el.get("G") is not None:
        return E, _positive(el, "G", file)
    nu = _float(el, "nu", file, required=True)
    if not -1.0 < nu < 0.5:
        raise ModelError(file, describe(el), f"Poisson's ratio nu={nu:g} must lie in (-1, 0.5)")
    return E, E / (2 + 2 * nu)


def _read_beam(el, file: str) -> Beam:
    _check_attributes(el, {"name", "link", "length", "b", "h", "E", "G", "nu", "torsion", "chain"}, file)
    torsion = el.get("torsion", "saint-venant")
    if torsion not in TORSION_RULES:
        raise ModelError(file, describe(el), f"torsion='{torsion}' is not one of {', '.join(TORSION_RULES)}")
    xyz, rpy = _origin(el, file)
    E, G = _moduli(el, file)
    return Beam(_required(el, "name", file), _required(el, "link", file), xyz, rpy, _positive(el, "length", file),
                _positive(el, "b", file), _positive(el, "h", file), E, G, torsion, describe(el), el.get("chain"))


def _read_flexure(el, file: str) -> CrossFlexure:
    _check_attributes(el, {"name", "joint", "w", "t", "L", "E", "G", "nu"}, file)
    E, G = _moduli(el, file)
    w, t = _positive(el, "w", file), _positive(el, "t", file)
    if w / t <= 0.373:
        raise ModelError(file, describe(el), f"w/t = {w / t:g} gives no positive stiffness in Eq. 3.10 (needs > 0.373)")
    return CrossFlexure(_required(el, "name", file), _required(el, "joint", file), w, t, _positive(el, "L", file),
                        E, G, describe(el))


def _read_compliance(el, file: str) -> ComplianceMatrix:
    _check_attributes(el, {"name", "link", "values", "chain"}, file)
    values = _floats(el.get("values"), 36, file, el, "values")
    C = np.array(values).reshape(6, 6)
    if not np.allclose(C, C.T, rtol=1e-9, atol=1e-12 * np.abs(C).max()):
        raise ModelError(file, describe(el), "the compliance matrix is not symmetric")
    eig = np.linalg.eigvalsh(C)
    if not eig.min() > 0:
        raise ModelError(file, describe(el), f"the compliance matrix is not positive definite "
                         f"(smallest eigenvalue {eig.min():.3g})")
    xyz, rpy = _origin(el, file)
    return ComplianceMatrix(_required(el, "name", file), _required(el, "link", file), xyz, rpy, values, describe(el),
                            el.get("chain"))


def _read_restriction(el, file: str) -> Restriction:
    _check_attributes(el, {"chain", "twists"}, file)
    rows = [r for r in _required(el, "twists", file).split(";") if r.strip()]
    twists = tuple(_floats(r, 6, file, el, "twists") for r in rows)
    for t in twists:
        if not np.linalg.norm(t) > 0:
            raise ModelError(file, describe(el), "a twist of restriction is zero")
    return Restriction(_required(el, "chain", file), twists, describe(el))


def resolve_directions(text: str, planar: bool, file: str | None, where: str | None) -> tuple[str, ...]:
    """The axis labels of ``directions="..."`` (``translations``, ``rotations`` or axis names, e.g.
    ``x y`` or ``rz x y``), in the order of the analysis space; an unknown or repeated word raises."""
    from ..labelled import axes_for, is_rotational
    axes = axes_for(planar)
    words = text.replace(",", " ").split()
    if not words:
        raise ModelError(file, where, "directions='' names no direction (give 'translations', 'rotations' or axes "
                         f"among {' '.join(axes)})")
    chosen: list[str] = []
    for w in words:
        if w in DIRECTION_WORDS:
            new = [a for a in axes if is_rotational(a) == (w == "rotations")]
        elif w in axes:
            new = [w]
        else:
            raise ModelError(file, where, f"direction '{w}' is not one of {', '.join(DIRECTION_WORDS + axes)} "
                             f"(the {'planar' if planar else 'spatial'} analysis space is {' '.join(axes)})")
        for a in new:
            if a in chosen:
                raise ModelError(file, where, f"direction '{a}' is given twice in directions='{text}'")
            chosen.append(a)
    return tuple(a for a in axes if a in chosen)


def _read_end_effector(el, file: str) -> EndEffector:
    _check_attributes(el, {"name", "link", "directions"}, file)
    name, link = _required(el, "name", file), _required(el, "link", file)
    reference, reference_world, measurement = (0.0, 0.0, 0.0), None, None
    children = [c for c in el if isinstance(c.tag, str)]
    for child in children:
        if _pm2e(child) not in ("reference", "measurement"):
            raise ModelError(file, describe(child), "only <pm2e:reference> and <pm2e:measurement> may appear in "
                             "<pm2e:end_effector>")
    refs = [c for c in children if _pm2e(c) == "reference"]
    meas = [c for c in children if _pm2e(c) == "measurement"]
    if len(refs) > 1 or len(meas) > 1:
        raise ModelError(file, describe(el), "give at most one <pm2e:reference> and one <pm2e:measurement>")
    if meas:
        _check_attributes(meas[0], {"xyz", "rpy"}, file)
        measurement = (_floats(meas[0].get("xyz", "0 0 0"), 3, file, meas[0], "xyz"),
                       _floats(meas[0].get("rpy", "0 0 0"), 3, file, meas[0], "rpy"))
    if refs:
        ref = refs[0]
        _check_attributes(ref, {"xyz", "world"}, file)
        if (ref.get("xyz") is None) == (ref.get("world") is None):
            raise ModelError(file, describe(ref), "give exactly one of xyz= (on the EE body) or world=")
        if ref.get("xyz") is not None:
            reference = _floats(ref.get("xyz"), 3, file, ref, "xyz")
        else:
            reference_world = _floats(ref.get("world"), 3, file, ref, "world")
    directions = el.get("directions")
    if directions is not None and not directions.split():
        raise ModelError(file, describe(el), "directions='' names no direction")
    return EndEffector(name, link, reference, reference_world, describe(el), measurement, directions)


def _read_joint_role(el, file: str) -> JointRole:
    _check_attributes(el, {"name", "role", "stiffness", "rest", "seed"}, file)
    name = _required(el, "name", file)
    role = el.get("role")
    if role is None:
        raise ModelError(file, describe(el), f"joint has no role (one of {', '.join(ROLES)})")
    if role not in ROLES:
        raise ModelError(file, describe(el), f"role '{role}' is not one of {', '.join(ROLES)}")
    stiffness, rest, seed = _float(el, "stiffness", file), _float(el, "rest", file), _float(el, "seed", file)
    if role in ("zero_stiffness", "locked"):
        if stiffness not in (None, 0.0) or rest is not None:
            raise ModelError(file, describe(el), f"a {role} joint takes no stiffness or rest value")
        stiffness = None
    else:
        # a passive compliant joint may leave its stiffness to a <pm2e:cross_flexure> (checked
        # when the mechanism is built)
        if stiffness is None and role == "actuated":
            raise ModelError(file, describe(el), f"{role} joint needs a stiffness (N/m or N m/rad)")
        if stiffness is not None and stiffness < 0:
            raise ModelError(file, describe(el), f"negative stiffness {stiffness:g}")
        if stiffness == 0:
            raise ModelError(file, describe(el), "stiffness 0: use role=\"zero_stiffness\"")
        if rest is None:
            raise ModelError(file, describe(el), f"{role} joint needs a rest value (m or rad)")
    return JointRole(name, role, stiffness, rest, seed, describe(el))


def _read_coupling(el, file: str) -> Coupling:
    _check_attributes(el, {"name", "joint", "to", "polycoef", "joint_ref", "to_ref"}, file)
    name, joint, to = _required(el, "name", file), _required(el, "joint", file), el.get("to")
    if to == joint:
        raise ModelError(file, describe(el), f"joint '{joint}' is coupled to itself")
    polycoef = _floats(_required(el, "polycoef", file), (1, 5), file, el, "polycoef")
    refs = [_float(el, a, file) for a in ("joint_ref", "to_ref")]
    if to is None and refs[1] is not None:
        raise ModelError(file, describe(el), "to_ref= without to=")
    return Coupling(name, joint, to, polycoef, describe(el), refs[0] or 0.0, refs[1] or 0.0)


def _read_tendon(el, file: str) -> TendonSpring:
    _check_attributes(el, {"name", "stiffness", "rest"}, file)
    name, stiffness = _required(el, "name", file), _positive(el, "stiffness", file)
    terms = []
    for child in el:
        if not isinstance(child.tag, str):
            continue
        if _pm2e(child) != "term":
            raise ModelError(file, describe(child), "a <pm2e:tendon> holds <pm2e:term> elements")
        _check_attributes(child, {"joint", "coef"}, file)
        joint, coef = _required(child, "joint", file), _float(child, "coef", file, required=True)
        if any(joint == j for j, _ in terms):
            raise ModelError(file, describe(child), f"joint '{joint}' is given twice in tendon '{name}'")
        if coef == 0:
            raise ModelError(file, describe(child), "coef=0: the joint is not part of the tendon")
        terms.append((joint, coef))
    if not terms:
        raise ModelError(file, describe(el), "a tendon needs at least one <pm2e:term joint=... coef=...>")
    return TendonSpring(name, tuple(terms), stiffness, _float(el, "rest", file), describe(el))


def write_couplings_and_tendons(root: etree._Element, ext: Extension) -> None:
    """Append ``ext``'s couplings and tendon springs to ``root`` as the pm2e elements
    :func:`read_extension` reads back (``pm2e export``)."""
    def text(v) -> str:
        return "0" if float(v) == 0 else repr(float(v))
    for c in ext.couplings:
        attrs = {"name": c.name, "joint": c.joint, "to": c.to, "polycoef": " ".join(text(v) for v in c.polycoef),
                 "joint_ref": text(c.joint_ref) if c.joint_ref else None,
                 "to_ref": text(c.to_ref) if c.to is not None and c.to_ref else None}
        etree.SubElement(root, f"{{{NS}}}coupling", {k: v for k, v in attrs.items() if v is not None})
    for t in ext.tendons:
        attrs = {"name": t.name, "stiffness": text(t.stiffness)}
        if t.rest is not None:
            attrs["rest"] = text(t.rest)
        el = etree.SubElement(root, f"{{{NS}}}tendon", attrs)
        for joint, coef in t.terms:
            etree.SubElement(el, f"{{{NS}}}term", joint=joint, coef=text(coef))


def _read_pose(el, file: str) -> NamedPose:
    _check_attributes(el, {"name"}, file)
    name = _required(el, "name", file)
    ee, joints = {}, {}
    for child in el:
        if not isinstance(child.tag, str):
            continue
        tag = _pm2e(child)
        if tag == "ee":
            _check_attributes(child, {"name", "xyz", "rpy"}, file)
            ee_name = _required(child, "name", file)
            if ee_name in ee:
                raise ModelError(file, describe(child), f"end-effector '{ee_name}' given twice in pose '{name}'")
            xyz = _floats(child.get("xyz", "0 0 0"), 3, file, child, "xyz")
            rpy = _floats(child.get("rpy", "0 0 0"), 3, file, child, "rpy")
            ee[ee_name] = (xyz, rpy)
        elif tag == "joint":
            _check_attributes(child, {"name", "value"}, file)
            joints[_required(child, "name", file)] = _float(child, "value", file, required=True)
        else:
            raise ModelError(file, describe(child), "a <pm2e:pose> holds <pm2e:ee> and <pm2e:joint> elements")
    return NamedPose(name, ee, joints, describe(el))


# ----------------------------------------------------------------------------- files


@dataclass(frozen=True)
class ModelSource:
    """A model as read from disk: the URDF text and tree, and the extension."""

    urdf_path: str
    urdf_xml: str
    tree: UrdfTree
    extension: Extension
    files: tuple[str, ...]  # the files that were read, for messages
    package_dirs: tuple[str, ...] = ()
    imported: tuple[str, ...] = ()  # for an imported model: what was imported and from where (pm2e info)


def package_dirs_for(path: str) -> list[str]:
    """Directories in which ``package://NAME/...`` is looked up.

    The directory of the file and its parents, ROS_PACKAGE_PATH, and the robots folder of
    example-robot-data (installed as a dependency).
    """
    dirs = []
    here = Path(path).resolve().parent
    dirs += [str(here), str(here.parent)]
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    erd = example_robot_data_dir()
    if erd:
        dirs.append(erd)
    return dirs


@functools.lru_cache(maxsize=None)
def example_robot_data_dir() -> str | None:
    """The ``robots`` folder shipped by the example-robot-data wheel, if installed: where its cmeel
    wheel puts it on the path (a few stat calls), else from the wheel's file list (importlib.metadata
    and the list cost about 50 ms, once)."""
    for entry in sys.path:
        robots = Path(entry or ".") / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if robots.is_dir():
            return str(robots)
    try:
        from importlib.metadata import PackageNotFoundError, files
        for f in files("example-robot-data") or ():
            parts = Path(str(f)).parts
            if "robots" in parts and parts[-1].endswith(".urdf"):
                p = Path(str(f.locate()))
                i = parts.index("robots")
                return str(p.parents[len(parts) - i - 2])
    except (PackageNotFoundError, ImportError):  # pragma: no cover - dependency missing
        return None
    return None


def resolve_package_uri(uri: str, base_file: str) -> str:
    """Resolve ``package://pkg/rel``, an absolute or a relative path (to ``base_file``)."""
    if uri.startswith("package://"):
        rel = uri[len("package://"):]
        for d in package_dirs_for(base_file):
            candidate = Path(d) / rel
            if candidate.is_file():
                return str(candidate)
        raise ModelError(base_file, None, f"cannot find '{uri}' (searched the file's folder, "
                         "ROS_PACKAGE_PATH and example-robot-data)")
    p = Path(uri)
    if not p.is_absolute():
        p = Path(base_file).resolve().parent / p
    return str(p)


def read_model_source(path: str | os.PathLike, extension: str | os.PathLike | None = None) -> ModelSource:
    """Read a model: a URDF with pm2e elements, a sidecar ``<pm2e:extension>``, or a URDF plus sidecar."""
    path = str(path)
    doc = read_xml(path)
    root = doc.getroot()
    files = [path]
    ext_root = None
    if _pm2e(root) == "extension":
        if extension is not None:
            raise ModelError(path, describe(root), "is itself an extension file; pass the URDF instead")
        _check_attributes(root, {"urdf"}, path)
        ext_file, ext_root = path, root
        path = resolve_package_uri(_required(root, "urdf", path), path)
        doc = read_xml(path)
        root = doc.getroot()
        files.insert(0, path)
    elif extension is not None:
        ext_file = str(extension)
        ext_root = read_xml(ext_file).getroot()
        if _pm2e(ext_root) != "extension":
            raise ModelError(ext_file, describe(ext_root), "an extension file's root must be <pm2e:extension>")
        files.append(ext_file)
    tree = read_urdf_tree(root, path)
    ext = read_extension(root, path)
    if ext_root is not None:
        ext = merge_extensions(ext, read_extension(ext_root, ext_file), ext_file)
    xml = etree.tostring(root, encoding="unicode")
    return ModelSource(path, xml, tree, ext, tuple(files), tuple(package_dirs_for(path)))


#: limits given to a ``continuous`` joint when it is built as a revolute (rad): unbounded in practice
CONTINUOUS_LIMIT = 1e6


def pinocchio_urdf(xml: str) -> str:
    """The URDF text Pinocchio builds the model from: ``continuous`` joints become revolute joints
    with limits +-CONTINUOUS_LIMIT rad (Pinocchio would make them unbounded revolutes with two
    coordinates, cos and sin; as revolutes every joint has one coordinate, its angle)."""
    if 'continuous' not in xml:
        return xml
    root = etree.fromstring(xml.encode(), _parser())
    for el in root.findall("joint"):
        if el.get("type") == "continuous":
            el.set("type", "revolute")
            limit = el.find("limit")
            if limit is None:
                limit = etree.SubElement(el, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-CONTINUOUS_LIMIT))
            limit.set("upper", repr(CONTINUOUS_LIMIT))
    return etree.tostring(root, encoding="unicode")


def merge_extensions(base: Extension, extra: Extension, file: str) -> Extension:
    """Add a sidecar's elements to those of the URDF; a name given twice is an error."""
    joints = dict(base.joints)
    for name, role in extra.joints.items():
        if name in joints:
            raise ModelError(file, role.where, f"joint '{name}' already has a role in the URDF")
        joints[name] = role
    poses = dict(base.poses)
    for name, pose in extra.poses.items():
        if name in poses:
            raise ModelError(file, pose.where, f"pose '{name}' is already defined in the URDF")
        poses[name] = pose
    return Extension(
        planar=base.planar or extra.planar,
        home=extra.home or base.home,
        end_effectors=base.end_effectors + extra.end_effectors,
        loops=base.loops + extra.loops,
        joints=joints,
        poses=poses,
        description=extra.description or base.description,
        beams=base.beams + extra.beams,
        flexures=base.flexures + extra.flexures,
        compliances=base.compliances + extra.compliances,
        restrictions=base.restrictions + extra.restrictions,
        couplings=base.couplings + extra.couplings,
        tendons=base.tendons + extra.tendons,
    )
