"""The ``pm2e view --html`` page in headless Chromium (Mechanism I, the 6-UPS and, with two
end-effectors, Mechanism IV): it loads without JavaScript errors, the mechanism is drawn
(screenshot not uniform and changed by hiding the mechanism, scene tree with the expected node
names) and the browser's deflected end-effector(s) are K^-1 w.

Needs Debian's ``chromium``; without it these tests are skipped, except where
``PM2E_REQUIRE_CHROMIUM`` is set (``.ci/run`` installs chromium and sets it): there a
missing browser is a failure. ``PM2E_SCREENSHOT_DIR=docs`` also writes the screenshots
shown in the README (``docs/viewer-<model>.png``).
"""
from __future__ import annotations

import io
import itertools
import json
import os
import shutil

import numpy as np
import pytest
from chromium import SCENE_PATHS_JS, Chromium, find_chromium, node_matrix_js, set_visible_js
from conftest import MODELS
from PIL import Image
from support import run

import pm2e_pin
from pm2e_pin.kinematics.assembly import home_configuration
from pm2e_pin.labelled import LabelledVector
from pm2e_pin.statics.deflection import applied_wrench, displaced_pose
from pm2e_pin.viz import parts
from pm2e_pin.viz import viewer as viz

R = viz.ROOT


@pytest.fixture(scope="module")
def browser():
    exe = find_chromium()
    if exe is None:
        if os.environ.get("PM2E_REQUIRE_CHROMIUM"):
            pytest.fail("PM2E_REQUIRE_CHROMIUM is set but no chromium was found (apt-get install chromium)")
        pytest.skip("headless Chromium not installed (apt-get install chromium); .ci/run installs it")
    with Chromium(exe, width=1200, height=800) as b:
        yield b


