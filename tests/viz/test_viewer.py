"""The scene of ``pm2e_pin.viz``: what is drawn, where, in which colour; bad input; the CLI."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from support import run

import pm2e_pin
from pm2e_pin.kinematics.jacobians import chain_screws
from pm2e_pin.viz import drawing, parts
from pm2e_pin.viz import viewer as viz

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
            assert obj.material.color == parts.ROLE_COLORS[j.role.role]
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
    pts = parts.chain_points(cfg, chain)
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
    assert len(meshes) == drawing.visual_model(ur10).ngeoms >= 6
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

    from conftest import ROOT
    from support import code_blocks
    (code,) = code_blocks("README.md", "py")
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        ns = {}
        exec(compile(code.replace('"I-a.html"', repr(str(tmp_path / "I-a.html"))), "README.md", "exec"), ns)
    finally:
        os.chdir(cwd)
    assert ns["v"].deflection.twist["y"] > 0 and (tmp_path / "I-a.html").stat().st_size > 100_000
    assert ns["g"].deflection.twist["e2.z"] < 0 and len(ns["g"].result.K.rows) == 12


# ----------------------------------------------------------------------------- two end-effectors


def test_pm2e_scene_legs_internal_chains_and_joints_by_role(mech_IV):
    v = viz.view(mech_IV, "IV-a")
    assert v.result is not None and not v.messages
    cfg = v.configuration
    internal = [c for c in mech_IV.chains if not parts.is_leg(mech_IV, c)]
    assert [c.name for c in internal] == ["loop12", "loop23", "loop31"]
    for chain in mech_IV.chains:
        for j in chain.joints:
            assert v.scene.object(f"{R}/mechanism/joints/{j.name}").material.color == parts.ROLE_COLORS[j.role.role]
        pts = parts.chain_points(cfg, chain)
        for path in v.scene.paths(f"{R}/mechanism/chains/{chain.name}/"):  # cylinders between joint centres
            k = int(path.rsplit("link", 1)[1])
            T = v.scene.transform(path)
            np.testing.assert_allclose(T[:3, 3] - T[:3, 1] / 2, pts[k], atol=1e-12)
            np.testing.assert_allclose(T[:3, 3] + T[:3, 1] / 2, pts[k + 1], atol=1e-12)
            color = parts.INTERNAL if chain in internal else parts.LINK
            assert v.scene.object(path).material.color == color
    assert v.scene.has_object(f"{R}/mechanism/chains/loop12/link0")
    assert v.scene.has_object(f"{R}/mechanism/chains/loop31/link1")
    assert any("internal chains" in t for t, c in viz.legend_lines(v) if c == parts.INTERNAL)


def test_pm2e_terminal_link_is_outlined_through_its_attachments(mech_IV):
    """Body n2 carries leg2's and loop12's tips and loop23's joint: its outline joins them."""
    v = viz.view(mech_IV, "IV-a")
    cfg = v.configuration
    M = cfg.data.oMf[mech_IV.model.getFrameId("n2")]
    np.testing.assert_allclose(v.scene.transform(f"{R}/mechanism/bodies/n2"), M.homogeneous)
    (edge,) = v.scene.paths(f"{R}/mechanism/bodies/n2/")
    T = M.homogeneous @ v.scene.transform(edge)
    a, b = T[:3, 3] - T[:3, 1] / 2, T[:3, 3] + T[:3, 1] / 2
    tip = cfg.data.oMf[mech_IV.chain("loop12").tip_frame].translation
    joint = parts.joint_origin(mech_IV, cfg, mech_IV.chain("loop23").base_joint)
    np.testing.assert_allclose(cfg.data.oMf[mech_IV.chain("leg2").tip_frame].translation, tip, atol=1e-9)
    gap = min(np.linalg.norm(a - tip) + np.linalg.norm(b - joint), np.linalg.norm(a - joint) + np.linalg.norm(b - tip))
    assert gap < 1e-9 and np.linalg.norm(tip - joint) > 0.05


