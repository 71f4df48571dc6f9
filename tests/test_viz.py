"""The scene of ``pm2e_pin.viz``: what is drawn, where, in which colour; bad input; the CLI."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin import viz
from pm2e_pin.jacobians import chain_screws

from conftest import MODELS
from test_cli import run

R = viz.ROOT


def line_distance(point, T) -> float:
    """Distance from ``point`` to the axis (local y) of a drawn shaft with transform T."""
    d = T[:3, 1] / np.linalg.norm(T[:3, 1])
    v = np.asarray(point) - T[:3, 3]
    return float(np.linalg.norm(v - (v @ d) * d))


def test_every_chain_joint_and_end_effector_is_drawn_with_its_role_colour(mech_I):
    v = viz.view(mech_I, "I-a")
    for chain in mech_I.chains:
        assert v.scene.has_object(f"{R}/mechanism/chains/{chain.name}/link0")
        for j in chain.joints:
            obj = v.scene.object(f"{R}/mechanism/joints/{j.name}")
            assert obj.material.color == viz.ROLE_COLORS[j.role.role]
    T = v.scene.transform(f"{R}/mechanism/ee/ee")
    np.testing.assert_allclose(T, v.configuration.ee["ee"].homogeneous)
    ref = v.scene.transform(f"{R}/mechanism/ee/ee/reference")[:3, 3]
    np.testing.assert_allclose(ref, v.configuration.reference_local["ee"])
    assert v.scene.has_object(f"{R}/mechanism/ee/ee/frame/x_shaft")
    assert v.result is not None and v.deflection is None and not v.messages


def test_links_are_cylinders_between_joint_centres(gd_6ups):
    v = viz.view(gd_6ups, "GD")
    cfg = v.configuration
    chain = gd_6ups.chains[0]
    pts = viz.chain_points(cfg, chain)
    drawn = [p for p in v.scene.paths(f"{R}/mechanism/chains/{chain.name}/")]
    assert drawn
    for path in drawn:
        k = int(path.rsplit("link", 1)[1])
        T = v.scene.transform(path)
        np.testing.assert_allclose(T[:3, 3] - T[:3, 1] / 2, pts[k], atol=1e-12)
        np.testing.assert_allclose(T[:3, 3] + T[:3, 1] / 2, pts[k + 1], atol=1e-12)


def test_screw_axes_of_a_chain_pass_where_the_screws_are(mech_I):
    v = viz.view(mech_I, "I-a", chain="leg1")
    cfg = v.configuration
    leg = mech_I.chain("leg1")
    B = cfg.data.oMi[leg.joints[0].joint_id].translation
    A = cfg.data.oMf[leg.tip_frame].translation
    # the twist of permission of the first revolute is the joint axis through B1
    assert line_distance(B, v.scene.transform(f"{R}/screws/leg1/permission/leg1_r1/shaft")) < 1e-9
    # the wrench of actuation of the spring is a force along the leg, through A1 and B1
    T = v.scene.transform(f"{R}/screws/leg1/actuation/leg1_p/shaft")
    assert line_distance(A, T) < 1e-9 and line_distance(B, T) < 1e-9
    s = chain_screws(mech_I, cfg, leg)
    assert len(v.scene.paths(f"{R}/screws/leg1/actuation/")) // 2 == s.inverse_jacobian.shape[0]
    assert any("twists of permission of leg1" in t for t, _ in viz.legend_lines(v))


def test_applied_wrench_is_an_arrow_from_the_reference_point_along_the_force(gd_6ups):
    v = viz.view(gd_6ups, "GD", wrench="fx=3,fz=-4,my=1")
    r = v.configuration.reference_point("ee")
    shaft = v.scene.transform(f"{R}/load/ee/force/shaft")
    head = v.scene.transform(f"{R}/load/ee/force/head0")
    np.testing.assert_allclose(shaft[:3, 3] - shaft[:3, 1] / 2, r, atol=1e-12)
    np.testing.assert_allclose(head[:3, 1], [0.6, 0, -0.8], atol=1e-12)
    cone = v.scene.object(f"{R}/load/ee/force/head0").geometry
    assert cone.radiusTop == 0 and cone.radiusBottom > 0
    assert v.scene.has_object(f"{R}/load/ee/moment/head1")  # a moment: double-headed
    np.testing.assert_allclose(v.scene.transform(f"{R}/load/ee/moment/head1")[:3, 1], [0, 1, 0], atol=1e-12)


def test_stiffness_ellipsoids_are_drawn_at_the_reference_point(gd_6ups):
    v = viz.view(gd_6ups, "GD")
    for kind in ("translational", "rotational"):
        T = v.scene.transform(f"{R}/ellipsoids/ee/{kind}")
        np.testing.assert_allclose(T[:3, 3], v.configuration.reference_point("ee"))
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)


def test_urdf_visuals_replace_the_cylinder_of_their_link(tmp_path):
    text = (MODELS / "mechanism_I.urdf").read_text().replace(
        '<link name="leg1_link1"/>',
        '<link name="leg1_link1"><visual><origin xyz="0.05 0 0"/><geometry><box size="0.1 0.02 0.02"/>'
        '</geometry></visual></link>')
    f = tmp_path / "with_visual.urdf"
    f.write_text(text)
    mech = pm2e_pin.load_mechanism(f)
    v = viz.view(mech, "I-a")
    (path,) = v.scene.paths(f"{R}/mechanism/visuals/")
    assert tuple(v.scene.object(path).geometry.lengths) == pytest.approx((0.1, 0.02, 0.02))
    leg = mech.chain("leg1")
    M = v.configuration.data.oMi[leg.joints[0].joint_id]
    np.testing.assert_allclose(v.scene.transform(path)[:3, 3], M.act(np.array([0.05, 0, 0])), atol=1e-12)
    assert not v.scene.has_object(f"{R}/mechanism/chains/leg1/link0")  # the visual is the link
    assert v.scene.has_object(f"{R}/mechanism/chains/leg2/link0")


def test_serial_arm_meshes_from_example_robot_data(ur10):
    v = viz.view(ur10, "loaded", wrench="fz=-100")
    meshes = v.scene.paths(f"{R}/mechanism/visuals/")
    assert len(meshes) == viz.visual_model(ur10).ngeoms >= 6
    assert all(v.scene.object(p).geometry.mesh_format == "dae" for p in meshes)
    assert v.deflected and not v.messages


def test_unknown_pose_shows_the_home_pose_with_a_message(mech_I):
    v = viz.view(mech_I, "I-z", wrench="fx=1")
    (m,) = v.errors
    assert "pose 'I-z': unknown pose name" in m.text and "showing the home pose 'I-a'" in m.text
    assert v.configuration.pose_name == mech_I.home_pose
    assert v.scene.has_object(f"{R}/mechanism/chains/leg1/link0")
    assert v.result is None and v.deflection is None and not v.scene.paths(f"{R}/deflected")
    assert "unknown pose name" in " ".join(t for t, _ in viz.legend_lines(v))  # wrapped over lines


def test_bad_wrench_and_unknown_chain_keep_the_undeformed_mechanism(mech_I):
    v = viz.view(mech_I, "I-b", wrench="fz=1", chain="leg9")
    assert [m.level for m in v.messages] == ["error", "error"]
    assert "unknown chain (known: leg1, leg2, leg3)" in v.messages[0].text
    assert "unknown wrench component 'fz'" in v.messages[1].text
    assert v.configuration.pose_name == "I-b" and v.scene.has_object(f"{R}/ellipsoids/ee/translational")
    assert not v.scene.paths(f"{R}/deflected") and not v.scene.paths(f"{R}/load")


def test_pm2e_view_html_reports_bad_input_and_still_writes_the_page(tmp_path):
    out = tmp_path / "v.html"
    res = run("view", MODELS / "mechanism_I.urdf", "--pose", "I-a", "--wrench", "fz=1", "--html", out, check=False)
    assert res.returncode == 2
    assert res.stderr.strip() == "pm2e: error: --wrench: unknown wrench component 'fz' (names: mz, fx, fy)"
    page = out.read_text()
    assert "MeshCat.Viewer" in page and "pm2eCommands" in page


def test_pm2e_view_html_prints_the_deflection(tmp_path):
    out = tmp_path / "v.html"
    res = run("view", MODELS / "mechanism_I.urdf", "--pose", "I-a", "--wrench", "fy=1", "--html", out)
    assert "dx = K^-1 w" in res.stdout and f"wrote {out}" in res.stdout and not res.stderr
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    K = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-a")).K
    assert f"y={1 / K['y', 'y']:.4g} m" in res.stdout


def test_readme_viewer_example_runs(tmp_path):
    import os
    from test_docs import code_blocks
    from conftest import ROOT
    (code,) = code_blocks("README.md", "py")
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        ns = {}
        exec(compile(code.replace('"I-a.html"', repr(str(tmp_path / "I-a.html"))), "README.md", "exec"), ns)
    finally:
        os.chdir(cwd)
    assert ns["v"].deflection.twist["y"] > 0 and (tmp_path / "I-a.html").stat().st_size > 100_000