def image(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


PAGES = [("mechanism_I.urdf", "I-a", ["--wrench", "fx=1,fy=0.5"], "1.5"),
         ("griffis_duffy_6ups.urdf", "GD", ["--wrench", "fz=-20,fx=5"], "0.005"),
         ("mechanism_IV.urdf", "IV-a", ["--ee1-wrench", "fz=-1", "--ee2-wrench", "fz=-1"], "0.2")]


def expected_nodes(mech) -> set[str]:
    """Every joint, every chain with a link to draw, each EE (undeformed, deflected, load,
    ellipsoids, measurement frame), each other terminal link, and the legend."""
    cfg = home_configuration(mech)
    paths = {f"{R}/mechanism/joints/{j.name}" for c in mech.chains for j in c.joints}
    paths |= {f"{R}/mechanism/chains/{c.name}" for c in mech.chains
              if any(np.linalg.norm(b - a) > 0 for a, b in itertools.pairwise(parts.chain_points(cfg, c)))}
    paths |= {f"{R}/mechanism/bodies/{b.name}" for b in parts.terminal_links(mech)}
    for name, ee in mech.end_effectors.items():
        paths |= {f"{R}/mechanism/ee/{name}", f"{R}/deflected/ee/{name}", f"{R}/load/{name}/force",
                  f"{R}/ellipsoids/{name}/translational", f"{R}/ellipsoids/{name}/rotational"}
        if ee.measurement is not None:
            paths.add(f"{R}/mechanism/ee/{name}/measurement")
    return paths | {"/Cameras/default/rotated/<object>/pm2e-legend"}


@pytest.mark.parametrize("model, pose, wrench, scale", PAGES, ids=[p[0] for p in PAGES])
def test_html_page_renders_in_headless_chromium(browser, tmp_path, model, pose, wrench, scale):
    page = tmp_path / "view.html"
    run("view", MODELS / model, "--pose", pose, *wrench, "--scale", scale, "--html", page)
    browser.events.clear()
    browser.open(page.as_uri())
    assert browser.errors() == []

    mech = pm2e_pin.load_mechanism(MODELS / model)
    paths = set(browser.evaluate(SCENE_PATHS_JS))
    expected = expected_nodes(mech)
    assert expected <= paths, sorted(expected - paths)
    if mech.is_pm2e:
        assert {f"{R}/mechanism/chains/loop12", f"{R}/mechanism/bodies/n2", f"{R}/load/ee2/force"} <= expected

    shot = browser.screenshot()
    pixels = image(shot)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 100  # not uniform
    browser.evaluate(set_visible_js(R, False))
    browser.next_frames()
    hidden = image(browser.screenshot())
    browser.evaluate(set_visible_js(R, True))
    changed = np.abs(pixels - hidden).sum(axis=2) > 30
    assert changed.mean() > 0.01, changed.mean()  # the mechanism covers part of the view

    # each deflected end-effector in the browser is its EE moved by scale * K^-1 w
    data = json.loads(run("stiffness", MODELS / model, "--pose", pose, "--json").stdout)
    w = applied_wrench(mech, *wrench_texts(wrench))
    assert list(w.axes) == data["axes"]
    dx = np.linalg.solve(np.array(data["K"]), w.values)
    cfg = pm2e_pin.assemble(mech, pose)
    displaced = displaced_pose(mech, cfg, LabelledVector(dx, w.axes), float(scale))
    for ee, M in displaced.ee.items():
        drawn = np.array(browser.evaluate(node_matrix_js(f"{R}/deflected/ee/{ee}"))).reshape(4, 4).T
        np.testing.assert_allclose(drawn, M.homogeneous, atol=1e-6)  # float32 in the browser
    assert browser.errors() == []

    out = os.environ.get("PM2E_SCREENSHOT_DIR")
    if out:
        (tmp_path / "shot.png").write_bytes(shot)
        shutil.copy(tmp_path / "shot.png", os.path.join(out, f"viewer-{model.split('.')[0]}.png"))


def wrench_texts(args: list[str]) -> tuple[str | None, tuple]:
    """(--wrench, (--ee1-wrench, --ee2-wrench)) of a command line."""
    given = dict(zip(args[::2], args[1::2]))
    return given.get("--wrench"), (given.get("--ee1-wrench"), given.get("--ee2-wrench"))


def test_page_with_bad_input_still_draws_the_undeformed_mechanism(browser, tmp_path):
    page = tmp_path / "bad.html"
    res = run("view", MODELS / "mechanism_I.urdf", "--pose", "I-z", "--html", page, check=False)
    assert res.returncode == 2 and "unknown pose name" in res.stderr
    browser.events.clear()
    browser.open(page.as_uri())
    assert browser.errors() == []
    paths = set(browser.evaluate(SCENE_PATHS_JS))
    assert f"{R}/mechanism/chains/leg1/link0" in paths and f"{R}/deflected" not in paths


def test_delta_page_draws_its_ball_closures_and_its_translational_deflection(browser, tmp_path):
    """A reduced-mobility end-effector (the Delta: translations only) with ball closures: the spheres at
    the closures are in the page, there is no rotational ellipsoid (its rotations are constrained, not
    of zero stiffness), and the deflected platform is moved by K_D^-1 w on x y z."""
    page = tmp_path / "delta.html"
    run("view", MODELS / "delta.urdf", "--pose", "offset", "--wrench", "fz=-20,fx=5,mx=0.5", "--scale", "20",
        "--html", page)
    browser.events.clear()
    browser.open(page.as_uri())
    assert browser.errors() == []
    paths = set(browser.evaluate(SCENE_PATHS_JS))
    mech = pm2e_pin.load_mechanism(MODELS / "delta.urdf")
    assert {f"{R}/mechanism/closures/{c.name}" for c in mech.chains} <= paths
    assert f"{R}/ellipsoids/platform/translational" in paths
    assert f"{R}/ellipsoids/platform/rotational" not in paths
    data = json.loads(run("stiffness", MODELS / "delta.urdf", "--pose", "offset", "--json").stdout)
    assert data["axes"] == ["x", "y", "z"] and data["constrained_directions"] == ["rx", "ry", "rz"]
    dx = np.linalg.solve(np.array(data["K"]), [5.0, 0.0, -20.0])
    cfg = pm2e_pin.assemble(mech, "offset")
    M = displaced_pose(mech, cfg, LabelledVector(dx, ("x", "y", "z")), 20.0).ee["platform"]
    drawn = np.array(browser.evaluate(node_matrix_js(f"{R}/deflected/ee/platform"))).reshape(4, 4).T
    np.testing.assert_allclose(drawn, M.homogeneous, atol=1e-6)
    shot = image(browser.screenshot())
    assert len(np.unique(shot.reshape(-1, 3), axis=0)) > 100
