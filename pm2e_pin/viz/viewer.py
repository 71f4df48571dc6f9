"""See it: the mechanism, its screws, a load and its deflection in meshcat.

    import pm2e_pin as pm
    from pm2e_pin import viz
    mech = pm.load_mechanism("models/mechanism_I.urdf")
    v = viz.view(mech, "I-a", wrench="fx=1,mz=0.01", chain="leg1")
    v.deflection.twist          # dx = K^-1 w, labelled rz x y (rad, m)
    v.write_html("I-a.html")    # a self-contained page
    v.show()                    # a live meshcat viewer on 127.0.0.1; v.notebook() for a notebook cell

    pm2e = pm.load_mechanism("models/mechanism_IV.urdf")   # two end-effectors: one wrench each
    v = viz.view(pm2e, "IV-a", ee_wrenches=("fz=-1", "fz=-1"))
    v.deflection.twist          # dx = K^-1 w with the 12x12 K, labelled e1.rx ... e2.z

The scene (all under ``/meshcat/pm2e``, world coordinates of the model):

- ``mechanism/``: the assembled mechanism: URDF visuals where the model has them, otherwise
  cylinders between joint centres (``chains/<chain>/link<k>``: legs, and a PM2E's internal
  chains in their own colour), the base (``base/``), each end-effector body as a group placed
  at its pose (``ee/<name>``, with its outline through the chains' attachment points, its frame,
  reference point and measurement frame ``measurement`` if the model has one), a PM2E's other
  terminal links likewise (``bodies/<link>``), and every joint coloured by role
  (``joints/<joint>``);
- ``screws/<chain>/``: optionally one chain's twists of permission and restriction and its
  wrenches of actuation and constraint, as screw axes through their points;
- ``load/<ee>/force`` and ``moment``: the applied wrench at each reference point;
- ``deflected/``: the end-effector(s) moved by ``scale`` times dx = K^-1 w and, where the
  joints can reach that pose, the re-assembled chains; animated from no load to full load;
- ``ellipsoids/<ee>/translational`` and ``rotational``: the stiffness ellipsoids of each
  end-effector (from its diagonal block of K, ``ellipsoids.py``);
- a legend panel fixed in the camera view: colours, the amplification, messages.

Bad input (an unknown pose, a malformed wrench, a singular K) becomes a :class:`Message`;
the scene still shows the undeformed mechanism (at the home pose if the pose is unusable).
"""
from __future__ import annotations

import contextlib
import io
import os
import textwrap
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from ..errors import Pm2eError
from ..files import quiet_stderr, write_atomic
from ..kinematics.assembly import Configuration, assemble, home_configuration
from ..kinematics.jacobians import chain_screws, spatial_twists
from ..labelled import LabelledVector, analysis_rows
from ..model.file_format import example_robot_data_dir, package_dirs_for
from ..model.mechanism import Mechanism
from ..model.poses import Pose
from ..statics.cartesian import stiffness
from ..statics.deflection import (
    WRENCH_NAMES,
    Deflection,
    applied_wrench,
    deflected_configurations,
    deflection,
    ee_prefix,
    ee_screw,
)
from ..statics.ellipsoids import stiffness_ellipsoids
from ..statics.result import StiffnessResult
from .scene import (
    Scene,
    arrow_parts,
    homogeneous,
    material,
    rotation_taking_y_to,
    segment_transform,
    text_panel,
    unit_segment,
)

ROOT = "/meshcat/pm2e"
CAMERA = "/Cameras/default/rotated/<object>"
ROLE_COLORS = {"actuated": 0xD62728, "passive_compliant": 0xFF7F0E, "zero_stiffness": 0x9A9A9A}
ROLE_TEXT = {"actuated": "actuated joint", "passive_compliant": "passive compliant joint",
             "zero_stiffness": "zero-stiffness joint"}
LINK, INTERNAL, BASE, BODY, EE, DEFLECTED = 0x4A6B8A, 0x2CA02C, 0x3A3A3A, 0x6B6B3A, 0xD4A017, 0xC000C0
CLOSURE = 0x17A589  # ball and point closures
FORCE, MOMENT = 0x111111, 0x8C564B
SCREW_COLORS = {"permission": 0x17BECF, "restriction": 0x7F7FBF, "actuation": 0xBCBD22, "constraint": 0xE377C2}
ELLIPSOID_COLORS = {"translational": 0x1F77B4, "rotational": 0x9467BD}
FRAMES = 20  # animation key frames from no load to full load
WRAP = 64  # legend characters per line
LEGEND_HEIGHT = 0.72  # of the camera's view at distance 1 (about 1.5 high)