def test_pm2e_both_end_effector_frames_reference_points_and_measurement_frames(mech_IV):
    from pm2e_pin.statics.frames import frame_points
    v = viz.view(mech_IV, "IV-b")
    cfg = v.configuration
    for ee, M in zip(mech_IV.end_effectors, frame_points(mech_IV, cfg, "measurement")):
        T = v.scene.transform(f"{R}/mechanism/ee/{ee}")
        np.testing.assert_allclose(T, cfg.ee[ee].homogeneous)
        ref = T[:3, :3] @ v.scene.transform(f"{R}/mechanism/ee/{ee}/reference")[:3, 3] + T[:3, 3]
        np.testing.assert_allclose(ref, cfg.reference_point(ee), atol=1e-12)
        assert v.scene.has_object(f"{R}/mechanism/ee/{ee}/frame/z_shaft")
        measurement = T @ v.scene.transform(f"{R}/mechanism/ee/{ee}/measurement")
        np.testing.assert_allclose(measurement, M.homogeneous, atol=1e-12)  # 42.6 mm above the EE frame
        assert measurement[2, 3] - T[2, 3] == pytest.approx(0.0426)
        assert v.scene.has_object(f"{R}/mechanism/ee/{ee}/measurement/x_head0")
    assert ("thin frames: measurement frames", None) in viz.legend_lines(v)


def test_pm2e_load_arrows_and_ellipsoids_at_both_end_effectors(mech_IV):
    v = viz.view(mech_IV, "IV-a", ee_wrenches=("fz=-1", "fx=2,my=0.01"))
    cfg, K = v.configuration, v.result.K
    assert K.rows[0] == "e1.rx" and len(K.rows) == 12
    for ee, force in (("ee1", [0, 0, -1]), ("ee2", [1, 0, 0])):
        shaft = v.scene.transform(f"{R}/load/{ee}/force/shaft")
        np.testing.assert_allclose(shaft[:3, 3] - shaft[:3, 1] / 2, cfg.reference_point(ee), atol=1e-12)
        np.testing.assert_allclose(v.scene.transform(f"{R}/load/{ee}/force/head0")[:3, 1], force, atol=1e-12)
    assert v.scene.has_object(f"{R}/load/ee2/moment/head1") and not v.scene.paths(f"{R}/load/ee1/moment")
    for n, ee in enumerate(mech_IV.end_effectors, start=1):  # from the EE's diagonal block of K
        for kind, names in (("translational", ("x", "y", "z")), ("rotational", ("rx", "ry", "rz"))):
            B = np.array([[K[f"e{n}.{a}", f"e{n}.{b}"] for b in names] for a in names])
            e = {x.kind: x for x in v.ellipsoids[ee]}[kind]
            np.testing.assert_allclose(sorted(e.values), np.linalg.eigvalsh((B + B.T) / 2), rtol=1e-9)
            T = v.scene.transform(f"{R}/ellipsoids/{ee}/{kind}")
            np.testing.assert_allclose(T[:3, 3], cfg.reference_point(ee))
            np.testing.assert_allclose(T[:3, :3], e.axes)
    text = " ".join(t for t, _ in viz.legend_lines(v))
    assert "applied wrench (N m, N): e1.fz=-1, e2.my=0.01, e2.fx=2" in text
    assert "translational stiffness ellipsoid of ee1" in text and "rotational stiffness ellipsoid of ee2" in text


def test_a_free_end_effector_rotation_shows_a_zero_ellipsoid(mech_III):
    v = viz.view(mech_III, "III-a")
    assert any(t == "rotational stiffness ellipsoid of ee2: 0 N m/rad" for t, _ in viz.legend_lines(v))


def test_pm2e_view_from_python_with_a_labelled_wrench_is_the_same(five):
    from pm2e_pin.statics.deflection import applied_wrench
    w = applied_wrench(five, None, ("fx=1", "mz=0.01"))
    a = viz.view(five, "home", ee_wrenches=("fx=1", "mz=0.01"))
    b = viz.view(five, "home", wrench=w)
    np.testing.assert_allclose(a.deflection.twist.values, b.deflection.twist.values)
    assert a.deflection.twist.axes == ("e1.rz", "e1.x", "e1.y", "e2.rz", "e2.x", "e2.y")
    np.testing.assert_allclose(a.scene.transform(f"{R}/deflected/ee/ee2"), b.scene.transform(f"{R}/deflected/ee/ee2"))


