"""Editing a URDF tree into the pm2e form, shared by the importers.

Other formats close loops between any two links of a tree, and often hang the end-effector body
(the platform) at the end of one leg. The pm2e form wants every body with its own floating
joint and every chain closing on one (docs/model-format.md). :func:`cut_body` makes the body
that carries a link floating and turns the leg it hung from into a chain welded to it; the
other helpers add the fixed frames a closure needs and make the ``ModelSource``.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.file_format import ModelSource, package_dirs_for
from ..model.urdf import read_urdf_tree
from ..model.extension import Extension, Loop

MOVABLE = ("revolute", "continuous", "prismatic")


def number(v: float) -> str:
    return "0" if v == 0 else repr(float(v))


def vector(values) -> str:
    return " ".join(number(v) for v in values)


def add_link(root: etree._Element, name: str) -> None:
    etree.SubElement(root, "link", name=name)


def add_joint(root: etree._Element, name: str, kind: str, parent: str, child: str, M: pin.SE3 | None = None,
              axis=None, limits=None) -> None:
    """A URDF joint (its child link must exist) with origin ``M`` (identity if None)."""
    el = etree.SubElement(root, "joint", name=name, type=kind)
    etree.SubElement(el, "parent", link=parent)
    etree.SubElement(el, "child", link=child)
    M = M if M is not None else pin.SE3.Identity()
    etree.SubElement(el, "origin", xyz=vector(M.translation), rpy=vector(pin.rpy.matrixToRpy(M.rotation)))
    if axis is not None:
        etree.SubElement(el, "axis", xyz=vector(axis))
    if limits is not None:
        etree.SubElement(el, "limit", lower=number(limits[0]), upper=number(limits[1]), effort="0", velocity="0")


def add_frame(root: etree._Element, parent: str, name: str, M: pin.SE3) -> str:
    """A link fixed to ``parent`` at placement ``M`` (in the parent's frame); returns its name."""
    links = {el.get("name") for el in root.findall("link")}
    if name in links:
        raise ModelError(None, f'<link name="{name}">', "exists already: the importer's frame name clashes")
    add_link(root, name)
    add_joint(root, f"{name}_fixed", "fixed", parent, name, M)
    return name


def joints_by_child(root: etree._Element) -> dict:
    return {j.find("child").get("link"): j for j in root.findall("joint")}


def origin_of(joint: etree._Element) -> pin.SE3:
    o = joint.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def rigid_body_of(root: etree._Element, link: str, file: str) -> tuple[str, pin.SE3]:
    """(the link that carries ``link`` rigidly: the child of the last movable or floating joint above
    it, or the root; ``link``'s placement in it)."""
    parents = joints_by_child(root)
    M = pin.SE3.Identity()
    while link in parents and parents[link].get("type") == "fixed":
        M = origin_of(parents[link]) * M
        link = parents[link].find("parent").get("link")
    return link, M


def cut_body(root: etree._Element, ext: Extension, body: str, planar: bool, file: str) -> Extension:
    """Give ``body`` (the child of a movable joint J) its own floating joint from the tree's root and
    close the branch it hung from with a weld (planar: a planar loop) at J's frame: the same
    mechanism, in the pm2e form. The branch's last link becomes ``BODY__pm2e_tip``."""
    parents = joints_by_child(root)
    joint = parents.get(body)
    if joint is None or joint.get("type") not in MOVABLE:
        return ext  # the root, or a floating body already
    tip = f"{body}__pm2e_tip"
    add_link(root, tip)
    joint.find("child").set("link", tip)
    tree_root = next(el.get("name") for el in root.findall("link") if el.get("name") not in parents)
    add_joint(root, f"{body}__pm2e_free", "floating", tree_root, body)
    loop = Loop(f"{body}__pm2e_cut", "planar" if planar else "weld", tip, body,
                f"the joint '{joint.get('name')}' that carried '{body}'")
    return replace(ext, loops=(loop,) + ext.loops)


def make_source(root: etree._Element, path: str, ext: Extension, files: tuple, imported: tuple) -> ModelSource:
    """The ModelSource of an edited tree, checked as a native file's is."""
    tree = read_urdf_tree(root, path)
    xml = etree.tostring(root, encoding="unicode")
    return ModelSource(path, xml, tree, ext, tuple(files), tuple(package_dirs_for(path)), tuple(imported))


def placements_at_zero(root: etree._Element, file: str, values: dict | None = None) -> tuple[pin.Model, pin.Data]:
    """Pinocchio's model of the tree and its frames at the all-zero configuration (as drawn), or with
    the joints named in ``values`` at their values; the tree is checked first as a native file's is (an
    error names the element, urdfdom stays quiet)."""
    from ..model.mechanism import build_model
    read_urdf_tree(root, file)
    model = build_model(etree.tostring(root, encoding="unicode"), file)
    data = pin.Data(model)
    q = pin.neutral(model)
    for name, value in (values or {}).items():
        if model.existJointName(name) and model.joints[model.getJointId(name)].nq == 1:
            q[model.idx_qs[model.getJointId(name)]] = value
    pin.framesForwardKinematics(model, data, q)
    return model, data


def link_placement(model: pin.Model, data: pin.Data, link: str) -> pin.SE3:
    return data.oMf[model.getFrameId(link, pin.BODY)]


def check_coincide(model: pin.Model, data: pin.Data, a: str, b: str, kind: str, file: str, where: str,
                   tol: float = 1e-6) -> None:
    """The two frames of a closure must coincide as the tree is drawn (all joints at zero):
    their origins for a ball or point closure, their placements for a weld."""
    Ma, Mb = link_placement(model, data, a), link_placement(model, data, b)
    gap = float(np.linalg.norm(Ma.translation - Mb.translation))
    turn = float(np.linalg.norm(pin.log3(Ma.rotation @ Mb.rotation.T)))
    if gap > tol or (kind in ("weld", "planar") and turn > tol):
        raise ModelError(file, where, f"the frames '{a}' and '{b}' of this {kind} closure do not coincide at the "
                         f"home pose (all joints at zero): {gap:.3g} m apart" +
                         (f", turned by {turn:.3g} rad" if kind in ("weld", "planar") else ""))
