"""MJCF (MuJoCo) models through Pinocchio's parser, ``pin.buildModelAndConstraintsFromMJCF``.

Pinocchio reads the kinematic tree (bodies, hinge, slide, ball and free joints, their frames,
defaults and angle conventions) and the ``<equality>`` constraints ``connect`` (a ball closure:
the anchor points meet) and ``weld`` (the frames weld). This module writes that tree as the URDF
of a pm2e model, the constraints as its loops, and reads from the MJCF file what Pinocchio's
model does not keep:

- joint ``stiffness`` and ``springref`` (with the defaults classes): a joint spring, role
  ``passive_compliant`` (stiffness, rest = springref);
- ``<actuator>`` elements naming a joint: role ``actuated``; its stiffness is the joint's
  ``stiffness``, or a ``position`` actuator's ``kp`` (a servo whose reference is its current
  position), or comes from ``--joint-stiffness`` / a sidecar;
- a ``site`` as the end-effector reference (``--ee-link SITE`` or a sidecar's
  ``<pm2e:end_effector link="SITE">``; by default the site named ``effector``).

A ball joint becomes three revolutes about the axes of its frame (zero stiffness). Equalities the
package cannot represent (``joint``, ``tendon``, ``flex``, ``distance``) are errors, as are a joint
``ref`` other than 0 (its zero would not be the model as drawn), a nonlinear or negative spring, a
``springdamper``, and an actuator that does not act on a joint of the model. Before Pinocchio reads
the file, its includes are resolved under the model's folder, and its elements and numbers checked
(:mod:`.mjcf_schema`): Pinocchio reads the checked document, never the file itself.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.file_format import CONTINUOUS_LIMIT, EndEffector, Extension, JointRole, Loop, read_numbers, read_xml
from .mjcf_schema import check_mjcf, resolve_includes, where, without_markers
from .tree import add_frame, add_joint, add_link

SUPPORTED_EQUALITIES = ("connect", "weld")
ACTUATORS = ("motor", "position", "velocity", "general", "intvelocity", "damper", "cylinder", "muscle", "adhesion")
DEFAULT_SITE = "effector"


def _defaults(root: etree._Element) -> dict:
    """Class name -> (its <default> element, the parent class name) for MJCF's defaults tree."""
    out = {}

    def walk(el, parent):
        name = el.get("class", "main")
        out[name] = (el, parent)
        for child in el.findall("default"):
            walk(child, name)
    for top in root.findall("default"):
        walk(top, None)
    return out


def joint_attribute(joint: etree._Element, attr: str, defaults: dict) -> str | None:
    """An MJCF joint attribute: its own, else its class's (``class``, or the nearest ``childclass``
    of its bodies, else ``main``) and that class's ancestors'."""
    if joint.get(attr) is not None:
        return joint.get(attr)
    cls = joint.get("class")
    el = joint.getparent()
    while cls is None and el is not None:
        cls = el.get("childclass")
        el = el.getparent()
    cls = cls or "main"
    while cls is not None and cls in defaults:
        el, parent = defaults[cls]
        j = el.find("joint")
        if j is not None and j.get(attr) is not None:
            return j.get(attr)
        cls = parent
    return None


def _number(text: str, file: str, el, attr: str) -> float:
    return read_numbers(text, 1, file, where(el), attr)[0]


def spring(el, defaults: dict, file: str) -> tuple[float, float]:
    """(stiffness, springref) of an MJCF joint: a linear spring, or none (0)."""
    values = read_numbers(joint_attribute(el, "stiffness", defaults) or "0", (1, 3), file, where(el), "stiffness")
    if any(values[1:]):
        raise ModelError(file, where(el), "a nonlinear spring (stiffness with polynomial terms) cannot be represented: "
                         "pm2e-pin's joint springs are linear")
    if values[0] < 0:
        raise ModelError(file, where(el), f"stiffness={values[0]:g} is negative")
    damper = joint_attribute(el, "springdamper", defaults)
    if damper is not None and any(read_numbers(damper, 2, file, where(el), "springdamper")):
        raise ModelError(file, where(el), "springdamper sets the stiffness from the bodies' masses and a time "
                         "constant: give the joint's stiffness instead")
    return values[0], _number(joint_attribute(el, "springref", defaults) or "0", file, el, "springref")


def section_elements(doc: etree._Element, tag: str) -> list[etree._Element]:
    """The elements of every ``<tag>`` section (``<equality>``, ``<actuator>``), comments left out."""
    return [el for section in doc.findall(tag) for el in section if isinstance(el.tag, str)]


def _check_equalities(root: etree._Element, file: str) -> list[etree._Element]:
    out = []
    for el in section_elements(root, "equality"):
        if el.tag not in SUPPORTED_EQUALITIES:
            raise ModelError(file, where(el), f"an MJCF {el.tag} equality cannot be represented: pm2e-pin "
                             "closes loops with connect (a ball closure) and weld equalities only")
        if el.get("active", "true") == "false":
            raise ModelError(file, where(el), "an inactive equality: remove it, or make it active")
        out.append(el)
    return out


