"""viz/drawing.py, read from the scene's recorded commands: the load's arrows start at the reference point
along the wrench's force and moment; a chain's twists of permission lie on its joint axes (Pinocchio's);
the stiffness ellipsoids sit at the reference point on K's principal axes; why a mesh cannot be drawn."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.statics.deflection import parse_wrench
from pm2e_pin.statics.ellipsoids import stiffness_ellipsoids
from pm2e_pin.viz import drawing as D
from pm2e_pin.viz import parts as P
from pm2e_pin.viz.scene import Scene

ROOT = "/meshcat/test"


@pytest.fixture(scope="module")
def gd():
    mech = pm2e_pin.load_mechanism(model_path("griffis_duffy_6ups.urdf"))
    cfg = pm2e_pin.assemble(mech, "GD")
    return mech, cfg, P.extent(mech, cfg)[0]


def _unit(v):
    return np.asarray(v) / np.linalg.norm(v)


def _tip(scene, path: str) -> np.ndarray:
    """The point of the cone at ``path`` (a cylinder of axis y, radiusTop 0)."""
    cone = scene.object(path).geometry
    return (scene.transform(path) @ np.array([0.0, cone.height / 2, 0.0, 1.0]))[:3]


@pytest.mark.parametrize("text", ["fx=3,fy=-4,mz=2", "fz=-10", "mx=0.5,my=-0.2"])
def test_the_load_is_arrows_from_the_reference_point_along_the_force_and_the_moment(gd, text):
    mech, cfg, size = gd
    w = parse_wrench(mech, text)
    scene = Scene()
    D.draw_load(scene, ROOT, mech, cfg, w, size)
    m = np.array([w[a] if a in w.axes else 0.0 for a in ("rx", "ry", "rz")])
    f = np.array([w[a] if a in w.axes else 0.0 for a in ("x", "y", "z")])
    r = cfg.reference_point("ee")
    for name, vector, heads in (("force", f, 1), ("moment", m, 2)):
        drawn = scene.paths(f"{ROOT}/ee/{name}/")
        if not np.any(vector):
            assert drawn == []  # no arrow for a zero part
            continue
        assert sorted(p.rsplit("/", 1)[1] for p in drawn) == sorted(["shaft"] + [f"head{k}" for k in range(heads)])
        shaft = scene.transform(f"{ROOT}/ee/{name}/shaft")
        tail = shaft[:3, 3] - shaft[:3, 1] / 2
        assert np.abs(tail - r).max() < 1e-15  # measured 0
        assert np.linalg.norm(np.cross(_unit(shaft[:3, 1]), _unit(vector))) < 1e-15  # measured <= 1.1e-16
        assert shaft[:3, 1] @ vector > 0
        tip = _tip(scene, f"{ROOT}/ee/{name}/head{heads - 1}")
        # the arrow is 0.3 size long whatever the wrench's size: its direction is the wrench's
        assert np.abs(tip - (r + 0.3 * size * _unit(vector))).max() < 1e-15  # measured <= 6.9e-18


def test_the_twists_of_permission_lie_on_the_joint_axes(gd):
    mech, cfg, size = gd
    m = mech.model
    data = m.createData()
    pin.computeJointJacobians(m, data, cfg.q)
    scene = Scene()
    chain = mech.chain("leg2")
    D.draw_screws(scene, ROOT, mech, cfg, chain, size)
    drawn = {p.split("/")[-2] for p in scene.paths(f"{ROOT}/permission/")}
    assert drawn == set(chain.twist_names) and len(chain.twist_names) == len(chain.joints) == 6
    for name, j in zip(chain.twist_names, chain.joints):
        shaft = scene.transform(f"{ROOT}/permission/{name}/shaft")
        J = pin.getJointJacobian(m, data, j.joint_id, pin.LOCAL_WORLD_ALIGNED)[:, m.joints[j.joint_id].idx_v]
        if j.kind == "revolute":  # a rotation: a double arrow on the joint's axis, through its centre
            axis, centre = J[3:], data.oMi[j.joint_id].translation
            v = centre - shaft[:3, 3]
            assert np.linalg.norm(v - (v @ _unit(shaft[:3, 1])) * _unit(shaft[:3, 1])) < 5e-15  # measured <= 4.3e-17
            assert scene.has_object(f"{ROOT}/permission/{name}/head1")
        else:  # a translation: a single arrow along the joint's direction
            axis = J[:3]
            assert not scene.has_object(f"{ROOT}/permission/{name}/head1")
        assert np.linalg.norm(np.cross(_unit(shaft[:3, 1]), _unit(axis))) < 1e-14  # measured <= 1.8e-16


def test_the_ellipsoids_sit_at_the_reference_point_on_the_principal_axes(gd):
    mech, cfg, size = gd
    K = pm2e_pin.stiffness(mech, cfg).K
    pair = stiffness_ellipsoids(K, length=size)
    scene = Scene()
    D.draw_ellipsoids(scene, ROOT, cfg, {"ee": pair}, size)
    for e in pair:
        path = f"{ROOT}/ee/{e.kind}"
        T = scene.transform(path)
        assert np.abs(T[:3, 3] - cfg.reference_point("ee")).max() < 1e-15
        assert np.abs(T[:3, :3] - e.axes).max() < 1e-15
        radii = np.asarray(scene.object(path).geometry.radii)
        assert radii.max() == pytest.approx(size / 6, rel=1e-14)  # the largest semi-axis size/6 (1.1e-16)
        big = e.radii > 0.004 * size / (size / 6) * e.radii.max()  # the others drawn 0.004 size (a visible minimum)
        np.testing.assert_allclose(radii[~big], 0.004 * size, rtol=1e-14)
        np.testing.assert_allclose(radii[big], e.radii[big] * size / 6 / e.radii.max(), rtol=1e-14)


def test_draw_mechanism_without_visuals_is_the_stick_figure(gd):
    mech, cfg, size = gd
    scene = Scene()
    D.draw_mechanism(scene, ROOT, mech, cfg, size, visuals=False)
    figure = P.mechanism_parts(mech, cfg, size)
    assert sorted(scene.paths(ROOT)) == sorted(f"{ROOT}/{n}" for n in figure)
    for n, part in figure.items():
        np.testing.assert_array_equal(scene.transform(f"{ROOT}/{n}"), part.transform)


def test_why_a_mesh_cannot_be_drawn(tmp_path):
    urdf = tmp_path / "robot.urdf"
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.stl").write_bytes(b"solid a\nendsolid a\n")
    (tmp_path / "meshes" / "a.png").write_bytes(b"")
    assert D.mesh_problem("meshes/a.stl", [], str(urdf)) is None
    assert D.mesh_problem(f"file://{tmp_path}/meshes/a.stl", [], str(urdf)) is None
    assert D.mesh_problem("meshes/b.stl", [], str(urdf)) == f"mesh file '{tmp_path}/meshes/b.stl' not found"
    assert D.mesh_problem("meshes", [], str(urdf)) == \
        f"'{tmp_path}/meshes' is not a mesh file (it is a directory or a device)"
    assert D.mesh_problem("meshes/a.png", [], str(urdf)).endswith("is not a mesh file the viewer draws (.dae, .stl, "
                                                                  ".obj)")
    assert D.mesh_problem("package://meshes/a.stl", [str(tmp_path)], str(urdf)) is None  # under a package folder
    assert D.mesh_problem("package://nowhere/a.stl", [str(tmp_path)], str(urdf)).startswith(
        "cannot find 'package://nowhere/a.stl'")
