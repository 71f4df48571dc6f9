"""What of an MJCF file the importer reads, ignores and refuses, its numbers, and its includes.

MuJoCo's own rules are the reference (its XML reference, and what ``mujoco.MjModel`` accepts):

- ``<include file="...">`` is replaced by the children of the included file's root, recursively;
  every file name is relative to the main model's folder and must stay inside it (an absolute
  path, ``..`` out of the folder or a link pointing out is refused, as is a missing file, a file
  included twice, and more than :data:`MAX_INCLUDES` files);
- every number the importer reads (:data:`NUMBERS`: positions, orientations, axes,
  ranges, stiffness, masses, anchors...) is a finite number, as many as MuJoCo wants; a zero
  quaternion, an axis or ``zaxis`` too small to have a direction, ``xyaxes`` that do not span a
  plane and two orientations of one element are refused, as MuJoCo refuses them;
- the sections and elements that make the mechanism (bodies, frames, joints, sites, the defaults,
  equalities, fixed tendons, actuators, keyframes) are read; those that cannot change it at a
  static pose (:data:`IGNORED`: rendering, assets, sensors, contacts, simulation options) are
  ignored, and the import's notes say so; those that change it and cannot be represented
  (:data:`REFUSED`: plugins, deformable bodies, ``<composite>``, ``<flexcomp>``, ``<replicate>``,
  ``<attach>``) and any element MuJoCo does not know are errors that name the element and its line
  (and the included file it comes from).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from lxml import etree

from ..errors import ModelError
from ..model.urdf import describe, read_numbers, read_xml

#: files one model may include (MuJoCo includes each file once)
MAX_INCLUDES = 64
#: the marker of the elements an include brought in (where they come from, for messages)
INCLUDED = "{https://pm2e-pin.github.io/ns/mjcf-include}file"

#: sections of <mujoco> the importer reads
READ = ("compiler", "default", "worldbody", "equality", "actuator", "tendon", "keyframe")
#: sections that cannot change the mechanism at a static pose: why they are ignored
IGNORED = {"option": "simulation settings (gravity is given with --gravity)", "size": "memory sizes",
           "visual": "rendering", "statistic": "rendering", "asset": "meshes, textures and materials",
           "custom": "user data", "sensor": "sensors",
           "contact": "contact pairs and exclusions (no contact is analysed)"}
#: elements that change the mechanism and cannot be represented: why
REFUSED = {"extension": "a plugin may add forces and elements", "plugin": "a plugin may add forces and elements",
           "deformable": "flexes are deformable bodies", "composite": "it makes bodies, joints and tendons of its own",
           "flexcomp": "it makes a deformable body", "replicate": "pm2e-pin does not expand a <replicate>",
           "attach": "pm2e-pin does not attach other models"}
#: what a body (or <worldbody>, or a <frame> in them) holds
BODY_CHILDREN = ("body", "frame", "joint", "freejoint", "geom", "site", "camera", "light", "inertial")
#: what the elements of the other sections read hold
CHILDREN = {"tendon": ("fixed", "spatial"), "fixed": ("joint",), "spatial": ("site", "geom", "pulley"),
            "keyframe": ("key",)}
#: what a <default> holds (MuJoCo's defaults of each element)
DEFAULT_CHILDREN = ("default", "joint", "geom", "site", "camera", "light", "mesh", "material", "equality", "tendon",
                    "pair", "general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder",
                    "muscle", "adhesion", "texture", "hfield", "flex")
#: the numeric attributes read from the mechanism's sections: (least, most) numbers, as MuJoCo has them
NUMBERS = {"pos": (3, 3), "quat": (4, 4), "axisangle": (4, 4), "xyaxes": (6, 6), "zaxis": (3, 3), "euler": (3, 3),
           "axis": (3, 3), "fromto": (6, 6), "size": (1, 3), "range": (2, 2), "ctrlrange": (2, 2),
           "forcerange": (2, 2), "actuatorfrcrange": (2, 2), "stiffness": (1, 3), "springref": (1, 1),
           "ref": (1, 1), "damping": (1, 3), "armature": (1, 1), "frictionloss": (1, 1), "springdamper": (2, 2),
           "mass": (1, 1), "density": (1, 1), "diaginertia": (3, 3), "fullinertia": (6, 6), "anchor": (3, 3),
           "relpose": (7, 7), "torquescale": (1, 1), "kp": (1, 1), "kv": (1, 1), "gear": (1, 6),
           "polycoef": (1, 5), "coef": (1, 1), "gainprm": (1, 10), "biasprm": (1, 10), "springlength": (1, 2),
           "area": (1, 1), "diameter": (1, 1), "bias": (1, 3)}
ORIENTATIONS = ("quat", "axisangle", "xyaxes", "zaxis", "euler")
TINY = 1e-15  # MuJoCo's mjMINVAL: a vector shorter than this has no direction


def where(el: etree._Element) -> str:
    """``line N: <tag name="...">``, after the included file it comes from if any."""
    for node in (el, *el.iterancestors()):
        if node.get(INCLUDED) is not None:
            return f"{node.get(INCLUDED)}: {describe(el)}"
    return describe(el)


def resolve_includes(doc: etree._Element, path: str) -> etree._Element:
    """``doc`` with every ``<include>`` replaced by the children of the file it names (module
    docstring: MuJoCo's rules, the model's folder only)."""
    folder = Path(os.path.realpath(os.path.dirname(os.path.abspath(path))))
    seen = {Path(os.path.realpath(path))}
    pending = list(doc.iter("include"))
    while pending:
        el = pending.pop(0)
        name = el.get("file")
        if not name:
            raise ModelError(path, where(el), "an <include> needs file=")
        target = Path(os.path.realpath(folder / name))
        if os.path.isabs(name) or not target.is_relative_to(folder):
            raise ModelError(path, where(el), f"includes '{name}', outside the model's folder {folder}: includes are "
                             "resolved under the model's folder only")
        if target in seen:
            raise ModelError(path, where(el), f"'{name}' is already included (MuJoCo includes a file once)")
        if len(seen) > MAX_INCLUDES:
            raise ModelError(path, where(el), f"more than {MAX_INCLUDES} included files")
        seen.add(target)
        if not target.is_file():
            raise ModelError(path, where(el), f"the included file '{name}' does not exist (or is not a file)")
        included = read_xml(str(target)).getroot()
        if included.tag != "mujoco":
            raise ModelError(str(target), describe(included), "an included MJCF file's root must be <mujoco>")
        parent, at = el.getparent(), el.getparent().index(el)
        parent.remove(el)
        children = [c for c in included if isinstance(c.tag, str)]
        for k, child in enumerate(children):
            child.set(INCLUDED, name)
            parent.insert(at + k, child)
        pending += [inc for child in children for inc in child.iter("include")]
    return doc


def check_mjcf(doc: etree._Element, path: str) -> list[str]:
    """Check the sections and elements of an MJCF document (includes resolved) and every number of
    its mechanism's sections; returns a note naming the ignored sections (empty if none)."""
    ignored = []
    for section in doc:
        if not isinstance(section.tag, str):
            continue
        tag = section.tag
        if tag in REFUSED:
            raise ModelError(path, where(section), f"not supported: {REFUSED[tag]}")
        if tag in IGNORED:
            ignored.append(f"<{tag}> ({IGNORED[tag]})")
        elif tag not in READ:
            raise ModelError(path, where(section), "unknown MJCF element (MuJoCo refuses it too)")
        else:
            _check_section(section, path)
    classes = {el.get("class", "main") for el in doc.iter("default")}
    for el in doc.iter():
        for attr in ("class", "childclass"):
            if isinstance(el.tag, str) and el.get(attr) is not None and el.get(attr) not in classes \
                    and el.tag != "default":
                raise ModelError(path, where(el), f"{attr}='{el.get(attr)}' is not a <default> class of the model")
    return [f"MJCF sections not part of the analysis, ignored: {', '.join(dict.fromkeys(ignored))}"] if ignored else []


