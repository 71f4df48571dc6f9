"""A meshcat scene recorded as data: shown live, written as a static page, or inspected by tests.

:class:`Scene` keeps the meshcat commands (objects, transforms, properties, one animation)
in path order, as meshcat's own server does, so that

- :meth:`Scene.send` replays them to a live ``meshcat.Visualizer``;
- :meth:`Scene.html` writes a self-contained page (meshcat's viewer script and every command
  inlined, applied synchronously when the page loads: no server, no network);
- tests read the transforms that are drawn (:meth:`Scene.transform`) instead of pixels.

The shapes meshcat 0.3.2 lacks are built here from its primitives: segments and arrows from
``Cylinder`` (a cone is ``radiusTop=0``), a flat panel for text rendered with Pillow.
"""
from __future__ import annotations

import base64
import html as html_lib
import io
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation, AnimationClip
from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
from meshcat.path import Path

VIEWER_JS = FilePath(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
Y = np.array([0.0, 1.0, 0.0])


@dataclass
class _Node:
    object: object = None
    transform: np.ndarray | None = None
    properties: list = field(default_factory=list)


class Scene:
    """meshcat commands by path (``/meshcat/...``, ``/Cameras/...``), in the order given."""

    def __init__(self):
        self._nodes: dict[str, _Node] = {}
        self._clips: dict[str, AnimationClip] = {}
        self.fps = 10

    # ------------------------------------------------------------------ recording
    def _node(self, path: str) -> _Node:
        return self._nodes.setdefault(path, _Node())

    def add(self, path: str, geometry, material, transform: np.ndarray | None = None) -> None:
        self._node(path).object = mg.Mesh(geometry, material)
        if transform is not None:
            self.set_transform(path, transform)

    def set_transform(self, path: str, transform: np.ndarray) -> None:
        self._node(path).transform = np.array(transform, dtype=float)

    def set_property(self, path: str, key: str, value) -> None:
        self._node(path).properties.append((key, value))

    def animate(self, path: str, frame: int, transform: np.ndarray) -> None:
        """Key frame ``frame`` of the node's transform (position, orientation and scale)."""
        clip = self._clips.setdefault(path, AnimationClip(fps=self.fps))
        position, quaternion, scale = decompose(transform)
        clip.set_property(frame, "position", "vector3", position)
        clip.set_property(frame, "quaternion", "quaternion", quaternion)
        clip.set_property(frame, "scale", "vector3", scale)

    # ------------------------------------------------------------------ reading
    def paths(self, prefix: str = "") -> list[str]:
        return [p for p in self._nodes if p.startswith(prefix)]

    def transform(self, path: str) -> np.ndarray:
        t = self._nodes[path].transform
        return np.eye(4) if t is None else t.copy()

    def has_object(self, path: str) -> bool:
        return path in self._nodes and self._nodes[path].object is not None

    def object(self, path: str) -> mg.Mesh:
        """The meshcat object at ``path`` (``.geometry``, ``.material``)."""
        return self._nodes[path].object

    def animated(self) -> list[str]:
        return list(self._clips)

    def key_frames(self, path: str) -> list[np.ndarray]:
        """The animated transforms of a node, frame by frame."""
        tracks = self._clips[path].tracks
        out = []
        for p, q, s in zip(tracks["position"].values, tracks["quaternion"].values, tracks["scale"].values):
            T = np.eye(4)
            T[:3, :3] = pin.Quaternion(q[3], *q[:3]).toRotationMatrix() * np.asarray(s)[None, :]
            T[:3, 3] = p
            out.append(T)
        return out

    # ------------------------------------------------------------------ output
    def commands(self) -> list:
        out = []
        for path, node in self._nodes.items():
            mpath = Path(tuple(filter(None, path.split("/"))))
            if node.object is not None:
                out.append(SetObject(node.object, path=mpath))
            for key, value in node.properties:
                out.append(SetProperty(key, value, mpath))
            if node.transform is not None:
                out.append(SetTransform(node.transform, mpath))
        if self._clips:
            animation = Animation(default_framerate=self.fps)
            animation.clips = {Path(tuple(filter(None, p.split("/")))): c for p, c in self._clips.items()}
            out.append(SetAnimation(animation, play=False))
        return out

    def send(self, vis: meshcat.Visualizer) -> None:
        """Replay every command to a live viewer."""
        for cmd in self.commands():
            vis.window.send(cmd)

    def html(self, title: str = "pm2e") -> str:
        """A self-contained page: meshcat's viewer and the commands, applied when it loads."""
        packed = [base64.b64encode(umsgpack.packb(c.lower())).decode("ascii") for c in self.commands()]
        commands = ",\n".join(f'"{p}"' for p in packed)
        return _PAGE.format(title=html_lib.escape(title), viewer=VIEWER_JS.read_text(), commands=commands)


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var pm2eCommands = [
{commands}
];
for (const text of pm2eCommands) {{
  const raw = atob(text);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}}
</script>
</body>
</html>
"""


# ----------------------------------------------------------------------------- transforms


def decompose(T: np.ndarray) -> tuple[list, list, list]:
    """Position, quaternion ``[x, y, z, w]`` and per-axis scale of a 4x4 transform."""
    scale = np.linalg.norm(T[:3, :3], axis=0)
    R = T[:3, :3] / np.where(scale > 0, scale, 1.0)[None, :]
    q = pin.Quaternion(R)
    return list(map(float, T[:3, 3])), [float(q.x), float(q.y), float(q.z), float(q.w)], list(map(float, scale))


def rotation_taking_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix whose second column is the unit vector of ``direction``."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(d, helper)
    x /= np.linalg.norm(x)
    return np.column_stack((x, d, np.cross(x, d)))


def homogeneous(R: np.ndarray | None = None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def segment_transform(a, b) -> np.ndarray:
    """Transform of a unit-height cylinder (axis y, centred) so that it spans points a to b."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b - a))
    R = rotation_taking_y_to(b - a) if length > 0 else np.eye(3)
    T = homogeneous(R, (a + b) / 2)
    T[:3, 1] *= length
    return T


# ----------------------------------------------------------------------------- shapes


def material(color: int, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    return mg.MeshLambertMaterial(color=color, opacity=opacity)


def unit_segment(radius: float) -> mg.Cylinder:
    """A cylinder of height 1 (place it with :func:`segment_transform`)."""
    return mg.Cylinder(1.0, radius)


def arrow_parts(tail, vector, length: float, radius: float, heads: int = 1) -> list[tuple[str, object, np.ndarray]]:
    """An arrow of ``length`` from ``tail`` along ``vector``: a shaft and ``heads`` cones.

    Two heads (a double arrow) mark a moment or a rotation axis. Returns (name, geometry,
    transform) triples.
    """
    tail = np.asarray(tail, dtype=float)
    d = np.asarray(vector, dtype=float) / np.linalg.norm(vector)
    head = min(6 * radius, length / 3)
    R = rotation_taking_y_to(d)
    shaft_end = tail + d * (length - head * heads)
    parts = [("shaft", unit_segment(radius), segment_transform(tail, shaft_end))]
    for k in range(heads):
        centre = shaft_end + d * head * (k + 0.5)
        parts.append((f"head{k}", mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.5 * radius),
                      homogeneous(R, centre)))
    return parts


class PlaneGeometry(mg.Geometry):
    """three.js ``PlaneGeometry`` (meshcat 0.3.2 has no Python class for it): x by y, facing +z."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data):
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height,
                "widthSegments": 1, "heightSegments": 1}


def text_panel(lines: list[tuple[str, int | None]], height: float):
    """A panel of text lines (each with an optional colour swatch), ``height`` tall.

    Returns (geometry, material): a plane textured with a PNG drawn by Pillow, drawn on top
    of the scene (no depth test).
    """
    png, aspect = text_png(lines)
    texture = mg.ImageTexture(mg.PngImage(png))
    mat = mg.MeshBasicMaterial(color=0xFFFFFF, map=texture, transparent=True, depthTest=False)
    return PlaneGeometry(height * aspect, height), mat


def text_png(lines: list[tuple[str, int | None]], font_px: int = 28) -> tuple[bytes, float]:
    from PIL import Image, ImageDraw, ImageFont
    try:
        font = ImageFont.load_default(size=font_px)
    except TypeError:  # Pillow < 10.1: the bitmap font
        font = ImageFont.load_default()
    pad, line_h, swatch = 12, int(font_px * 1.35), font_px
    probe = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
    width = max((probe.textlength(text, font=font) for text, _ in lines), default=0)
    size = (int(width) + 3 * pad + swatch, pad * 2 + line_h * len(lines))
    img = Image.new("RGBA", size, (255, 255, 255, 215))
    draw = ImageDraw.Draw(img)
    for k, (text, color) in enumerate(lines):
        y = pad + k * line_h
        if color is not None:
            rgb = ((color >> 16) & 255, (color >> 8) & 255, color & 255)
            draw.rectangle([pad, y + 4, pad + swatch - 6, y + swatch - 2], fill=rgb + (255,))
        draw.text((2 * pad + swatch, y), text, fill=(20, 20, 20, 255), font=font)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue(), size[0] / size[1]
