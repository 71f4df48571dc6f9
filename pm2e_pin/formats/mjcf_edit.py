"""An MJCF file with some of its model's parameters changed, the attributes that give them and nothing
else (``pm2e design --out``): the inverse of the import (:mod:`.mjcf`, :mod:`.mjcf_tree`).

What each parameter of an imported MJCF model is, and the attribute written for it:

- ``JOINT.stiffness`` of a hinge or slide with a spring: the joint's ``stiffness``; ``JOINT.rest``:
  its ``springref`` (in the compiler's angle unit for a hinge). Written on the joint element itself,
  so that a value its ``<default>`` class gave is overridden there and is unambiguous. A joint whose
  stiffness is an actuator's servo gain (no joint spring) is refused by name;
- ``U.origin.x|y|z|roll|pitch|yaw`` of the URDF joint ``U`` that places a body: the body's pose. The
  importer writes the URDF origin of a body's first joint (or of its ``BODY__fixed`` joint, a body
  without joints, or of a held free joint) as ``O = X C``, X the body's pose in its parent (through
  its ``<frame>`` elements: ``X = F P``, P the body's own ``pos`` and orientation) and C the joint's
  constant offset (``T(pos) R(axis, -ref)`` of a hinge, ``T(pos) T(-ref axis)`` of a slide,
  ``T(pos)`` of a ball, the identity otherwise). A new origin O' gives ``P' = F^-1 O' C^-1``: its
  ``pos`` is written if a position changed, its orientation if an angle did (as ``euler`` in the
  compiler's ``eulerseq`` and unit if the body used ``euler``, else as ``quat``). The origins of the
  other URDF joints (the offset between two joints of one body, a site's or an equality's frame)
  are no attribute of their own: refused by name.

A document with ``<include>`` is refused (its elements may sit in the included files). Comments and
every other attribute are kept (an lxml round trip); relative file names (``meshdir``, ``file=``)
are rewritten for the folder of the new file.
"""
from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from .mjcf_compiler import Defaults, axis_rotation, pose, read_compiler
from .mjcf_schema import ORIENTATIONS, where
from .mjcf_tree import WORLD, MjTree, read_tree

ORIGIN = ("x", "y", "z", "roll", "pitch", "yaw")
#: a position component this small against the whole is round-off of P' = F^-1 O' C^-1, written as 0
ROUND_OFF = 1e-14
#: the asset elements whose file= is under a compiler folder: (the folder's attribute, then assetdir)
FOLDERS = {"mesh": "meshdir", "skin": "meshdir", "hfield": "meshdir", "texture": "texturedir"}


def edit_mjcf(path: str, doc: etree._ElementTree, changes: list, origins: dict, out: str) -> None:
    """Change ``doc`` (the file ``path`` as parsed, comments kept) in place: ``changes`` are
    ``(parameter name, kind, element, field, value)`` of joint springs and origins (module docstring),
    ``origins`` every URDF joint's six origin values as imported (``{joint: {axis: value}}``);
    relative file names are made relative to ``out``'s folder."""
    root = doc.getroot()
    include = next(root.iter("include"), None)
    if include is not None:
        raise ModelError(path, where(include), "--out: an MJCF file with <include> cannot be written back (the "
                         "values may sit in the included files): inline it, or write the pm2e URDF (pm2e export)")
    compiler = read_compiler(root, path)
    tree = read_tree(root, compiler, Defaults(root), path)
    moved: dict = {}
    for name, kind, element, field, value in changes:
        if kind == "origin":
            moved.setdefault(element.rsplit(".", 1)[0], {})[field] = value
        else:
            _set_spring(path, tree, compiler, name, element, field, value)
    for joint, fields in moved.items():
        _move_body(path, tree, compiler, joint, {**origins[joint], **fields}, set(fields))
    _rebase_files(root, os.path.dirname(os.path.abspath(path)), os.path.dirname(os.path.abspath(out)))


def _number(v: float) -> str:
    return "0" if v == 0 else repr(float(v))


def _set_spring(path: str, tree: MjTree, compiler, name: str, joint: str, field: str, value: float) -> None:
    """A joint spring's ``stiffness`` or ``springref`` (Eq. 3.1's k and its rest value), on the joint."""
    j = tree.joints.get(joint)
    if j is None or j.kind not in ("hinge", "slide"):
        raise ModelError(path, None, f"--out: '{name}' is not the spring of an MJCF hinge or slide: it cannot be "
                         "written in the MJCF file (give it in a sidecar)")
    if not j.stiffness > 0:
        raise ModelError(path, where(j.el), f"--out: '{name}': the joint has no stiffness attribute (its stiffness "
                         "is an actuator's servo gain): give the joint a stiffness, or its role in a sidecar")
    if field == "stiffness":
        j.el.set("stiffness", _number(value))
    else:
        j.el.set("springref", _number(value / (compiler.angle if j.kind == "hinge" else 1.0)))


