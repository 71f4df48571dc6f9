"""What MuJoCo's compiler makes of an element's attributes: the ``<compiler>`` settings, the default
classes, and poses (positions and the five ways of writing an orientation).

MuJoCo's rules (its XML reference; each checked against ``mujoco`` in tests/formats/test_mjcf.py):

- ``<compiler angle="degree|radian" eulerseq="xyz" autolimits="true">``: angles are in degrees
  unless ``angle="radian"`` (euler angles, the angle of ``axisangle``, a hinge's ``range``, ``ref``
  and ``springref``, a ball's ``range``; never a quaternion or a keyframe, which are radians);
  ``eulerseq`` names the axes of ``euler``, lower case about the rotating axes (intrinsic), upper
  case about the fixed ones (extrinsic); several ``<compiler>`` elements add up, the last one's
  attribute counts;
- default classes: the top ``<default>`` is class ``main``, a nested one inherits from the one it
  is in; an element takes its own attribute, else its class's (its ``class=``, else the
  ``childclass`` of the nearest body or frame around it, else ``main``), else that class's parent's,
  and so on. An orientation counts as one attribute: the element's own, else the nearest class's
  that gives one (whichever of the five it uses);
- an orientation is exactly one of ``quat`` (w x y z, normalised), ``axisangle``, ``euler``,
  ``xyaxes`` (x, then y made orthogonal to it) and ``zaxis`` (the smallest rotation taking z to it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.urdf import read_numbers
from .mjcf_schema import ORIENTATIONS, where

#: MuJoCo's actuator elements: each sets the one actuator default of its class (in a <default>)
ACTUATORS = ("motor", "position", "velocity", "general", "intvelocity", "damper", "cylinder", "muscle", "adhesion")
#: MuJoCo's compiler takes a ``zaxis`` (or ``fromto``) direction within this sine of +-z as +-z
#: (measured against ``mujoco`` 4.2: ``|z x v| < 1e-7`` gives the identity or the half turn about x)
PARALLEL = 1e-7
AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


@dataclass(frozen=True)
class Compiler:
    degrees: bool = True  # angle="degree", MuJoCo's default
    eulerseq: str = "xyz"
    autolimits: bool = True

    @property
    def angle(self) -> float:
        """Radians per unit of an angle in the file."""
        return np.pi / 180 if self.degrees else 1.0


def read_compiler(doc: etree._Element, path: str) -> Compiler:
    """The settings of every ``<compiler>`` element, the last one's attribute counting."""
    values = {"angle": "degree", "eulerseq": "xyz", "autolimits": "true"}
    for el in doc.findall("compiler"):
        values.update({k: el.get(k) for k in values if el.get(k) is not None})
        if el.get("alignfree") == "true":
            raise ModelError(path, where(el), "alignfree='true' moves the frames of free bodies to their inertia: "
                             "not supported (the analysis takes the bodies' frames as written)")
        for attr, allowed in (("angle", ("degree", "radian")), ("autolimits", ("true", "false"))):
            if el.get(attr) is not None and el.get(attr) not in allowed:
                raise ModelError(path, where(el), f"{attr}='{el.get(attr)}' is not {' or '.join(allowed)}")
        seq = el.get("eulerseq")
        if seq is not None and (len(seq) != 3 or any(c not in "xyzXYZ" for c in seq)):
            raise ModelError(path, where(el), f"eulerseq='{seq}' is not three of x y z X Y Z")
    return Compiler(values["angle"] == "degree", values["eulerseq"], values["autolimits"] == "true")