def test_pm2e_view_html_end_to_end(tmp_path):
    out = tmp_path / "iv.html"
    res = run("view", MODELS / "mechanism_IV.urdf", "--pose", "IV-a", "--ee1-wrench", "fz=-1", "--ee2-wrench", "fz=-1",
              "--html", out)
    assert res.stdout.startswith("dx = K^-1 w at the reference points, world axes (drawn x ")
    assert "e1.z=" in res.stdout and "; e2.rx=" in res.stdout and f"wrote {out}" in res.stdout
    assert "pm2e: warning: legs and internal chains not re-assembled" in res.stderr
    assert out.stat().st_size > 100_000
    res = run("view", MODELS / "mechanism_III.urdf", "--pose", "III-a", "--ee1-wrench", "fx=1,fy=0.5,mz=0",
              "--ee2-wrench", "fx=-1", "--html", out)
    assert "pm2e: warning: K is singular" in res.stderr and "(ee2's rotation is free)" in res.stderr


@pytest.mark.parametrize("model, args, message", [
    ("mechanism_IV.urdf", ["--pose", "IV-a", "--wrench", "fz=-1"],
     "{file}: --wrench: the model has 2 end-effectors: give --ee1-wrench and --ee2-wrench"),
    ("mechanism_I.urdf", ["--pose", "I-a", "--ee1-wrench", "fx=1"],
     "{file}: --ee1-wrench/--ee2-wrench: needs a model with two end-effectors (this one has 1): use --wrench"),
    ("pm2e_five_legs.urdf", ["--ee2-wrench", "fz=1"],
     "--ee2-wrench: unknown wrench component 'fz' (names: mz, fx, fy)"),
], ids=["wrench-on-a-pm2e", "ee1-wrench-on-a-pm", "spatial-name-on-a-planar-pm2e"])
def test_the_wrong_wrench_option_names_the_one_to_use(tmp_path, model, args, message):
    out = tmp_path / "v.html"
    res = run("view", MODELS / model, *args, "--html", out, check=False)
    assert res.returncode == 2 and res.stderr.strip() == "pm2e: error: " + message.format(file=MODELS / model)
    assert "pm2eCommands" in out.read_text()  # the undeformed mechanism is still drawn


def test_ball_and_point_closures_are_drawn_at_their_points():
    for name, shape in (("delta.urdf", "Sphere"), ("five_bar.urdf", "Cylinder")):
        mech = pm2e_pin.load_mechanism(MODELS / name)
        v = viz.view(mech)
        for c in mech.chains:
            obj = v.scene.object(f"{R}/mechanism/closures/{c.name}")
            assert type(obj.geometry).__name__ == shape
            T = v.scene.transform(f"{R}/mechanism/closures/{c.name}")
            assert np.allclose(T[:3, 3], v.configuration.data.oMf[c.tip_frame].translation)
        legend = " ".join(text for text, _ in viz.legend_lines(v))
        assert ("ball closures" if shape == "Sphere" else "point closures") in legend
        assert "the others constrained" in legend


def test_nonlinear_draws_the_solved_deflection_as_it_is(mech_I):
    """--nonlinear: the deflected end-effector is where pm2e deflect puts it under the wrench (its
    final frame), not amplified, and every animation frame is an increment's equilibrium."""
    from pm2e_pin.statics.large_deflection import deflect
    from pm2e_pin.statics.loads import Loads
    v = viz.view(mech_I, "I-a", "fx=0.5,fy=-0.3", nonlinear=True, frames=5)
    assert not v.messages and v.deflection.solved and v.scale == 1.0 and len(v.deflected) == 5
    d = deflect(mech_I, pm2e_pin.assemble(mech_I, "I-a"), Loads({"ee": [0, 0, 0, 0.5, -0.3, 0]}), steps=5)
    np.testing.assert_allclose(v.deflection.twist.values, d.displacement.values, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v.deflected[-1].ee["ee"].homogeneous, d.configuration.ee["ee"].homogeneous, atol=1e-15)
    np.testing.assert_allclose(v.scene.transform(f"{R}/deflected/ee/ee"), d.configuration.ee["ee"].homogeneous,
                               atol=1e-12)
    assert any("deflected as solved" in text for text, _ in viz.legend_lines(v))


def test_nonlinear_options(tmp_path):
    out = run("view", MODELS / "mechanism_I.urdf", "--pose", "I-a", "--wrench", "fx=0.5", "--nonlinear",
              "--html", tmp_path / "v.html")
    assert "solved large deflection (the elastic model, pm2e deflect)" in out.stdout and "drawn as it is" in out.stdout
    bad = run("view", MODELS / "mechanism_I.urdf", "--nonlinear", "--wrench", "fx=1", "--scale", "3", check=False)
    assert bad.returncode == 2 and bad.stderr.strip() == ("pm2e: error: --scale: --nonlinear draws the solved "
                                                          "deflection as it is: give no --scale")
