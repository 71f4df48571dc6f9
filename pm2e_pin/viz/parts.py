"""The geometry of an assembled configuration as scene parts (shapes and their transforms): the
chains' stick figure, joints coloured by role, closures, the base, the end-effector and terminal
bodies with their frames; and the palette every drawn element takes its colour from.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import spatial_twists
from ..model.mechanism import Mechanism
from .scene import (
    Scene,
    arrow_parts,
    homogeneous,
    material,
    rotation_taking_y_to,
    segment_transform,
    unit_segment,
)


ROLE_COLORS = {"actuated": 0xD62728, "passive_compliant": 0xFF7F0E, "zero_stiffness": 0x9A9A9A}
ROLE_TEXT = {"actuated": "actuated joint", "passive_compliant": "passive compliant joint",
             "zero_stiffness": "zero-stiffness joint"}
LINK, INTERNAL, BASE, BODY, EE, DEFLECTED = 0x4A6B8A, 0x2CA02C, 0x3A3A3A, 0x6B6B3A, 0xD4A017, 0xC000C0
CLOSURE = 0x17A589  # ball and point closures
FORCE, MOMENT = 0x111111, 0x8C564B
SCREW_COLORS = {"permission": 0x17BECF, "restriction": 0x7F7FBF, "actuation": 0xBCBD22, "constraint": 0xE377C2}
ELLIPSOID_COLORS = {"translational": 0x1F77B4, "rotational": 0x9467BD}


@dataclass(frozen=True)
class Part:
    """One node of a drawn mechanism: a shape (or a group, geometry None) and its transform."""

    geometry: object
    material: object
    transform: np.ndarray
    moves: bool = True  # False: fixed relative to its parent group (not animated)


def extent(mech: Mechanism, cfg: Configuration) -> tuple[float, np.ndarray]:
    """Size (largest side of the bounding box, m) and centre of the joint centres and EE points."""
    pts = [cfg.data.oMi[j.joint_id].translation for c in mech.chains for j in c.joints]
    pts += [cfg.data.oMf[c.tip_frame].translation for c in mech.chains]
    pts += [cfg.reference_point(ee) for ee in mech.end_effectors]
    pts = np.array(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return max(float((hi - lo).max()), 1e-3), (lo + hi) / 2


def chain_points(cfg: Configuration, chain) -> list[np.ndarray]:
    """Joint centres of a chain, base to tip, then its last frame (the attachment point)."""
    return [cfg.data.oMi[j.joint_id].translation.copy() for j in chain.joints] + \
        [cfg.data.oMf[chain.tip_frame].translation.copy()]


def joint_marker(joint, axis: np.ndarray, centre: np.ndarray, size: float, color: int) -> Part:
    """A revolute as a short cylinder along its axis, a prismatic as a sleeve along its direction."""
    import meshcat.geometry as mg
    R = rotation_taking_y_to(axis)
    if joint.kind == "prismatic":
        return Part(mg.Box((0.06 * size, 0.14 * size, 0.06 * size)), material(color), homogeneous(R, centre))
    return Part(mg.Cylinder(0.07 * size, 0.028 * size), material(color), homogeneous(R, centre))


def mechanism_parts(mech: Mechanism, cfg: Configuration, size: float, color: int | None = None,
                    opacity: float = 1.0, skip_links: frozenset = frozenset(),
                    segments: dict | None = None) -> dict[str, Part]:
    """The stick figure of the mechanism at ``cfg``: chain links, joints, base, bodies, EE bodies.

    ``color`` None: legs, internal chains, base, bodies and EE in their own colours and joints
    by role; otherwise everything in ``color`` (the deflected ghost). ``skip_links``: joint ids
    whose child link has URDF visuals. ``segments``: which chain segments to draw (default: the
    non-degenerate ones at ``cfg``), so that the deflected frames keep the same nodes.
    """
    import meshcat.geometry as mg
    r = (0.011 if color is None else 0.006) * size
    parts: dict[str, Part] = {}
    segments = segments or drawn_segments(mech, cfg, size)
    for chain in mech.chains:
        pts = chain_points(cfg, chain)
        S = spatial_twists(mech, cfg, chain)
        link_mat = material(color or (LINK if is_leg(mech, chain) else INTERNAL), opacity)
        for k, j in enumerate(chain.joints):
            if k in segments[chain.name] and j.joint_id not in skip_links:
                parts[f"chains/{chain.name}/link{k}"] = Part(unit_segment(r), link_mat,
                                                             segment_transform(pts[k], pts[k + 1]))
            axis = S[:3, k] if j.kind == "revolute" else S[3:, k]
            centre = (joint_origin(mech, cfg, j) + pts[k]) / 2 if j.kind == "prismatic" else pts[k]
            parts[f"joints/{j.name}"] = (joint_marker(j, axis, centre, size, ROLE_COLORS[j.role.role]) if color is None
                                         else Part(mg.Sphere(0.012 * size), link_mat, homogeneous(None, centre)))
    parts.update(closure_parts(mech, cfg, size, color, opacity))
    if 0 not in skip_links:
        parts.update(base_parts(mech, cfg, size, color or BASE, opacity))
    for body in terminal_links(mech):
        parts.update(body_parts(mech, cfg, body.name, f"bodies/{body.name}", cfg.data.oMf[body.frame_id], size,
                                color or BODY, opacity))
    for ee in mech.end_effectors.values():
        parts.update(ee_parts(mech, cfg, ee, size, color or EE, opacity))
    return parts


def closure_parts(mech: Mechanism, cfg: Configuration, size: float, color: int | None,
                  opacity: float) -> dict[str, Part]:
    """Ball closures as a sphere at their point, point closures (a pin in the plane) as a short
    cylinder along z: ``closures/<chain>``."""
    import meshcat.geometry as mg
    parts = {}
    for chain in mech.chains:
        if chain.pair_dofs == 0:
            continue
        p = cfg.data.oMf[chain.tip_frame].translation
        mat = material(color or CLOSURE, opacity)
        if chain.pair_dofs == 3:
            parts[f"closures/{chain.name}"] = Part(mg.Sphere(0.035 * size), mat, homogeneous(None, p))
        else:
            parts[f"closures/{chain.name}"] = Part(mg.Cylinder(0.05 * size, 0.03 * size), mat,
                                                   homogeneous(rotation_taking_y_to(np.array([0.0, 0.0, 1.0])), p))
    return parts


def is_leg(mech: Mechanism, chain) -> bool:
    """A chain from the base (a leg); the others are internal chains between two bodies (PM2E)."""
    return chain.start == mech.source.tree.root


def terminal_links(mech: Mechanism) -> list:
    """The floating bodies that are not end-effectors (a PM2E's intermediate terminal links)."""
    ee_links = {ee.link for ee in mech.end_effectors.values()}
    return [b for b in mech.bodies.values() if not b.is_base and b.name not in ee_links]


def drawn_segments(mech: Mechanism, cfg: Configuration, size: float) -> dict[str, list[int]]:
    out = {}
    for chain in mech.chains:
        pts = chain_points(cfg, chain)
        out[chain.name] = [i for i in range(len(pts) - 1) if np.linalg.norm(pts[i + 1] - pts[i]) > 1e-6 * size]
    return out


def joint_origin(mech: Mechanism, cfg: Configuration, joint) -> np.ndarray:
    """Where a joint sits on its parent link (world): fixed on the parent, also for a prismatic."""
    return (cfg.data.oMi[mech.model.parents[joint.joint_id]] * mech.model.jointPlacements[joint.joint_id]).translation


def attachment_points(mech: Mechanism, cfg: Configuration, link: str, size: float) -> list[np.ndarray]:
    """Where chains meet a body (world): the tips of those that end on it, the first joints of
    those that start on it, in chain order, each point once (closer than 1e-6 size: the same)."""
    pts = [cfg.data.oMf[c.tip_frame].translation.copy() for c in mech.chains if c.end == link]
    pts += [joint_origin(mech, cfg, c.base_joint).copy() for c in mech.chains if c.start == link]
    out: list[np.ndarray] = []
    for p in pts:
        if all(np.linalg.norm(p - q) > 1e-6 * size for q in out):
            out.append(p)
    return out


def _ring(points: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    if len(points) < 2:
        return []
    if len(points) == 2:
        return [(points[0], points[1])]
    return [(points[k], points[(k + 1) % len(points)]) for k in range(len(points))]


def base_parts(mech: Mechanism, cfg: Configuration, size: float, color: int, opacity: float) -> dict[str, Part]:
    """The base as a ring through the legs' first joints (fixed)."""
    import meshcat.geometry as mg
    pts = attachment_points(mech, cfg, mech.source.tree.root, size)
    mat = material(color, opacity)
    parts = {f"base/edge{k}": Part(unit_segment(0.008 * size), mat, segment_transform(a, b), moves=False)
             for k, (a, b) in enumerate(_ring(pts))}
    for k, p in enumerate(pts):
        parts[f"base/mount{k}"] = Part(mg.Box((0.05 * size,) * 3), mat, homogeneous(None, p), moves=False)
    return parts


def body_parts(mech: Mechanism, cfg: Configuration, link: str, path: str, M: pin.SE3, size: float, color: int,
               opacity: float) -> dict[str, Part]:
    """A body: a group placed at ``M`` holding its outline through its attachment points at ``cfg``
    (``M`` is its placement at ``cfg``, or that placement moved: the displaced end-effector)."""
    parts = {path: Part(None, None, M.homogeneous)}
    own = cfg.data.oMf[mech.model.getFrameId(link)]
    local = [own.actInv(p) for p in attachment_points(mech, cfg, link, size)]
    mat = material(color, opacity)
    for k, (a, b) in enumerate(_ring(local)):
        parts[f"{path}/edge{k}"] = Part(unit_segment(0.014 * size), mat, segment_transform(a, b), moves=False)
    return parts


def frame_parts(path: str, length: float, radius: float, opacity: float) -> dict[str, Part]:
    """A coordinate frame: x, y, z arrows in red, green, blue (fixed in its group)."""
    parts = {}
    for k, (axis, rgb) in enumerate(zip(np.eye(3), (0xE41A1C, 0x4DAF4A, 0x377EB8))):
        for name, geom, T in arrow_parts(np.zeros(3), axis, length, radius):
            parts[f"{path}/{'xyz'[k]}_{name}"] = Part(geom, material(rgb, opacity), T, moves=False)
    return parts


def ee_parts(mech: Mechanism, cfg: Configuration, ee, size: float, color: int, opacity: float) -> dict[str, Part]:
    """An end-effector body: a group at its placement holding its outline, frame, reference point
    and, where the model has one, its measurement frame (``measurement``, a group in the EE frame)."""
    import meshcat.geometry as mg
    base = f"ee/{ee.name}"
    parts = body_parts(mech, cfg, ee.link, base, cfg.ee[ee.name], size, color, opacity)
    parts.update(frame_parts(f"{base}/frame", 0.15 * size, 0.005 * size, opacity))
    parts[f"{base}/reference"] = Part(mg.Sphere(0.02 * size), material(color, opacity),
                                      homogeneous(None, cfg.reference_local[ee.name]), moves=False)
    if ee.measurement is not None:
        xyz, rpy = ee.measurement
        parts[f"{base}/measurement"] = Part(None, None, homogeneous(pin.rpy.rpyToMatrix(*rpy), xyz), moves=False)
        parts.update(frame_parts(f"{base}/measurement", 0.1 * size, 0.0025 * size, opacity))
    return parts


def add_parts(scene: Scene, root: str, parts: dict[str, Part]) -> None:
    for name, part in parts.items():
        if part.geometry is None:
            scene.set_transform(f"{root}/{name}", part.transform)
        else:
            scene.add(f"{root}/{name}", part.geometry, part.material, part.transform)
