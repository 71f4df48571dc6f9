"""A model's parameters by name, and a new mechanism with some of them changed (``--set``, ``--vary``).

The parameters of a model, named ``ELEMENT.FIELD``:

- ``JOINT.stiffness`` (N m/rad or N/m) and ``JOINT.rest`` (rad or m) of every joint with a spring
  (an actuated or passive compliant role; a joint realised by a cross flexure takes its stiffness
  from the flexure, Eq. 3.10: change the flexure instead);
- ``JOINT.origin.x``, ``.y``, ``.z`` (m), ``.roll``, ``.pitch``, ``.yaw`` (rad): the URDF
  ``<origin>`` of any joint, fixed ones included (link lengths, base radii: dimensional synthesis);
- ``BEAM.E``, ``BEAM.G`` (Pa), ``BEAM.b``, ``BEAM.h``, ``BEAM.length`` (m) of a ``<pm2e:beam>``
  (material and section, Eq. 3.12);
- ``FLEXURE.E``, ``FLEXURE.G`` (Pa), ``FLEXURE.w``, ``FLEXURE.t``, ``FLEXURE.L`` (m) of a
  ``<pm2e:cross_flexure>`` (Eqs. 3.10, 3.13: its joint's stiffness follows).

A name may be a shell pattern, ``leg*_r1.stiffness``, that sets every parameter it matches to the
value (the legs of a symmetric mechanism together). An unknown name is an error that lists the
close matches. The changed model goes through the same checks as a model read from a file
(:func:`pm2e_pin.model.mechanism.mechanism_from_source`), so that no impossible design is analysed.
"""
from __future__ import annotations

import difflib
import fnmatch
from dataclasses import dataclass, replace

import numpy as np
from lxml import etree

from ..errors import ModelError
from .file_format import ModelSource
from .urdf import read_urdf_tree
from .mechanism import Mechanism, mechanism_from_source

ORIGIN = ("x", "y", "z", "roll", "pitch", "yaw")
BEAM_FIELDS = {"E": "Pa", "G": "Pa", "b": "m", "h": "m", "length": "m"}
FLEXURE_FIELDS = {"E": "Pa", "G": "Pa", "w": "m", "t": "m", "L": "m"}
POSITIVE = {"stiffness", "E", "G", "b", "h", "length", "w", "t", "L"}


class ParameterError(ModelError):
    """A parameter name is unknown or its value is not allowed."""


@dataclass(frozen=True)
class Parameter:
    """One named parameter of a model: its value as read (None: not set, e.g. a rest value left to
    the pose), unit and where it is defined."""

    name: str
    kind: str  # "stiffness", "rest", "origin", "beam", "flexure"
    unit: str
    value: float | None
    where: str


def _roles(source: ModelSource, joint_stiffness: dict | None) -> dict:
    """Joint name -> its role, as the mechanism would give it (the command line's roles first)."""
    roles = dict(source.extension.joints)
    for name, role in (joint_stiffness or {}).items():
        if name != "*":
            roles[name] = role
    return roles


def _urdf_joints(source: ModelSource):
    root = etree.fromstring(source.urdf_xml.encode())
    return root, {el.get("name"): el for el in root.findall("joint")}


def _origin_values(el) -> tuple:
    o = el.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    return tuple(xyz + rpy)


def parameters(source: ModelSource, joint_stiffness: dict | None = None) -> dict:
    """Every parameter of the model by name (module docstring), in file order."""
    out: dict[str, Parameter] = {}
    flexed = {fl.joint: fl.name for fl in source.extension.flexures}

    def add(p: Parameter):
        if p.name in out:
            raise ParameterError(" + ".join(source.files), p.where, f"parameter '{p.name}' is ambiguous (also "
                                 f"{out[p.name].where}): rename one of the two elements")
        out[p.name] = p

    _, joints = _urdf_joints(source)
    roles = _roles(source, joint_stiffness)
    for name, el in joints.items():
        role = roles.get(name) or (joint_stiffness or {}).get("*")
        jtype = el.get("type")
        if role is not None and role.role != "zero_stiffness" and jtype in ("revolute", "prismatic", "continuous"):
            angular = jtype != "prismatic"
            if name not in flexed:
                add(Parameter(f"{name}.stiffness", "stiffness", "N m/rad" if angular else "N/m", role.stiffness,
                              role.where))
            add(Parameter(f"{name}.rest", "rest", "rad" if angular else "m", role.rest, role.where))
        if jtype != "floating":
            for axis, v in zip(ORIGIN, _origin_values(el)):
                add(Parameter(f"{name}.origin.{axis}", "origin", "rad" if axis in ORIGIN[3:] else "m", v,
                              f'<joint name="{name}">'))
    for b in source.extension.beams:
        for f, unit in BEAM_FIELDS.items():
            add(Parameter(f"{b.name}.{f}", "beam", unit, getattr(b, f), b.where))
    for fl in source.extension.flexures:
        for f, unit in FLEXURE_FIELDS.items():
            add(Parameter(f"{fl.name}.{f}", "flexure", unit, getattr(fl, f), fl.where))
    return out