@dataclass(frozen=True)
class Message:
    level: str  # "error" (the input was not used) or "warning"
    text: str


@dataclass
class View:
    """What :func:`view` built: the scene and the analysis it shows."""

    mechanism: Mechanism
    configuration: Configuration
    scene: Scene
    result: StiffnessResult | None = None
    deflection: Deflection | None = None
    scale: float | None = None
    deflected: list = field(default_factory=list)  # re-assembled configurations, frame by frame
    messages: list = field(default_factory=list)
    ellipsoids: dict = field(default_factory=dict)  # ee name -> (translational, rotational) StiffnessEllipsoid

    @property
    def errors(self) -> list[Message]:
        return [m for m in self.messages if m.level == "error"]

    def html(self) -> str:
        return self.scene.html(f"pm2e view: {self.mechanism.name}")

    def write_html(self, path: str | os.PathLike) -> None:
        """Write the page (atomically: a temporary file renamed over ``path``); a path that
        cannot be written raises :class:`~pm2e_pin.errors.Pm2eError` naming it."""
        write_atomic(path, self.html(), "page")

    def show(self, vis=None):
        """Send the scene to a meshcat viewer (default: a new server on 127.0.0.1) and return it."""
        if vis is None:
            import meshcat

            from .meshcat_server import start
            _, zmq_url, _ = start()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL; callers do
                vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis.delete()
        self.scene.send(vis)
        return vis

    def notebook(self, height: int = 500):
        """The static page in an iframe, for a Jupyter cell."""
        import html as html_lib

        from IPython.display import HTML
        return HTML(f'<iframe srcdoc="{html_lib.escape(self.html())}" style="width: 100%; height: {height}px; '
                    'border: none"></iframe>')


# ----------------------------------------------------------------------------- the view


def view(mech: Mechanism, pose: str | Pose | None = None, wrench: str | LabelledVector | None = None,
         ee_wrenches: tuple = (), scale: float | None = None, loading: str = "thesis", structural: bool = True,
         chain: str | None = None, frames: int = FRAMES, nonlinear: bool = False) -> View:
    """Build the scene of ``mech`` at ``pose`` (a name, a :class:`Pose`, default the home pose).

    ``wrench``: the external wrench on the end-effector, ``"fx=..,fy=..,mz=.."`` (N, N m) or a
    labelled vector on K's axes (``e1.* e2.*`` for a PM2E); ``ee_wrenches``: a PM2E's
    ``(ee1 text, ee2 text)``, each as ``wrench`` (None or empty: zero).
    ``scale``: the amplification of the drawn deflection (default: its largest displacement
    drawn as a tenth of the mechanism's size). ``chain``: the chain whose screws are drawn.
    ``nonlinear``: draw the solved large deflection under the wrench (the elastic model's
    equilibrium reached in ``frames`` increments, :func:`pm2e_pin.statics.large_deflection.deflect`),
    as it is, instead of the amplified linear one.
    """
    messages: list[Message] = []
    if nonlinear and scale is not None:
        messages.append(Message("error", "scale: the solved deflection (nonlinear) is drawn as it is, not amplified; "
                                "ignoring the scale"))
        scale = None
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        messages.append(Message("error", f"scale: {scale!r} is not a positive finite amplification; using the "
                                "default"))
        scale = None
    cfg, pose_ok = _configuration(mech, pose, messages)
    v = View(mech, cfg, Scene(), messages=messages)
    size, centre = extent(mech, cfg)
    draw_mechanism(v.scene, f"{ROOT}/mechanism", mech, cfg, size, visuals=True, messages=messages)
    if chain is not None:
        _guard(messages, lambda: draw_screws(v.scene, f"{ROOT}/screws/{chain}", mech, cfg, _chain(mech, chain), size))
    if pose_ok:
        v.result = _guard(messages, lambda: stiffness(mech, cfg, loading, structural=structural))
        w = _guard(messages, lambda: _wrench(mech, wrench, ee_wrenches))
        if v.result is not None:
            v.ellipsoids = {ee: stiffness_ellipsoids(v.result.K, ee_prefix(mech, ee), size)
                            for ee in mech.end_effectors}
            draw_ellipsoids(v.scene, f"{ROOT}/ellipsoids", cfg, v.ellipsoids, size)
            if w is not None:
                _deflect(v, w, scale, size, frames, nonlinear, structural)
    draw_legend(v)
    set_camera(v.scene, mech, size, centre)
    return v