def read_mjcf(path: str, planar: bool, ee_link: str | None) -> tuple[etree._Element, Extension, list[str]]:
    """(the URDF tree, the extension, notes on what was imported) of an MJCF file."""
    doc = resolve_includes(read_xml(path).getroot(), path)
    ignored = check_mjcf(doc, path)
    equalities = _check_equalities(doc, path)
    model, connects, welds = pinocchio_mjcf(doc, path)
    worldbody = doc.find("worldbody")
    tops = worldbody.findall("body") if worldbody is not None else []
    if len(tops) > 1:
        raise ModelError(path, where(tops[1]), "Pinocchio's MJCF parser reads only the first body of "
                         "<worldbody>: put the whole mechanism under one body (the base)")
    defaults = _defaults(doc)
    xml_joints = {el.get("name"): el for el in doc.iter("joint") if el.get("name")}
    for el in doc.iter("joint"):
        if el.getparent().tag == "body" and not el.get("name"):
            raise ModelError(path, where(el), "give every joint a name (the pm2e roles refer to it)")
    root = etree.Element("robot", name=doc.get("model", Path(path).stem))
    add_link(root, "world")
    link_of = {0: "world"}
    names = {}
    for jid in range(1, model.njoints):
        names[jid] = _write_joint(root, model, jid, link_of, path)
    bodies = {}
    for f in model.frames:
        if f.type in (pin.BODY, pin.OP_FRAME) and f.name not in ("universe",):
            parent = link_of[f.parentJoint]
            if f.name == parent:
                continue
            add_frame(root, parent, f.name, f.placement)
            bodies[f.name] = f.type
    loops = []
    eq_names = iter([el.get("name") for el in equalities if el.tag == "connect"])
    for k, c in enumerate(connects):
        name = next(eq_names, None) or f"connect{k + 1}"
        loops.append(_closure(root, c, link_of, name, "point" if planar else "ball"))
    eq_names = iter([el.get("name") for el in equalities if el.tag == "weld"])
    for k, c in enumerate(welds):
        loops.append(_closure(root, c, link_of, next(eq_names, None) or f"weld{k + 1}", "planar" if planar else "weld"))
    roles, notes = _roles(doc, model, xml_joints, defaults, path)
    site = ee_link or DEFAULT_SITE
    ees = ()
    if ee_link is None and site in bodies:
        ees = (EndEffector(site, site, where=f"site '{site}' (the default end-effector site)"),)
    notes.insert(0, f"MJCF through Pinocchio's parser: {Path(path).name}: {model.njoints - 1} joint(s), "
                 f"{len(connects)} connect and {len(welds)} weld equalities as closures")
    return root, Extension(planar=planar, end_effectors=ees, loops=tuple(loops), joints=roles), notes + ignored


def pinocchio_mjcf(doc: etree._Element, path: str):
    """(model, connects, welds) of the checked document, as Pinocchio's parser reads it (from a
    temporary copy: the includes resolved, and a name Pinocchio can take whatever the user's is)."""
    with tempfile.TemporaryDirectory(prefix="pm2e-mjcf-") as folder:
        copy = os.path.join(folder, "model.xml")
        with open(copy, "wb") as f:
            f.write(without_markers(doc))
        try:
            return pin.buildModelAndConstraintsFromMJCF(copy)
        except (RuntimeError, ValueError) as exc:
            said = str(exc).split("message:")[-1].replace(copy, Path(path).name)
            raise ModelError(path, None, f"Pinocchio cannot read the MJCF file: {said.strip()}") from None


