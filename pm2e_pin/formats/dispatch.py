"""Which importer reads a file, and what every import shares: the sidecar, the end-effector body,
the home pose.

A file is read by what it is, not by its name alone: ``<mujoco>`` is MJCF; ``<pm2e:extension>``
a sidecar for the file its ``urdf=`` names; a ``.xacro`` file (or a ``<robot>`` with the xacro
namespace) is expanded first; a ``<robot>`` with Gepetto's YAML beside it (or ``--closures``) is
Gepetto's format; one with ``drake:ball_constraint`` elements has Drake's loops; one with onshape-to-robot's
closing frames (``closing_NAME_1``, ``closing_NAME_2``) and no pm2e loop, a closure per pair; any other
``<robot>`` is a native pm2e file, read exactly as :func:`pm2e_pin.model.mechanism.load_native_mechanism`
reads it.

An imported model's end-effector may hang at the end of a leg (Gepetto's effector, an MJCF
platform that is a child body of one leg): its body is then given its own floating joint and the
leg a weld to it (:func:`~pm2e_pin.formats.tree.cut_body`). Without named poses, the import's
home pose is the end-effector placement as drawn (all joints zero, or at their seeds: an MJCF
file is drawn at MuJoCo's qpos0, every joint at its ``ref``).

Joint couplings, tendon springs and locked joints (the pm2e elements ``<pm2e:coupling>``,
``<pm2e:tendon>``, ``role="locked"``, which the MJCF importer writes) are the elastic model's
(:mod:`pm2e_pin.statics.elastic`); the thesis's leg analysis refuses them by name.
"""
from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
from lxml import etree

from ..errors import ModelError
from ..model.file_format import ModelSource, read_model_source, resolve_package_uri
from ..model.extension_xml import read_extension
from ..model.urdf import describe, read_xml
from ..model.extension import Extension, JointRole, NamedPose
from ..model.mechanism import Mechanism, end_effectors_named
from ..model.overrides import Design
from .tree import cut_body, link_placement, make_source, placements_at_zero, rigid_body_of

DRAKE_NS = "http://drake.mit.edu"
XACRO_NS = "http://www.ros.org/wiki/xacro"


def load_mechanism(path: str | os.PathLike, extension: str | os.PathLike | None = None,
                   joint_stiffness: dict[str, JointRole] | None = None, end_effector_link: str | None = None,
                   ee_directions: str | None = None, closures: str | os.PathLike | None = None,
                   overrides: list | None = None) -> Mechanism:
    """A :class:`~pm2e_pin.model.mechanism.Mechanism` from a model file of any supported format.

    The options are those of the native loader, plus ``closures``: Gepetto's YAML for a URDF
    (default: ``NAME.yaml`` or ``robot.yaml`` beside ``NAME.urdf``), ``overrides``: parameters
    to change, ``[(NAME or pattern, value), ...]`` (:mod:`pm2e_pin.model.overrides`, ``--set``).
    """
    design = load_design(path, extension, joint_stiffness, end_effector_link, ee_directions, closures)
    return design.mechanism(design.resolve(overrides) if overrides else None)


def load_design(path: str | os.PathLike, extension: str | os.PathLike | None = None,
                joint_stiffness: dict[str, JointRole] | None = None, end_effector_link: str | None = None,
                ee_directions: str | None = None, closures: str | os.PathLike | None = None) -> Design:
    """The model of a file of any supported format as a :class:`~pm2e_pin.model.overrides.Design`:
    the mechanism it builds, with any of its parameters changed (``--set``, a sweep's designs)."""
    source = read_any_source(path, extension, closures, end_effector_link)
    return Design(source, joint_stiffness, None if source.imported else end_effector_link, ee_directions)


