"""The meshcat scene recorder: shapes, transforms, animation and the static page."""
from __future__ import annotations

import base64
import io
import re

import numpy as np
import umsgpack
from PIL import Image

from pm2e_pin.viz.scene import (
    Scene,
    arrow_parts,
    decompose,
    homogeneous,
    material,
    segment_transform,
    text_png,
    unit_segment,
)


def test_segment_transform_maps_the_unit_cylinder_onto_the_segment():
    a, b = np.array([0.1, -0.2, 0.3]), np.array([-0.4, 0.5, 0.05])
    T = segment_transform(a, b)
    np.testing.assert_allclose(T @ [0, -0.5, 0, 1], np.append(a, 1), atol=1e-15)
    np.testing.assert_allclose(T @ [0, 0.5, 0, 1], np.append(b, 1), atol=1e-15)
    x, z = T[:3, 0], T[:3, 2]
    assert abs(np.linalg.norm(x) - 1) < 1e-15 and abs(x @ (b - a)) < 1e-15 and abs(z @ (b - a)) < 1e-15


def test_arrow_is_a_shaft_and_a_cone_ending_at_the_tip():
    tail, d = np.array([1.0, 2.0, 3.0]), np.array([0.0, -3.0, 4.0])
    parts = dict((name, (geom, T)) for name, geom, T in arrow_parts(tail, d, 0.5, 0.01))
    (cone, Tc), (_, Ts) = parts["head0"], parts["shaft"]
    assert cone.radiusTop == 0 and cone.radiusBottom > 0
    tip = Tc @ np.array([0, cone.height / 2, 0, 1])
    np.testing.assert_allclose(tip[:3], tail + 0.5 * d / 5, atol=1e-15)
    np.testing.assert_allclose(Ts @ [0, -0.5, 0, 1], np.append(tail, 1), atol=1e-15)
    assert len(arrow_parts(tail, d, 0.5, 0.01, heads=2)) == 3


def test_decompose_and_key_frames_round_trip():
    s = Scene()
    T = segment_transform([0, 0, 0], [0.3, 0.4, 0])
    s.animate("/meshcat/a", 0, np.eye(4))
    s.animate("/meshcat/a", 1, T)
    frames = s.key_frames("/meshcat/a")
    np.testing.assert_allclose(frames[1], T, atol=1e-12)
    _, _, scale = decompose(T)
    np.testing.assert_allclose(scale, [1, 0.5, 1], atol=1e-12)


def test_static_page_holds_the_viewer_and_every_command():
    s = Scene()
    s.add("/meshcat/pm2e/a", unit_segment(0.1), material(0xFF0000), homogeneous(None, (1, 2, 3)))
    s.set_property("/Background", "top_color", [1, 1, 1])
    s.animate("/meshcat/pm2e/a", 0, np.eye(4))
    page = s.html("title <x>")
    assert "<title>title &lt;x&gt;</title>" in page and "MeshCat.Viewer" in page
    blobs = re.findall(r'^"([A-Za-z0-9+/=]+)"', page, re.M)
    decoded = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    assert [c["type"] for c in decoded] == ["set_object", "set_transform", "set_property", "set_animation"]
    assert decoded[0]["path"] == "/meshcat/pm2e/a" and decoded[1]["matrix"][12:15] == [1, 2, 3]


def test_text_panel_is_a_png_with_one_row_per_line():
    png, aspect = text_png([("first line", 0xFF0000), ("second, longer line", None)])
    img = Image.open(io.BytesIO(png))
    assert img.format == "PNG" and abs(img.width / img.height - aspect) < 1e-12
    assert img.getpixel((20, 20))[:3] == (255, 0, 0)  # the swatch of the first line