def _body_offset(tree: MjTree, joint: str):
    """(the body whose pose the URDF joint ``joint``'s origin carries, its constant offset C), or None."""
    for b in tree.bodies.values():
        if b.name == WORLD:
            continue
        free = [j for j in b.joints if j.kind == "free"]
        if free or not b.joints:
            if joint in ((free[0].name,) if free else (f"{b.name}__fixed",)):
                return b, pin.SE3.Identity()
            continue
        j = b.joints[0]
        if joint != j.urdf_joints[0]:
            continue
        C = pin.SE3(np.eye(3), j.pos)
        if j.kind == "hinge":
            C = C * pin.SE3(axis_rotation(j.axis, -j.ref), np.zeros(3))
        elif j.kind == "slide":
            C = C * pin.SE3(np.eye(3), -j.ref * j.axis)
        return b, C
    return None


def _move_body(path: str, tree: MjTree, compiler, joint: str, origin: dict, changed: set) -> None:
    """The pose of the body whose URDF joint origin is ``origin`` (module docstring: P' = F^-1 O' C^-1)."""
    found = _body_offset(tree, joint)
    if found is None:
        raise ModelError(path, None, f"--out: the origin of '{joint}' is not the pose of an MJCF body (it is the "
                         "offset between two joints of one body, or a site's or an equality's frame): no MJCF "
                         "attribute holds it alone; vary the origin of the body's first joint instead")
    body, C = found
    O_new = pin.SE3(pin.rpy.rpyToMatrix(*[origin[a] for a in ORIGIN[3:]]), np.array([origin[a] for a in ORIGIN[:3]]))
    F = body.local * pose(body.el, compiler, path).inverse()
    P = F.inverse() * O_new * C.inverse()
    if changed & set(ORIGIN[:3]):
        t = P.translation
        t = np.where(np.abs(t) > ROUND_OFF * np.linalg.norm(t), t, 0.0)  # the composition's round-off: 0
        body.el.set("pos", " ".join(_number(v) for v in t))
    if changed & set(ORIGIN[3:]):
        _set_orientation(body.el, P.rotation, compiler)


def _set_orientation(el, R: np.ndarray, compiler) -> None:
    """``euler`` (the compiler's sequence, lower case intrinsic as scipy's upper case) if the element
    used it and the sequence is of one kind, else ``quat`` (w x y z), the other orientations removed."""
    seq = compiler.eulerseq
    if el.get("euler") is not None and (seq.islower() or seq.isupper()):
        from scipy.spatial.transform import Rotation
        angles = Rotation.from_matrix(R).as_euler(seq.swapcase()) / compiler.angle
        el.set("euler", " ".join(_number(v) for v in angles))
        return
    for attr in ORIENTATIONS:
        el.attrib.pop(attr, None)
    q = pin.Quaternion(R)
    q.normalize()
    el.set("quat", " ".join(_number(v) for v in (q.w, q.x, q.y, q.z)))


def _relative(name: str) -> bool:
    return bool(name) and not os.path.isabs(name) and "://" not in name


def _rebase_files(root, folder: str, new_folder: str) -> None:
    """Relative ``meshdir``/``texturedir``/``assetdir`` and ``file=`` names (MuJoCo: under their compiler
    folder, else under the model's folder) made relative to ``new_folder``."""
    if os.path.realpath(folder) == os.path.realpath(new_folder):
        return

    def rebase(el, attr):
        name = el.get(attr)
        if name is not None and _relative(name):
            el.set(attr, os.path.relpath(os.path.join(folder, name), new_folder))

    dirs = set()
    for c in root.findall("compiler"):
        for attr in ("meshdir", "texturedir", "assetdir"):
            if c.get(attr) is not None:
                dirs.add(attr)
                rebase(c, attr)
    for el in root.iter():
        if not isinstance(el.tag, str) or el.get("file") is None or el.tag == "include":
            continue
        if FOLDERS.get(el.tag) in dirs or "assetdir" in dirs:
            continue
        rebase(el, "file")