def _guard(messages: list, make):
    try:
        return make()
    except Pm2eError as exc:
        messages.append(Message("error", str(exc)))
        return None


def _chain(mech: Mechanism, name: str):
    try:
        return mech.chain(name)
    except KeyError:
        known = ", ".join(c.name for c in mech.chains)
        raise Pm2eError(mech.files, f"chain '{name}'", f"unknown chain (known: {known})") from None


def _configuration(mech: Mechanism, pose, messages: list) -> tuple[Configuration, bool]:
    """The assembled pose, or the home configuration with an error message if it fails."""
    try:
        return (home_configuration(mech) if pose is None else assemble(mech, pose)), True
    except Pm2eError as exc:
        home = home_configuration(mech)
        messages.append(Message("error", f"{exc}; showing the home pose '{home.pose_name}' without analysis"))
        return home, False


def _wrench(mech: Mechanism, wrench, ee_wrenches) -> LabelledVector | None:
    if isinstance(wrench, LabelledVector):
        return wrench
    return applied_wrench(mech, wrench, tuple(ee_wrenches))


def _deflect(v: View, w: LabelledVector, scale: float | None, size: float, frames: int, nonlinear: bool = False,
             structural: bool = True) -> None:
    mech, cfg = v.mechanism, v.configuration
    d = _guard(v.messages, lambda: deflection(mech, v.result, w))
    if d is None:
        return
    if nonlinear:
        solved = _guard(v.messages, lambda: _solved(mech, cfg, w, frames, structural))
        if solved is None:
            return
        d, v.deflected, v.scale = replace(d, twist=solved.displacement, solved=True), solved.path, 1.0
    v.deflection = d
    if d.warning:
        v.messages.append(Message("warning", d.warning))
    draw_load(v.scene, f"{ROOT}/load", mech, cfg, w, size)
    if not nonlinear:
        v.scale = scale if scale is not None else auto_scale(mech, d.twist, size)
        try:
            v.deflected = deflected_configurations(mech, cfg, d.twist, v.scale, frames)
        except Pm2eError as exc:
            v.messages.append(Message("warning", not_reassembled_text(mech, exc.problem)))
    draw_deflected(v.scene, f"{ROOT}/deflected", mech, cfg, d, v.scale, v.deflected, size, frames)


def _solved(mech: Mechanism, cfg: Configuration, w: LabelledVector, frames: int, structural: bool):
    """The large deflection under ``w`` in ``frames`` increments, its path with kinematics to draw."""
    from ..kinematics.assembly import with_kinematics
    from ..statics.large_deflection import deflect
    from ..statics.loads import Loads
    d = deflect(mech, cfg, Loads({ee: ee_screw(mech, w, ee) for ee in mech.end_effectors}), frames, structural)
    return replace(d, path=tuple(with_kinematics(mech, c) for c in d.path))


def not_reassembled_text(mech: Mechanism, problem: str) -> str:
    """Why the deflected chains are missing: the joints cannot reach the displaced pose(s)."""
    several = len(mech.end_effectors) > 1
    chains = "legs and internal chains" if any(not is_leg(mech, c) for c in mech.chains) else "legs"
    return (f"{chains} not re-assembled at the deflected pose{'s' if several else ''} ({problem}): the deflection "
            "includes directions only structural deformation allows; showing the displaced end-effector"
            f"{'s' if several else ''} alone")


def auto_scale(mech: Mechanism, twist: LabelledVector, size: float) -> float:
    """Amplification that draws the largest displacement (rotations times the size) as size / 10."""
    largest = max((np.linalg.norm(ee_screw(mech, twist, ee)[3:]) + size * np.linalg.norm(ee_screw(mech, twist, ee)[:3])
                   for ee in mech.end_effectors), default=0.0)
    return float(0.1 * size / largest) if largest > 0 else 1.0


# ----------------------------------------------------------------------------- geometry of a configuration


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


# ----------------------------------------------------------------------------- drawing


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


# ----------------------------------------------------------------------------- legend and camera