def read_any_source(path: str | os.PathLike, extension: str | os.PathLike | None = None,
                    closures: str | os.PathLike | None = None, end_effector_link: str | None = None) -> ModelSource:
    """The :class:`ModelSource` of a model file of any supported format (module docstring)."""
    path = str(path)
    root = read_xml(path).getroot()
    sidecar = None
    if etree.QName(root).localname == "extension" and extension is None:
        sidecar, ext_file = root, path
        target = resolve_package_uri(_target(root, path), path)
        files = [target, path]
    else:
        target, files = path, [path]
        if extension is not None:
            ext_file = str(extension)
            sidecar = read_xml(ext_file).getroot()
            if etree.QName(sidecar).localname != "extension":
                raise ModelError(ext_file, describe(sidecar), "an extension file's root must be <pm2e:extension>")
            files.append(ext_file)
    extra = read_extension(sidecar, ext_file) if sidecar is not None else Extension()
    kind, yaml_path = file_kind(target, closures)
    if kind == "native":
        if closures is not None:
            raise ModelError(str(closures), None, "--closures is for a URDF in Gepetto's format")
        return read_model_source(path, extension)  # exactly as the native loader reads it
    root, ext, notes = _import(kind, target, yaml_path, extra.planar, end_effector_link)
    if yaml_path:
        files.insert(1, yaml_path)
    ext = _with_sidecar(ext, extra, ext_file if sidecar is not None else "")
    if end_effector_link is not None:
        if ext.end_effectors and sidecar is not None and extra.end_effectors:
            raise ModelError(ext_file, extra.end_effectors[0].where, "the sidecar already declares the end-effector")
        ext = replace(ext, end_effectors=end_effectors_named(end_effector_link))
    root, ext, cut_notes = _end_effector_bodies(root, ext, target)
    return make_source(root, target, ext, tuple(files), tuple(notes + cut_notes))


def _target(root, path: str) -> str:
    given = [a for a in ("urdf", "model") if root.get(a)]
    unknown = [a for a in root.attrib if a not in ("urdf", "model")]
    if unknown:
        raise ModelError(path, describe(root), f"unknown attribute '{unknown[0]}'")
    if len(given) != 1:
        raise ModelError(path, describe(root), "give the model file with urdf= (or model=), once")
    return root.get(given[0])


def file_kind(path: str, closures=None) -> tuple[str, str | None]:
    """(``native``, ``mjcf``, ``xacro``, ``gepetto``, ``drake`` or ``onshape``; Gepetto's YAML or None)."""
    from .gepetto import closures_file
    root = read_xml(path).getroot()
    tag = etree.QName(root).localname
    if tag == "mujoco":
        return "mjcf", None
    if path.endswith(".xacro") or next(root.iter(f"{{{XACRO_NS}}}*"), None) is not None:
        return "xacro", None
    if tag != "robot":
        raise ModelError(path, describe(root), "is not a URDF (<robot>), an MJCF file (<mujoco>) or a "
                         "<pm2e:extension>")
    yaml_path = str(closures) if closures is not None else closures_file(path)
    if yaml_path is not None:
        return "gepetto", yaml_path
    if root.find(f"{{{DRAKE_NS}}}ball_constraint") is not None:
        return "drake", None
    from .onshape import is_onshape
    if is_onshape(root):
        return "onshape", None
    return "native", None


def _import(kind: str, path: str, yaml_path: str | None, planar: bool, ee_link: str | None):
    """(URDF root, extension, notes) of an imported file."""
    if kind == "mjcf":
        from .mjcf import read_mjcf
        return read_mjcf(path, planar, ee_link)
    if kind == "gepetto":
        from .gepetto import read_gepetto
        return read_gepetto(path, yaml_path, planar)
    if kind == "drake":
        from .drake import read_drake
        return read_drake(read_xml(path).getroot(), path)
    if kind == "onshape":
        from .onshape import read_onshape
        return read_onshape(read_xml(path).getroot(), path)
    from .xacro_files import expand
    root = expand(path)
    ext = read_extension(root, path)
    if root.find(f"{{{DRAKE_NS}}}ball_constraint") is not None:
        from .drake import read_drake
        root, drake_ext, notes = read_drake(root, path)
        ext = replace(ext, loops=ext.loops + drake_ext.loops)
        return root, ext, [f"xacro: {Path(path).name} expanded by the xacro package"] + notes
    return root, ext, [f"xacro: {Path(path).name} expanded by the xacro package"]