class Defaults:
    """MuJoCo's default classes of a document (module docstring)."""

    def __init__(self, doc: etree._Element):
        self._classes: dict[str, tuple[list, str | None]] = {}

        def walk(el, parent):
            name = el.get("class", "main")
            elements, _ = self._classes.get(name, ([], parent))
            self._classes[name] = (elements + [el], parent)
            for child in el.findall("default"):
                walk(child, name)
        for top in doc.findall("default"):
            walk(top, None)

    @staticmethod
    def class_of(el: etree._Element) -> str:
        if el.get("class") is not None:
            return el.get("class")
        for node in el.iterancestors():
            if node.get("childclass") is not None:
                return node.get("childclass")
        return "main"

    def _levels(self, el: etree._Element, tag: str) -> list[etree._Element]:
        """The ``<tag>`` defaults that apply to ``el``, nearest first."""
        out, cls = [], self.class_of(el)
        while cls is not None and cls in self._classes:
            elements, parent = self._classes[cls]
            out += [d for default in reversed(elements) for d in reversed(default.findall(tag))]
            cls = parent
        return out

    def get(self, el: etree._Element, attr: str, tag: str | None = None) -> str | None:
        """``el``'s attribute, or its defaults' (those of ``<tag>``, default ``el``'s own tag)."""
        if el.get(attr) is not None:
            return el.get(attr)
        return next((d.get(attr) for d in self._levels(el, tag or el.tag) if d.get(attr) is not None), None)

    def orientation(self, el: etree._Element, tag: str | None = None) -> etree._Element | None:
        """The element that gives ``el``'s orientation: itself, a default, or None (no rotation)."""
        for d in [el] + self._levels(el, tag or el.tag):
            if any(d.get(a) is not None for a in ORIENTATIONS):
                return d
        return None

    def actuator_levels(self, el: etree._Element) -> list[etree._Element]:
        """The actuator defaults of ``el``'s class and its parents, outermost first (as MuJoCo applies
        them, each shortcut element setting the class's one actuator default)."""
        out, cls = [], self.class_of(el)
        while cls is not None and cls in self._classes:
            elements, parent = self._classes[cls]
            out = [d for default in elements for d in default if isinstance(d.tag, str) and d.tag in ACTUATORS] + out
            cls = parent
        return out


def number(text: str, el: etree._Element, attr: str, path: str) -> float:
    return read_numbers(text, 1, path, where(el), attr)[0]


def numbers(text: str, n, el: etree._Element, attr: str, path: str) -> np.ndarray:
    return np.array(read_numbers(text, n, path, where(el), attr))


def axis_rotation(axis, angle: float) -> np.ndarray:
    """The rotation by ``angle`` about ``axis`` (any length but zero)."""
    axis = np.asarray(axis, dtype=float)
    return pin.exp3(axis / np.linalg.norm(axis) * angle)


def quaternion_rotation(quat) -> np.ndarray:
    """The rotation of a quaternion ``w x y z`` (normalised first, as MuJoCo does)."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def z_to(vector) -> np.ndarray:
    """MuJoCo's ``zaxis``: the smallest rotation taking z to ``vector`` (the identity if ``vector`` is
    within :data:`PARALLEL` of z, a half turn about x if within it of -z, as MuJoCo)."""
    v = np.asarray(vector, dtype=float) / np.linalg.norm(vector)
    axis = np.cross([0.0, 0.0, 1.0], v)
    s = np.linalg.norm(axis)
    if s < PARALLEL:
        return np.eye(3) if v[2] >= 0 else np.diag([1.0, -1.0, -1.0])
    return axis_rotation(axis, np.arctan2(s, v[2]))


def euler_rotation(angles, seq: str) -> np.ndarray:
    R = np.eye(3)
    for angle, c in zip(angles, seq):
        step = axis_rotation(AXES[c.lower()], angle)
        R = R @ step if c.islower() else step @ R
    return R


def xy_rotation(values) -> np.ndarray:
    x = np.asarray(values[:3], dtype=float)
    x = x / np.linalg.norm(x)
    y = np.asarray(values[3:], dtype=float)
    y = y - x * (x @ y)
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def rotation(el: etree._Element | None, compiler: Compiler, path: str) -> np.ndarray:
    """The rotation an element's orientation attribute gives (the identity if it has none)."""
    if el is None:
        return np.eye(3)
    if el.get("quat") is not None:
        return quaternion_rotation(numbers(el.get("quat"), 4, el, "quat", path))
    if el.get("axisangle") is not None:
        values = numbers(el.get("axisangle"), 4, el, "axisangle", path)
        return axis_rotation(values[:3], values[3] * compiler.angle)
    if el.get("euler") is not None:
        return euler_rotation(numbers(el.get("euler"), 3, el, "euler", path) * compiler.angle, compiler.eulerseq)
    if el.get("xyaxes") is not None:
        return xy_rotation(numbers(el.get("xyaxes"), 6, el, "xyaxes", path))
    if el.get("zaxis") is not None:
        return z_to(numbers(el.get("zaxis"), 3, el, "zaxis", path))
    return np.eye(3)


def pose(el: etree._Element, compiler: Compiler, path: str, defaults: Defaults | None = None) -> pin.SE3:
    """An element's placement in its parent's frame: ``pos`` and orientation (with their defaults if
    ``defaults`` is given: a site's; a body or a frame takes none)."""
    pos = defaults.get(el, "pos") if defaults is not None else el.get("pos")
    origin = numbers(pos, 3, el, "pos", path) if pos is not None else np.zeros(3)
    given = defaults.orientation(el) if defaults is not None else el
    return pin.SE3(rotation(given, compiler, path), origin)