def _check_section(section: etree._Element, path: str) -> None:
    for el in section.iter():
        if not isinstance(el.tag, str):
            continue
        parent = el.getparent()
        if el is not section and parent.tag in ("worldbody", "body", "frame"):
            if el.tag in REFUSED:
                raise ModelError(path, where(el), f"not supported: {REFUSED[el.tag]}")
            if el.tag not in BODY_CHILDREN:
                raise ModelError(path, where(el), "unknown MJCF element in a body (MuJoCo refuses it too)")
        if el is not section and parent.tag == "default" and el.tag not in DEFAULT_CHILDREN:
            raise ModelError(path, where(el), "unknown MJCF element in a <default> (MuJoCo refuses it too)")
        if section.tag != "default" and parent is not None and parent.tag in CHILDREN and \
                el.tag not in CHILDREN[parent.tag]:
            raise ModelError(path, where(el), f"unknown MJCF element in a <{parent.tag}> (MuJoCo refuses it too)")
        check_numbers(el, path)


def check_numbers(el: etree._Element, path: str) -> None:
    """Every numeric attribute of ``el`` (:data:`NUMBERS`) finite and of MuJoCo's length; its
    orientation and axis with a direction, as MuJoCo wants them."""
    values = {attr: read_numbers(el.get(attr), n, path, where(el), attr) for attr, n in NUMBERS.items()
              if el.get(attr) is not None}
    given = [a for a in ORIENTATIONS if a in values]
    if len(given) > 1:
        raise ModelError(path, where(el), f"two orientations ({' and '.join(given)}): MuJoCo takes one")
    problem = orientation_problem(values)
    if problem:
        raise ModelError(path, where(el), problem)
    if el.tag == "joint" and "axis" in values and not np.linalg.norm(values["axis"]) >= TINY:
        raise ModelError(path, where(el), f"axis='{el.get('axis')}' has no direction (zero length)")


def orientation_problem(values: dict) -> str | None:
    """What MuJoCo refuses in an element's orientation, or None."""
    if "quat" in values and not np.linalg.norm(values["quat"]) > 0:
        return f"quat='{' '.join(f'{v:g}' for v in values['quat'])}': a zero quaternion is no rotation"
    if "axisangle" in values and not np.linalg.norm(values["axisangle"][:3]) >= TINY:
        return "axisangle: its axis has no direction (zero length)"
    if "zaxis" in values and not np.linalg.norm(values["zaxis"]) >= TINY:
        return "zaxis has no direction (zero length)"
    if "xyaxes" in values:
        x, y = np.array(values["xyaxes"][:3]), np.array(values["xyaxes"][3:])
        if not np.linalg.norm(x) >= TINY or not np.linalg.norm(np.cross(x, y)) >= TINY * np.linalg.norm(x):
            return "xyaxes: the two axes do not span a plane (one is zero, or they are parallel)"
    return None
