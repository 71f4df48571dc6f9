"""Frames of K and of the wrenches (Eq. 6.26) for mechanisms with one end-effector: the sensor
frames of Ch. 3 (frame A of Fig. 3.7 turns with the platform), the world origin, and the
same congruence as for a PM2E."""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path
from lxml import etree
from support import MECH_I_POSES, run

import pm2e_pin
from pm2e_pin.model.extension import NS
from pm2e_pin.statics.finite_difference import stiffness_fd
from pm2e_pin.statics.frames import frame_points, twist_map, wrench_map


def planar_frame_map(theta: float, d: np.ndarray) -> np.ndarray:
    """By hand: the planar twist [w; vx; vy] given in a frame at point r, axes turned by theta about
    z, as the same twist at the reference point p = r - d with world axes."""
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s], [s, c]])
    X = np.eye(3)
    X[1:, 1:] = R
    X[1:, 0] = [d[1], -d[0]]  # v(p) = v(r) + w x (p - r), p - r = -d: w e3 x (-d) = w (d_y, -d_x)
    return X


def with_reference(path, tmp_path, **attrs):
    doc = etree.parse(str(path))
    ref = doc.find(".//pm2e:end_effector/pm2e:reference", {"pm2e": NS})
    for attr in list(ref.attrib):
        del ref.attrib[attr]
    for k, v in attrs.items():
        ref.set(k, v)
    out = tmp_path / path.name
    doc.write(str(out))
    return pm2e_pin.load_mechanism(out)


@pytest.mark.parametrize("loading", ["thesis", "exact", "none"])
def test_frame_ee_is_the_analysis_as_before(mech_I, loading):
    cfg = pm2e_pin.assemble(mech_I, "I-d")
    a, b = pm2e_pin.stiffness(mech_I, cfg, loading), pm2e_pin.stiffness(mech_I, cfg, loading, frame="ee")
    assert np.array_equal(a.K.values, b.K.values) and np.array_equal(a.wrench.values, b.wrench.values)
    assert b.frame == "ee"


@pytest.mark.parametrize("pose", MECH_I_POSES)
@pytest.mark.parametrize("loading", ["thesis", "none"])
def test_mechanism_I_measurement_frame_is_frame_A_turned_with_the_platform(mech_I, pose, loading):
    """Fig. 3.7: the sensor frame A sits at p, turned by the platform's theta; K_A = X^T K X and
    W_A = X^T W with X the planar map written out by hand."""
    cfg = pm2e_pin.assemble(mech_I, pose)
    theta = float(pin.rpy.matrixToRpy(cfg.ee["ee"].rotation)[2])
    (A,) = frame_points(mech_I, cfg, "measurement")
    assert np.allclose(A.translation, cfg.reference_point("ee")) and math.isclose(
        math.atan2(A.rotation[1, 0], A.rotation[0, 0]), theta, abs_tol=1e-12)
    ee = pm2e_pin.stiffness(mech_I, cfg, loading)
    meas = pm2e_pin.stiffness(mech_I, cfg, loading, frame="measurement")
    X = planar_frame_map(theta, np.zeros(2))
    assert np.allclose(meas.K.values, X.T @ ee.K.values @ X, atol=1e-12 * np.abs(ee.K.values).max())
    assert np.allclose(meas.wrench.values, X.T @ ee.wrench.values, atol=1e-14)
    assert meas.frame == "measurement"
    # a rotation about z leaves the rotational stiffness and the moment alone
    assert math.isclose(meas.K["rz", "rz"], ee.K["rz", "rz"], rel_tol=1e-12)


def test_world_frame_of_a_pm_moves_the_point_to_the_origin_by_hand(mech_I):
    cfg = pm2e_pin.assemble(mech_I, "I-e")
    p = cfg.reference_point("ee")
    ee = pm2e_pin.stiffness(mech_I, cfg, "thesis")
    world = pm2e_pin.stiffness(mech_I, cfg, "thesis", frame="world")
    X = planar_frame_map(0.0, -p[:2])  # a twist at the origin O = p - p, as the twist at p
    assert np.allclose(world.K.values, X.T @ ee.K.values @ X, atol=1e-12 * np.abs(ee.K.values).max())
    m_O = ee.wrench["rz"] + p[0] * ee.wrench["y"] - p[1] * ee.wrench["x"]  # m_O = m_p + p x f
    assert math.isclose(world.wrench["rz"], m_O, rel_tol=1e-12)


@pytest.mark.parametrize("pose", ["I-d", "I-e", "I-g"])
def test_exact_in_the_world_frame_equals_finite_differences_about_the_origin_point(mech_I, tmp_path, pose):
    """The exact K about the body point that coincides with O equals finite differences of a model
    whose reference point is that point: the moment-arm term moves with the point."""
    moved = with_reference(model_path("mechanism_I.urdf"), tmp_path, world="0 0 0")
    K_fd = stiffness_fd(moved, pm2e_pin.assemble(moved, pose)).values
    K = pm2e_pin.stiffness(mech_I, pm2e_pin.assemble(mech_I, pose), "exact", frame="world").K.values
    assert np.abs(K - K_fd).max() < 1e-6 * np.abs(K).max()
    thesis = pm2e_pin.stiffness(mech_I, pm2e_pin.assemble(mech_I, pose), "thesis", frame="world").K.values
    assert np.abs(thesis - K_fd).max() > 1e-3 * np.abs(K).max()  # the thesis's term is not that derivative