def legend_lines(v: View) -> list[tuple[str, int | None]]:
    mech, cfg = v.mechanism, v.configuration
    pose = cfg.label
    lines: list[tuple[str, int | None]] = [(f"{mech.name}, {pose}", None)]
    roles = sorted({j.role.role for c in mech.chains for j in c.joints}, key=list(ROLE_COLORS).index)
    lines += [(ROLE_TEXT[r], ROLE_COLORS[r]) for r in roles]
    if not all(is_leg(mech, c) for c in mech.chains):
        lines.append(("internal chains (the loop between terminal links)", INTERNAL))
    kinds = sorted({c.loop.kind for c in mech.chains if c.pair_dofs})
    if kinds:
        lines.append((" and ".join({"ball": "ball closures (spheres)", "point": "point closures (pins)"}[k]
                                   for k in kinds), CLOSURE))
    lines.append(("end-effector frames (x, y, z: red, green, blue), reference points", EE))
    for ee, axes in mech.directions.items():
        lines.append((f"{ee}: directions {' '.join(axes)}; the others constrained (not in K)", None))
    if any(ee.measurement is not None for ee in mech.end_effectors.values()):
        lines.append(("thin frames: measurement frames", None))
    if v.scene.paths(f"{ROOT}/screws/"):
        chain = v.scene.paths(f"{ROOT}/screws/")[0].split("/")[4]
        lines += [(f"{kind} of {chain}", SCREW_COLORS[label]) for kind, label in
                  (("twists of permission", "permission"), ("twists of restriction", "restriction"),
                   ("wrenches of actuation", "actuation"), ("wrenches of constraint", "constraint"))]
    several = len(mech.end_effectors) > 1
    if v.deflection is not None:
        names = {a: n for n, a in WRENCH_NAMES.items()}
        w = v.deflection.wrench
        applied = ", ".join(f"{a.rpartition('.')[0] + '.' if '.' in a else ''}{names[a.split('.')[-1]]}={x:g}"
                            for a, x in zip(w.axes, w.values) if x)
        lines.append((f"applied wrench (N m, N): {applied or 'zero'}", FORCE))
        lines.append(("deflected as solved (the elastic model's equilibrium under the wrench, not amplified)"
                      if v.deflection.solved else f"deflected, amplified x {v.scale:.3g}: dx = K^-1 w", DEFLECTED))
        for ee in mech.end_effectors:
            lines += [(text, None) for text in textwrap.wrap(f"dx: {v.deflection.text(ee_prefix(mech, ee))}", WRAP)]
    for ee, pair in v.ellipsoids.items():
        for e in pair:
            if not e.present:
                continue
            values = ", ".join(f"{x:.4g}" for x in e.values if x != 0) or "0"
            lines.append((f"{e.kind} stiffness ellipsoid{' of ' + ee if several else ''}: {values} {e.unit}",
                          ELLIPSOID_COLORS[e.kind]))
    for m in v.messages:
        color = 0xD62728 if m.level == "error" else 0xFF7F0E
        for k, text in enumerate(textwrap.wrap(f"{m.level}: {m.text}", WRAP)):
            lines.append((text, color if k == 0 else None))
    return lines


def draw_legend(v: View) -> None:
    """The legend as a panel fixed in the camera view (top left), at most LEGEND_HEIGHT tall."""
    lines = legend_lines(v)
    height = min(0.045 * len(lines), LEGEND_HEIGHT)
    geometry, mat = text_panel(lines, height)
    T = homogeneous(None, (-1.05 + geometry.width / 2, 0.68 - height / 2, -1.0))
    v.scene.add(f"{CAMERA}/pm2e-legend", geometry, mat, T)


def set_camera(scene: Scene, mech: Mechanism, size: float, centre: np.ndarray) -> None:
    """Look at the mechanism: meshcat orbits the world origin, so the scene is shifted by -centre."""
    scene.set_transform("/meshcat", homogeneous(None, -centre))
    scene.set_transform("/Axes", homogeneous(None, -centre))
    scene.set_transform("/Grid", homogeneous(None, -centre))
    offset = np.array([0.0, -0.3, 0.95]) if mech.planar else np.array([0.9, -1.1, 0.7])
    x, y, z = offset * size
    scene.set_property(CAMERA, "position", [float(x), float(z), float(-y)])  # the camera's frame is y-up
    scene.set_property("/Background", "top_color", [1.0, 1.0, 1.0])
    scene.set_property("/Background", "bottom_color", [0.82, 0.84, 0.87])
