"""The URDF tree of a model file: safe XML reading, the numbers of its attributes, the checked tree
of links and joints, and the text Pinocchio builds its model from.

The parser is lxml with entity resolution and network access off, and a bound on the file size.
Errors name the file, the element and its line (:func:`describe`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from lxml import etree

from ..errors import ModelError, printable
from ..files import read_bytes
from .extension import NS

MOVABLE_TYPES = ("revolute", "continuous", "prismatic", "floating", "planar")
URDF_JOINT_TYPES = MOVABLE_TYPES + ("fixed",)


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


def read_floats(text: str | None, n: int, file: str, el, attr: str, owner=None) -> tuple[float, ...]:
    """``n`` finite numbers from an attribute (:func:`read_numbers`); ``owner`` (e.g. the <joint>
    of an <origin>) is named in the message too."""
    where = describe(el) if owner is None else f"{describe(el)} in <{owner.tag} name=\"{owner.get('name')}\">"
    return read_numbers(text, n, file, where, attr)


def read_float(el, attr: str, file: str, required: bool = False) -> float | None:
    text = el.get(attr)
    if text is None:
        if required:
            raise ModelError(file, describe(el), f"missing attribute '{attr}'")
        return None
    return read_floats(text, 1, file, el, attr)[0]


def required_attribute(el, attr: str, file: str) -> str:
    value = el.get(attr)
    if value is None or value == "":
        raise ModelError(file, describe(el), f"missing attribute '{attr}'")
    return value


def check_attributes(el, allowed: set[str], file: str) -> None:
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
                    read_floats(el.get(attr), n, file, el, attr, owner=owner)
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
        name = required_attribute(el, "name", file)
        if name in links:
            raise ModelError(file, describe(el), f"link '{name}' is defined twice")
        links.append(name)
    if not links:
        raise ModelError(file, describe(root), "the URDF has no <link>")
    joints: dict[str, UrdfJoint] = {}
    parent_joint: dict[str, str] = {}
    for el in root.findall("joint"):
        name = required_attribute(el, "name", file)
        if name in joints:
            raise ModelError(file, describe(el), f"joint '{name}' is defined twice")
        jtype = required_attribute(el, "type", file)
        if jtype not in URDF_JOINT_TYPES:
            raise ModelError(file, describe(el), f"unknown joint type '{jtype}'")
        parent_el, child_el = el.find("parent"), el.find("child")
        if parent_el is None or child_el is None:
            raise ModelError(file, describe(el), "a joint needs <parent link=...> and <child link=...>")
        parent, child = required_attribute(parent_el, "link", file), required_attribute(child_el, "link", file)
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
            lower, upper = read_float(limit, "lower", file), read_float(limit, "upper", file)
            if lower is not None and upper is not None and lower > upper:
                raise ModelError(file, describe(el), f"<limit> lower={lower:g} is above upper={upper:g}")
        axis_el = el.find("axis")
        axis = (read_floats(axis_el.get("xyz", "1 0 0"), 3, file, axis_el, "xyz") if axis_el is not None
                else (1.0, 0.0, 0.0))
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