def test_exact_in_the_world_frame_of_a_spatial_pm_is_the_model_with_its_reference_at_the_origin(gd_6ups, tmp_path):
    """Griffis-Duffy's 6-UPS has its reference point at O: the same mechanism with the reference at
    the platform point p, mapped to the world frame, gives the same exact K, wrench and unloaded K."""
    at_p = with_reference(model_path("griffis_duffy_6ups.urdf"), tmp_path, xyz="0 0 0")
    cfg_p, cfg_O = pm2e_pin.assemble(at_p, "GD"), pm2e_pin.assemble(gd_6ups, "GD")
    assert np.linalg.norm(cfg_p.reference_point("ee")) > 0.1
    for loading in ("exact", "none"):
        a = pm2e_pin.stiffness(at_p, cfg_p, loading, frame="world")
        b = pm2e_pin.stiffness(gd_6ups, cfg_O, loading)
        assert np.allclose(a.K.values, b.K.values, rtol=0, atol=1e-9 * np.abs(b.K.values).max()), loading
        assert np.allclose(a.wrench.values, b.wrench.values, atol=1e-9 * np.abs(b.wrench.values).max())


def test_mechanism_II_measurement_frame_is_the_reference_point(mech_II):
    cfg = pm2e_pin.assemble(mech_II, "II-c")
    (A,) = frame_points(mech_II, cfg, "measurement")
    assert np.allclose(A.translation, cfg.reference_point("ee")) and np.allclose(A.rotation, np.eye(3))
    a = pm2e_pin.stiffness(mech_II, cfg, "thesis", frame="measurement").K.values
    assert np.allclose(a, pm2e_pin.stiffness(mech_II, cfg, "thesis").K.values, atol=1e-12 * np.abs(a).max())


def test_twist_and_wrench_maps_keep_the_work(mech_IV):
    """A wrench and a twist mapped between the same frames do the same work (the maps are the
    inverse transpose of each other), for two end-effectors at once."""
    cfg = pm2e_pin.assemble(mech_IV, "IV-c")
    a, b = frame_points(mech_IV, cfg, "measurement"), frame_points(mech_IV, cfg, "world")
    rng = np.random.default_rng(3)
    t, w = rng.normal(size=12), rng.normal(size=12)
    assert math.isclose(float((wrench_map(mech_IV, a, b) @ w) @ (twist_map(mech_IV, a, b) @ t)), float(w @ t),
                        rel_tol=1e-12)
    assert np.allclose(twist_map(mech_IV, b, a) @ twist_map(mech_IV, a, b), np.eye(12), atol=1e-12)


def test_a_frame_the_model_does_not_have_is_an_error(gd_3rpr):
    with pytest.raises(pm2e_pin.StiffnessError, match="has no <pm2e:measurement> frame"):
        pm2e_pin.stiffness(gd_3rpr, pm2e_pin.assemble(gd_3rpr, "GD"), frame="measurement")
    with pytest.raises(pm2e_pin.StiffnessError, match="'sensor' is not one of ee, measurement, world"):
        pm2e_pin.stiffness(gd_3rpr, pm2e_pin.assemble(gd_3rpr, "GD"), frame="sensor")


def test_cli_stiffness_and_wrench_in_the_measurement_frame_of_a_pm():
    out = run("stiffness", model_path("mechanism_I.urdf"), "--pose", "I-d", "--frame", "measurement").stdout
    assert "frame: measurement, measurement frame (Eq. 6.26): ee: (0.18, 0.14, 0) m, axes at rpy 0, 0, 0.785398 rad" \
        in out
    import json
    data = json.loads(run("stiffness", model_path("mechanism_I.urdf"), "--pose", "I-d", "--frame", "measurement",
                          "--json").stdout)
    mech = pm2e_pin.load_mechanism(model_path("mechanism_I.urdf"))
    K = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-d"), frame="measurement").K.values
    assert data["frame"] == "measurement" and np.allclose(data["K"], K, rtol=1e-15, atol=0)
    w = json.loads(run("wrench", model_path("mechanism_I.urdf"), "--pose", "I-d", "--frame", "world", "--json").stdout)
    W = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-d"), frame="world").wrench.values
    assert np.allclose(w["wrench"], W, atol=1e-14) and w["reference_point"] == [0.0, 0.0, 0.0]
    bad = run("stiffness", model_path("griffis_duffy_3rpr.urdf"), "--frame", "measurement", check=False)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "has no <pm2e:measurement> frame" in bad.stderr


def test_wrench_change_of_a_pm_is_in_the_frames_of_the_pose_before(mech_I):
    """Eq. 6.29 for one end-effector: the change from I-a to I-f about the point where the reference
    point was at I-a (fixed in space), not the difference of the wrenches about two points."""
    import json
    data = json.loads(run("wrench", model_path("mechanism_I.urdf"), "--pose", "I-f", "--relative-to", "I-a",
                          "--json").stdout)
    a, f = pm2e_pin.assemble(mech_I, "I-a"), pm2e_pin.assemble(mech_I, "I-f")
    Wa, Wf = pm2e_pin.net_wrench(mech_I, a).values, pm2e_pin.net_wrench(mech_I, f).values
    d = f.reference_point("ee") - a.reference_point("ee")
    m_f_at_a = Wf[0] + d[0] * Wf[2] - d[1] * Wf[1]  # the moment of I-f's wrench about I-a's point
    assert np.allclose(data["wrench"], [m_f_at_a - Wa[0], Wf[1] - Wa[1], Wf[2] - Wa[2]], atol=1e-12)
    assert data["reference_point"] == a.reference_point("ee").tolist()
