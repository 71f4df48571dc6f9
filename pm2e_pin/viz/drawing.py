"""Drawing into a :class:`~.scene.Scene`: the mechanism (URDF visuals and meshes where the model has
them, the stick figure of :mod:`.parts` elsewhere), one chain's screws (Eqs. 2.3-2.8), the applied
load, the deflected and re-assembled mechanism (an animation), the stiffness ellipsoids.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import Pm2eError
from ..files import quiet_stderr
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import chain_screws
from ..labelled import LabelledVector, analysis_rows
from ..model.file_format import example_robot_data_dir, package_dirs_for
from ..model.mechanism import Mechanism
from ..statics.deflection import (
    Deflection,
    ee_screw,
)
from .scene import (
    Scene,
    arrow_parts,
    homogeneous,
    material,
)
from .parts import (DEFLECTED, ELLIPSOID_COLORS, FORCE, MOMENT, SCREW_COLORS, Part, add_parts, drawn_segments,
                    ee_parts, mechanism_parts)


@dataclass(frozen=True)
class Message:
    """What the view says about an input it could not use (the scene is drawn without it)."""

    level: str  # "error" (the input was not used) or "warning"
    text: str


def draw_mechanism(scene: Scene, root: str, mech: Mechanism, cfg: Configuration, size: float,
                   visuals: bool = True, messages: list | None = None) -> None:
    """The undeformed mechanism: URDF visuals where present, the stick figure elsewhere.
    ``messages`` receives an error for each visual that cannot be drawn (its link is drawn as
    a stick figure instead)."""
    skip = frozenset()
    if visuals:
        skip = draw_visuals(scene, f"{root}/visuals", mech, cfg, messages)
    add_parts(scene, root, mechanism_parts(mech, cfg, size, skip_links=skip))


MESH_FORMATS = (".dae", ".stl", ".obj")  # what visual_shape draws


def _mesh_dirs(mech: Mechanism) -> list[str]:
    dirs = list(package_dirs_for(mech.source.urdf_path))
    erd = example_robot_data_dir()
    if erd:
        dirs.append(os.path.dirname(os.path.dirname(erd)))  # package://example-robot-data/robots/...
    return dirs


def mesh_problem(filename: str, dirs: list[str], urdf_path: str) -> str | None:
    """Why the mesh file of a ``<mesh filename=...>`` cannot be drawn, or None."""
    if filename.startswith("package://"):
        rel = filename[len("package://"):]
        found = [os.path.join(d, rel) for d in dirs if os.path.isfile(os.path.join(d, rel))]
        if not found:
            return f"cannot find '{filename}' (searched the model's folder and its parent, ROS_PACKAGE_PATH and " \
                   "example-robot-data)"
        path = found[0]
    else:
        path = filename.removeprefix("file://")
        path = path if os.path.isabs(path) else os.path.join(os.path.dirname(os.path.abspath(urdf_path)), path)
    if not os.path.exists(path):
        return f"mesh file '{path}' not found"
    if not os.path.isfile(path):
        return f"'{path}' is not a mesh file (it is a directory or a device)"
    if os.path.splitext(path)[1].lower() not in MESH_FORMATS:
        return f"'{path}' is not a mesh file the viewer draws ({', '.join(MESH_FORMATS)})"
    if not os.access(path, os.R_OK):
        return f"cannot read mesh file '{path}' (permission denied)"
    return None


def _drawable_urdf(mech: Mechanism, messages: list | None) -> str:
    """The model's URDF without the <visual> elements whose mesh cannot be drawn (each one an
    error in ``messages``, naming the file, the element and the problem), so that Pinocchio
    loads the rest."""
    from lxml import etree

    from ..model.urdf import describe, read_xml
    try:
        root = read_xml(mech.source.urdf_path).getroot()  # the file again, for its line numbers
    except Pm2eError:
        root = etree.fromstring(mech.source.urdf_xml.encode("utf-8"))
    dirs = _mesh_dirs(mech)
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            for mesh in visual.iter("mesh"):
                problem = mesh_problem(mesh.get("filename", ""), dirs, mech.source.urdf_path)
                if problem:
                    if messages is not None:
                        messages.append(Message("error", f"{mech.source.urdf_path}: {describe(mesh)} in <link "
                                                f"name=\"{link.get('name')}\">: {problem}; the link is drawn "
                                                "without it"))
                    link.remove(visual)
                    break
    return etree.tostring(root, encoding="unicode")


def visual_model(mech: Mechanism, messages: list | None = None) -> pin.GeometryModel:
    """The URDF visuals as a Pinocchio GeometryModel, without those that cannot be drawn
    (``messages`` says which and why)."""
    xml = _drawable_urdf(mech, messages)
    try:
        with quiet_stderr():
            return pin.buildGeomFromUrdfString(mech.model, xml, pin.GeometryType.VISUAL, package_dirs=_mesh_dirs(mech))
    except (RuntimeError, ValueError) as exc:
        if messages is not None:
            messages.append(Message("error", f"{mech.source.urdf_path}: the visuals cannot be loaded "
                                    f"({' '.join(str(exc).split())}); drawing the stick figure"))
        return pin.GeometryModel()


def draw_visuals(scene: Scene, root: str, mech: Mechanism, cfg: Configuration,
                 messages: list | None = None) -> frozenset:
    """The URDF visuals at ``cfg``; returns the ids of the joints whose child links have some."""
    geom = visual_model(mech, messages)
    if geom.ngeoms == 0:
        return frozenset()
    gdata = geom.createData()
    pin.updateGeometryPlacements(mech.model, cfg.data, geom, gdata)
    drawn = set()
    for k, obj in enumerate(geom.geometryObjects):
        try:
            shape = visual_shape(obj)
        except (OSError, ValueError) as exc:
            if messages is not None:
                messages.append(Message("error", f"{mech.source.urdf_path}: visual '{obj.name}': cannot load "
                                        f"'{obj.meshPath}' ({exc}); the link is drawn without it"))
            continue
        if shape is None:
            continue
        rgba = obj.meshColor
        color = int(rgba[0] * 255) << 16 | int(rgba[1] * 255) << 8 | int(rgba[2] * 255)
        T = gdata.oMg[k].homogeneous
        T[:3, :3] = T[:3, :3] * np.asarray(obj.meshScale)[None, :]
        scene.add(f"{root}/{obj.name}", shape, material(color, float(rgba[3])), T)
        drawn.add(obj.parentJoint)
    return frozenset(drawn)


def visual_shape(obj):
    """meshcat geometry of a Pinocchio visual: a mesh file (dae, stl, obj) or a primitive."""
    import meshcat.geometry as mg
    from pinocchio.visualize.meshcat_visualizer import loadPrimitive
    path = obj.meshPath
    ext = os.path.splitext(path)[1].lower()
    if path and os.path.isfile(path) and ext in (".dae", ".stl", ".obj"):
        loader = {".dae": mg.DaeMeshGeometry, ".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry}[ext]
        return loader.from_file(path)
    return loadPrimitive(obj)


def _screw_axis(screw: np.ndarray, point: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """(direction, point on the axis nearest ``point``, rotational?) of a twist or wrench at ``point``.

    Twist [w; v]: axis along w through point + w x v / |w|^2 (a translation: along v).
    Wrench [m; f]: line of force along f through point + f x m / |f|^2 (a pure moment: along m).
    """
    if kind == "twist":
        primary, secondary = screw[:3], screw[3:]
    else:
        primary, secondary = screw[3:], screw[:3]
    n = np.linalg.norm(primary)
    if n > 1e-9 * max(np.linalg.norm(secondary), 1.0):
        return primary / n, point + np.cross(primary, secondary) / n ** 2, kind == "twist"
    return secondary / np.linalg.norm(secondary), point, kind != "twist"


def draw_screws(scene: Scene, root: str, mech: Mechanism, cfg: Configuration, chain, size: float) -> None:
    """A chain's twists of permission and restriction and wrenches of actuation and constraint.

    Rotations and moments are double-headed arrows along their axes; translations and forces
    single-headed, all through their points on the axis.
    """
    ee = _chain_ee(mech, chain)
    s = chain_screws(mech, cfg, chain, ee)
    rows = analysis_rows(mech.planar)
    r = cfg.reference_point(ee)
    names = chain.twist_names + [f"virtual{k + 1}" for k in range(s.restriction.shape[1])]
    for k, name in enumerate(names):
        real = k < chain.connectivity
        for kind, values, label in (("twist", s.twists[:, k], "permission" if real else "restriction"),
                                    ("wrench", s.inverse_jacobian[k], "actuation" if real else "constraint")):
            screw = np.zeros(6)
            screw[rows] = values
            if not np.any(screw):
                continue
            d, p, double = _screw_axis(screw, r, kind)
            length = 0.5 * size
            for part, geom, T in arrow_parts(p - d * length / 2, d, length, 0.004 * size, 2 if double else 1):
                scene.add(f"{root}/{label}/{name}/{part}", geom, material(SCREW_COLORS[label]), T)


def _chain_ee(mech: Mechanism, chain) -> str:
    for ee in mech.end_effectors.values():
        if chain.end == ee.link:
            return ee.name
    return next(iter(mech.end_effectors))


def draw_load(scene: Scene, root: str, mech: Mechanism, cfg: Configuration, w: LabelledVector, size: float) -> None:
    """The applied wrench at each reference point: the force as an arrow, the moment as a double arrow."""
    for ee in mech.end_effectors:
        screw = ee_screw(mech, w, ee)
        tail = cfg.reference_point(ee)
        for name, vector, color, heads in (("force", screw[3:], FORCE, 1), ("moment", screw[:3], MOMENT, 2)):
            if np.linalg.norm(vector) == 0:
                continue
            for part, geom, T in arrow_parts(tail, vector, 0.3 * size, 0.007 * size, heads):
                scene.add(f"{root}/{ee}/{name}/{part}", geom, material(color), T)


def draw_deflected(scene: Scene, root: str, mech: Mechanism, cfg: Configuration, d: Deflection, scale: float,
                   deflected: list, size: float, frames: int) -> None:
    """The deflected ghost (final frame) and its animation from the undeformed pose.

    With re-assembled chains (``deflected``, one configuration per frame) the whole stick
    figure moves; without, the end-effector bodies alone, moved rigidly by the finite twist.
    """
    from ..statics.deflection import displaced_pose
    segments = drawn_segments(mech, cfg, size)

    def parts_at(c: Configuration | None, s: float) -> dict[str, Part]:
        if c is not None:
            return mechanism_parts(mech, c, size, DEFLECTED, 0.5, skip_links=frozenset({0}), segments=segments)
        pose = displaced_pose(mech, cfg, d.twist, scale * s)
        moved = Configuration(cfg.q, pose.ee, cfg.reference_local, cfg.residual, cfg.residual_rotation,
                              cfg.pose_name, cfg.data)
        out = {}
        for ee in mech.end_effectors.values():
            out.update(ee_parts(mech, moved, ee, size, DEFLECTED, 0.5))
        return out

    sequence = [parts_at(cfg if deflected else None, 0.0)]
    sequence += [parts_at(deflected[k - 1] if deflected else None, k / frames) for k in range(1, frames + 1)]
    add_parts(scene, root, sequence[-1])
    for k, parts in enumerate(sequence):
        for name, part in parts.items():
            if part.moves:
                scene.animate(f"{root}/{name}", k, part.transform)


def draw_ellipsoids(scene: Scene, root: str, cfg: Configuration, ellipsoids: dict, size: float) -> None:
    """Translational and rotational stiffness ellipsoids at each reference point, largest semi-axis size/6.

    ``ellipsoids``: per end-effector, from its diagonal block of K (``ellipsoids.py``).
    """
    import meshcat.geometry as mg
    for ee, pair in ellipsoids.items():
        for e in pair:
            if not e.present:
                continue  # a constrained block (declared directions): no ellipsoid, not a zero one
            radii = e.radii * (size / 6 / e.radii.max()) if e.radii.max() > 0 else np.zeros(3)
            radii = np.maximum(radii, 0.004 * size)
            scene.add(f"{root}/{ee}/{e.kind}", mg.Ellipsoid(radii), material(ELLIPSOID_COLORS[e.kind], 0.25),
                      homogeneous(e.axes, cfg.reference_point(ee)))
