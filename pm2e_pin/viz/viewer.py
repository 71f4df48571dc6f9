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

from ..errors import Pm2eError
from ..files import write_atomic
from ..kinematics.assembly import Configuration, assemble, home_configuration
from ..labelled import LabelledVector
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
from ..statics.options import AnalysisOptions
from ..statics.result import StiffnessResult
from .scene import (
    Scene,
    homogeneous,
    text_panel,
)
from .drawing import Message, draw_deflected, draw_ellipsoids, draw_load, draw_mechanism, draw_screws
from .parts import (CLOSURE, DEFLECTED, EE, ELLIPSOID_COLORS, FORCE, INTERNAL, ROLE_COLORS, ROLE_TEXT, SCREW_COLORS,
                    extent, is_leg)


ROOT = "/meshcat/pm2e"
CAMERA = "/Cameras/default/rotated/<object>"

FRAMES = 20  # animation key frames from no load to full load
WRAP = 64  # legend characters per line
LEGEND_HEIGHT = 0.72  # of the camera's view at distance 1 (about 1.5 high)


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
        options = _guard(messages, lambda: AnalysisOptions(loading=loading, structural=structural))
        v.result = None if options is None else _guard(messages, lambda: stiffness(mech, cfg, options))
        w = _guard(messages, lambda: _wrench(mech, wrench, ee_wrenches))
        if v.result is not None:
            v.ellipsoids = {ee: stiffness_ellipsoids(v.result.K, ee_prefix(mech, ee), size)
                            for ee in mech.end_effectors}
            draw_ellipsoids(v.scene, f"{ROOT}/ellipsoids", cfg, v.ellipsoids, size)
            if w is not None:
                _deflect(v, w, scale, size, frames, nonlinear, options)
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


def _deflect(v: View, w: LabelledVector, scale: float | None, size: float, frames: int, nonlinear: bool,
             options: AnalysisOptions) -> None:
    mech, cfg = v.mechanism, v.configuration
    d = _guard(v.messages, lambda: deflection(mech, v.result, w))
    if d is None:
        return
    if nonlinear:
        solved = _guard(v.messages, lambda: _solved(mech, cfg, w, frames, options))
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


def _solved(mech: Mechanism, cfg: Configuration, w: LabelledVector, frames: int, options: AnalysisOptions):
    """The large deflection under ``w`` in ``frames`` increments (the elastic model of ``options``),
    its path with kinematics to draw."""
    from ..kinematics.assembly import with_kinematics
    from ..statics.large_deflection import deflect
    from ..statics.loads import Loads
    loads = Loads({ee: ee_screw(mech, w, ee) for ee in mech.end_effectors})
    d = deflect(mech, cfg, options.replace(loads=loads), frames)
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