def _write_joint(root, model: pin.Model, jid: int, link_of: dict, path: str) -> str:
    """The URDF joint(s) of Pinocchio joint ``jid``; its child link is named after the joint."""
    name, parent = model.names[jid], link_of[model.parents[jid]]
    short = model.joints[jid].shortname()
    M = model.jointPlacements[jid]
    child = f"{name}__link"
    add_link(root, child)
    link_of[jid] = child
    i = model.idx_qs[jid]
    axes = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}
    if short == "JointModelFreeFlyer":  # the body's pose is its coordinates in qpos0 (MuJoCo's convention)
        q0 = model.referenceConfigurations["qpos0"] if "qpos0" in model.referenceConfigurations else pin.neutral(model)
        add_joint(root, name, "floating", parent, child, M * pin.XYZQUATToSE3(q0[i:i + 7]))
    elif short.startswith("JointModelR") and short[-1] in axes or short == "JointModelRevoluteUnaligned":
        axis = axes[short[-1]] if short[-1] in axes else tuple(model.joints[jid].extract().axis)
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if np.isfinite(lo) and np.isfinite(hi):
            add_joint(root, name, "revolute", parent, child, M, axis, (lo, hi))
        else:
            add_joint(root, name, "continuous", parent, child, M, axis)
    elif short.startswith("JointModelP") and (short[-1] in axes or short == "JointModelPrismaticUnaligned"):
        axis = axes[short[-1]] if short[-1] in axes else tuple(model.joints[jid].extract().axis)
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        limits = (lo, hi) if np.isfinite(lo) and np.isfinite(hi) else (-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT)
        add_joint(root, name, "prismatic", parent, child, M, axis, limits)
    elif short == "JointModelSpherical":  # a ball joint: three revolutes about the axes of its frame
        prev = parent
        for k, a in enumerate("xyz"):
            link = child if a == "z" else f"{name}__{a}"
            if a != "z":
                add_link(root, link)
            add_joint(root, f"{name}_{a}" if a != "z" else name, "continuous", prev, link, M if k == 0 else None,
                      np.eye(3)[k])
            prev = link
    else:
        raise ModelError(path, f"joint '{name}'", f"Pinocchio joint type {short} is not supported (hinge, slide, "
                         "ball and free joints are)")
    return name


def _closure(root, c, link_of: dict, name: str, kind: str) -> Loop:
    a = add_frame(root, link_of[c.joint1_id], f"{name}__a", c.joint1_placement)
    b = add_frame(root, link_of[c.joint2_id], f"{name}__b", c.joint2_placement)
    return Loop(name, kind, a, b, f"<equality> '{name}'")


def _roles(doc, model: pin.Model, xml_joints: dict, defaults: dict, path: str) -> tuple[dict, list[str]]:
    """The joint roles MJCF states: springs from stiffness/springref, actuated joints from <actuator>."""
    actuated = {el.get("joint"): el for el in actuators(doc, xml_joints, path)}
    roles, springs = {}, []
    for jid in range(1, model.njoints):
        name = model.names[jid]
        short = model.joints[jid].shortname()
        if short in ("JointModelFreeFlyer",):
            continue
        el = xml_joints.get(name)
        if short == "JointModelSpherical":
            for a in "xyz":
                joint = name if a == "z" else f"{name}_{a}"
                roles[joint] = JointRole(joint, "zero_stiffness", where=f"ball joint '{name}'")
            if el is not None and spring(el, defaults, path)[0]:
                raise ModelError(path, where(el), "a ball joint with stiffness: not supported")
            continue
        at = where(el) if el is not None else f"joint '{name}'"
        ref = joint_attribute(el, "ref", defaults) if el is not None else None
        if ref is not None and _number(ref, path, el, "ref") != 0:
            raise ModelError(path, at, f"ref={ref}: a joint reference other than 0 is not supported")
        k, rest = spring(el, defaults, path) if el is not None else (0.0, 0.0)
        if name in actuated:
            act = actuated[name]
            if k == 0 and act.tag == "position":
                k, rest = _number(act.get("kp", "1"), path, act, "kp"), None
            roles[name] = JointRole(name, "actuated", k if k > 0 else None, rest if k > 0 else None, None,
                                    f"{Path(path).name}: {where(act)}")
            springs.append(f"{name} (actuated{f', k = {k:g}' if k > 0 else ', no stiffness'})")
        elif k > 0:
            roles[name] = JointRole(name, "passive_compliant", k, rest, None, f"{Path(path).name}: {at}")
            springs.append(f"{name} (spring, k = {k:g}, springref {rest:g})")
        else:
            roles[name] = JointRole(name, "zero_stiffness", where=f"{Path(path).name}: {at}")
    notes = [f"roles from joint stiffness/springref and <actuator>: {', '.join(springs) or 'no springs'}; "
             "the other joints of zero stiffness"]
    return roles, notes


#: an actuator's transmissions other than a joint
TRANSMISSIONS = ("tendon", "site", "body", "jointinparent", "cranksite", "slidersite", "refsite")


def actuators(doc: etree._Element, joints: dict, path: str) -> list[etree._Element]:
    """The ``<actuator>`` elements, each acting on a named joint of the model (an unknown element,
    another transmission or an unknown joint is an error naming the actuator)."""
    out = section_elements(doc, "actuator")
    for el in out:
        if el.tag not in ACTUATORS:
            raise ModelError(path, where(el), f"<{el.tag}> is not an MJCF actuator that pm2e-pin reads "
                             f"({', '.join(ACTUATORS)})")
        other = next((a for a in TRANSMISSIONS if el.get(a) is not None), None)
        if other is not None or el.get("joint") is None:
            raise ModelError(path, where(el), f"an actuator {f'on a {other}' if other else 'without joint='}: "
                             "pm2e-pin reads actuators that act on a joint")
        if el.get("joint") not in joints:
            raise ModelError(path, where(el), f"acts on joint '{el.get('joint')}', which the model does not have")
    return out