def _with_sidecar(ext: Extension, extra: Extension, file: str) -> Extension:
    """The import's extension with a sidecar's elements: the sidecar's roles, end-effectors and
    mechanism settings take precedence over what the import derived; loops, poses, structural
    elements, couplings and tendon springs are added (a pose name given twice is an error)."""
    if not file:
        return ext
    joints = dict(ext.joints)
    joints.update(extra.joints)
    poses = dict(ext.poses)
    for name, pose in extra.poses.items():
        if name in poses:
            raise ModelError(file, pose.where, f"pose '{name}' is already defined by the model")
        poses[name] = pose
    return Extension(planar=extra.planar or ext.planar, home=extra.home or ext.home,
                     end_effectors=extra.end_effectors or ext.end_effectors, loops=ext.loops + extra.loops,
                     joints=joints, poses=poses, description=extra.description or ext.description,
                     beams=ext.beams + extra.beams, flexures=ext.flexures + extra.flexures,
                     compliances=ext.compliances + extra.compliances,
                     restrictions=ext.restrictions + extra.restrictions,
                     couplings=ext.couplings + extra.couplings, tendons=ext.tendons + extra.tendons)


def _end_effector_bodies(root, ext: Extension, path: str):
    """Each end-effector on the body that carries its link, that body given its own floating joint
    if it hung from a leg; the end-effector's reference point then sits where its link was. Without
    named poses, ``home`` is the end-effector placements as drawn (all joints zero, or at their seeds:
    an MJCF joint's ``ref``). Floating joints
    get an identity origin (assembly places a body by its joint's coordinates)."""
    import pinocchio as pin
    notes, ees = [], []
    seeds = {name: role.seed for name, role in ext.joints.items() if role.seed is not None}
    model, data = placements_at_zero(root, path, seeds)
    drawn = {}
    for ee in ext.end_effectors:
        if model.existFrame(ee.link, pin.BODY):
            drawn[ee.name] = link_placement(model, data, rigid_body_of(root, ee.link, path)[0])
    for ee in ext.end_effectors:
        links = {el.get("name") for el in root.findall("link")}
        if ee.link not in links:
            raise ModelError(path, ee.where, f"'{ee.link}' is not a link of the model "
                             f"(links: {', '.join(sorted(links))})")
        body, M = rigid_body_of(root, ee.link, path)
        closing = {lp.link for lp in ext.loops} | {lp.to for lp in ext.loops}
        if any(rigid_body_of(root, link, path)[0] == body for link in closing):  # other chains close on it
            before = len(ext.loops)
            ext = cut_body(root, ext, body, ext.planar, path)
            if len(ext.loops) > before:
                notes.append(f"end-effector '{ee.name}': body '{body}' given its own floating joint, the leg it "
                             f"hung from welded to it (loop '{ext.loops[0].name}')")
            reference = M.act(np.asarray(ee.reference, dtype=float))
            ee = replace(ee, link=body, reference=tuple(float(v) for v in reference)) \
                if ee.reference_world is None else replace(ee, link=body)
        ees.append(ee)
    ext = replace(ext, end_effectors=tuple(ees))
    for j in root.findall("joint"):
        if j.get("type") == "floating" and j.find("origin") is not None:
            j.remove(j.find("origin"))
    if ext.poses or not ees or not ext.loops:  # a serial arm's home is its joint seeds
        return root, ext, notes
    drawing = "the joints at their seeds, the others zero" if seeds else "all joints zero"
    home = NamedPose("home", {e.name: (tuple(float(v) for v in drawn[e.name].translation),
                                        tuple(float(v) for v in pin.rpy.matrixToRpy(drawn[e.name].rotation)))
                              for e in ees}, {}, f"the model as drawn ({drawing})")
    notes.append(f"pose 'home': the model as drawn ({drawing})")
    return root, replace(ext, poses={"home": home}, home=ext.home or "home"), notes