def resolve(source: ModelSource, assignments: list, joint_stiffness: dict | None = None,
            where: str = "--set") -> dict:
    """``[(NAME or pattern, value), ...]`` -> {parameter name: value}, every name matched, every value
    allowed; an unknown name is a :class:`ParameterError` naming the close matches."""
    params = parameters(source, joint_stiffness)
    files = " + ".join(source.files)
    flexed = {fl.joint: fl.name for fl in source.extension.flexures}
    out = {}
    for pattern, value in assignments:
        names = [n for n in params if fnmatch.fnmatchcase(n, pattern)] if _is_pattern(pattern) else \
            ([pattern] if pattern in params else [])
        if not names:
            joint = pattern.rsplit(".", 1)[0]
            if pattern.endswith(".stiffness") and joint in flexed:
                raise ParameterError(files, where, f"'{pattern}': joint '{joint}' takes its stiffness from cross "
                                     f"flexure '{flexed[joint]}' (Eq. 3.10): set {flexed[joint]}.w, .t, .L, .E or .G")
            role = _roles(source, joint_stiffness).get(joint)
            if pattern.endswith((".stiffness", ".rest")) and role is not None and role.role == "zero_stiffness":
                raise ParameterError(files, where, f"'{pattern}': joint '{joint}' has role zero_stiffness: it has no "
                                     "spring (give it a role with a stiffness in the model file)")
            close = difflib.get_close_matches(pattern, list(params), n=4, cutoff=0.6)
            hint = f" (close matches: {', '.join(close)})" if close else \
                (f" (the model's parameters include {', '.join(list(params)[:6])}, ...)" if params else "")
            raise ParameterError(files, where, f"unknown parameter '{pattern}'{hint}")
        for n in names:
            p = params[n]
            if not np.isfinite(value):
                raise ParameterError(files, where, f"'{n}': the value {value} is not finite")
            field = n.rsplit(".", 1)[1]
            if p.kind != "origin" and field in POSITIVE and not value > 0:
                raise ParameterError(files, where, f"'{n}' = {value:g}: must be positive ({p.unit})")
            out[n] = float(value)
    return out


def _is_pattern(name: str) -> bool:
    return any(c in name for c in "*?[")


def apply(source: ModelSource, values: dict, joint_stiffness: dict | None = None) -> tuple[ModelSource, dict | None]:
    """The model source with the parameters (resolved names) changed, and the command-line roles
    with theirs (a joint whose role comes from ``--joint-stiffness``)."""
    if not values:
        return source, joint_stiffness
    params = parameters(source, joint_stiffness)
    ext = source.extension
    roles = dict(ext.joints)
    cli = dict(joint_stiffness or {})
    urdf_changes = {}
    beams = {b.name: b for b in ext.beams}
    flexures = {fl.name: fl for fl in ext.flexures}
    for name, value in values.items():
        p = params[name]
        element, field = name.rsplit(".", 1)
        if p.kind in ("stiffness", "rest"):
            source_roles = cli if (element in cli or (element not in roles and "*" in cli)) else roles
            role = source_roles.get(element) or cli["*"]
            source_roles[element] = replace(role, name=element, **{field: value})
        elif p.kind == "origin":
            joint = element.rsplit(".", 1)[0]
            urdf_changes.setdefault(joint, {})[field] = value
        elif p.kind == "beam":
            beams[element] = replace(beams[element], **{field: value})
        else:
            fl = replace(flexures[element], **{field: value})
            if fl.w / fl.t <= 0.373:
                raise ParameterError(" + ".join(source.files), fl.where, f"w/t = {fl.w / fl.t:g} gives no positive "
                                     "stiffness in Eq. 3.10 (needs > 0.373)")
            flexures[element] = fl
    xml, tree = source.urdf_xml, source.tree
    if urdf_changes:
        root, joints = _urdf_joints(source)
        for joint, changes in urdf_changes.items():
            el = joints[joint]
            current = dict(zip(ORIGIN, _origin_values(el)))
            current.update(changes)
            o = el.find("origin")
            if o is None:
                o = etree.SubElement(el, "origin")
            o.set("xyz", " ".join(repr(current[a]) for a in ORIGIN[:3]))
            o.set("rpy", " ".join(repr(current[a]) for a in ORIGIN[3:]))
        xml = etree.tostring(root, encoding="unicode")
        tree = read_urdf_tree(root, source.urdf_path)
    ext = replace(ext, joints=roles, beams=tuple(beams[b.name] for b in ext.beams),
                  flexures=tuple(flexures[f.name] for f in ext.flexures))
    roles_out = cli if joint_stiffness is not None or cli else None
    return replace(source, urdf_xml=xml, tree=tree, extension=ext), roles_out


@dataclass(frozen=True, eq=False)
class Design:
    """How to build a mechanism from a model as read, with any parameters changed: the model
    source and the options of the loader (a sweep builds one mechanism per design from it)."""

    source: ModelSource
    joint_stiffness: dict | None = None
    end_effector_link: str | None = None
    ee_directions: str | None = None

    def parameters(self) -> dict:
        return parameters(self.source, self.joint_stiffness)

    def resolve(self, assignments: list, where: str = "--set") -> dict:
        return resolve(self.source, assignments, self.joint_stiffness, where)

    def mechanism(self, values: dict | None = None) -> Mechanism:
        """The mechanism with the parameters ``values`` (resolved names -> value) changed."""
        source, roles = apply(self.source, values or {}, self.joint_stiffness)
        return mechanism_from_source(source, roles, self.end_effector_link, self.ee_directions)


def parse_set(text: str, where: str = "--set") -> list:
    """``NAME=VALUE,...`` (NAME may be a pattern) into [(name, value)]."""
    out = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = (s.strip() for s in item.rpartition("="))
        if not sep or not name:
            raise ParameterError(None, where, f"'{item}' is not NAME=VALUE")
        try:
            out.append((name, float(value)))
        except ValueError:
            raise ParameterError(None, where, f"'{item}': '{value}' is not a number") from None
    return out

