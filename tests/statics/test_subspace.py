"""Reduced-mobility end-effectors: K on the declared directions (statics/subspace.py), checked by hand."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.errors import ModelError
from pm2e_pin.labelled import LabelledVector
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.deflection import deflection
from pm2e_pin.statics.finite_difference import stiffness_fd
from pm2e_pin.statics.subspace import RestrictedStiffness, restrict_matrix


@pytest.fixture(scope="module")
def five_bar():
    return pm2e_pin.load_mechanism(model_path("five_bar.urdf"))


@pytest.fixture(scope="module")
def delta():
    return pm2e_pin.load_mechanism(model_path("delta.urdf"))


def _world(mech, cfg, link):
    return cfg.data.oMf[mech.model.getFrameId(link, pin.BODY)]


@pytest.mark.parametrize("pose", ["home", "left", "high"])
def test_five_bar_K_is_2x2_and_equals_J_inv_T_Kq_J_inv_by_hand(five_bar, pose):
    """The 5-bar's point: dtheta_i = u_i . dp / (u_i . t_i), u_i from the elbow to the point, t_i the
    elbow's velocity per unit motor angle; K = J^-T diag(k) J^-1 with those rows (no loading term)."""
    cfg = pm2e_pin.assemble(five_bar, pose)
    res = stiffness(five_bar, cfg, "none")
    assert isinstance(res, RestrictedStiffness) and res.K.rows == ("x", "y") and res.constrained == ("rz",)
    p = cfg.reference_point("ee")[:2]
    rows, k = [], []
    for c in five_bar.chains:
        motor, elbow = c.joints
        base = cfg.data.oMi[motor.joint_id].translation[:2]
        e = cfg.data.oMi[elbow.joint_id].translation[:2]
        u = p - e
        t = np.array([-(e - base)[1], (e - base)[0]])  # d e / d theta: rotation of the proximal link about z
        rows.append(u / (u @ t))
        k.append(motor.role.stiffness)
    Jinv = np.array(rows)
    K_hand = Jinv.T @ np.diag(k) @ Jinv
    assert np.abs(res.K.values - K_hand).max() <= 1e-12 * np.abs(K_hand).max()
    full = res.full.K.values  # the point body's rotation: no stiffness, no coupling (forces pass by it)
    scale = np.abs(full).max()
    assert np.abs(full[0]).max() <= 1e-12 * scale and np.abs(full[:, 0]).max() <= 1e-12 * scale


@pytest.mark.parametrize("pose", ["home", "left", "high"])
def test_five_bar_exact_K_on_x_y_equals_finite_differences(five_bar, pose):
    cfg = pm2e_pin.assemble(five_bar, pose)
    K = stiffness(five_bar, cfg, "exact").K.values
    K_fd = restrict_matrix(five_bar, stiffness_fd(five_bar, cfg)).values
    assert np.abs(K - K_fd).max() / np.abs(K).max() < 1e-6


@pytest.mark.parametrize("pose", ["home", "offset", "low"])
def test_delta_K_is_3x3_and_equals_the_rods_lines_of_action(delta, pose):
    """Independently: each rod is a two-force member along s_i (elbow to ball); for a translation dp of
    the platform, dtheta_i = s_i . dp / (s_i . t_i) with t_i the elbow's velocity per unit motor angle,
    so K = sum_i k_i s_i s_i^T / (s_i . t_i)^2 (unloaded)."""
    cfg = pm2e_pin.assemble(delta, pose)
    res = stiffness(delta, cfg, "none")
    assert res.K.rows == ("x", "y", "z") and res.constrained == ("rx", "ry", "rz")
    K_lines = np.zeros((3, 3))
    for i, c in enumerate(delta.chains, start=1):
        motor = c.joints[0]
        Mb = cfg.data.oMi[motor.joint_id]
        elbow = cfg.data.oMi[c.joints[1].joint_id].translation
        ball = _world(delta, cfg, f"leg{i}_ball").translation
        s = (ball - elbow) / np.linalg.norm(ball - elbow)
        t = np.cross(Mb.rotation[:, 2], elbow - Mb.translation)  # rotation about the motor axis
        K_lines += motor.role.stiffness * np.outer(s, s) / (s @ t) ** 2
    assert np.abs(res.K.values - K_lines).max() <= 1e-12 * np.abs(K_lines).max()


@pytest.mark.parametrize("pose", ["offset", "low"])
def test_delta_exact_K_on_translations_equals_finite_differences(delta, pose):
    cfg = pm2e_pin.assemble(delta, pose)
    K = stiffness(delta, cfg, "exact").K.values
    K_fd = restrict_matrix(delta, stiffness_fd(delta, cfg)).values
    assert np.abs(K - K_fd).max() / np.abs(K).max() < 1e-6


def test_delta_deflection_under_a_moment_leaves_it_to_the_constraint(delta):
    cfg = pm2e_pin.assemble(delta, "offset")
    res = stiffness(delta, cfg, "thesis")
    w = LabelledVector(np.array([0.3, 0.0, 0.0, 1.0, 0.0, -5.0]), ("rx", "ry", "rz", "x", "y", "z"))
    d = deflection(delta, res, w)
    assert d.twist.axes == ("x", "y", "z")
    assert np.allclose(d.twist.values, np.linalg.solve(res.K.values, [1.0, 0.0, -5.0]), rtol=1e-12)
    assert "mx=0.3" in d.warning and "constraint" in d.warning


def test_declared_directions_the_mechanism_cannot_realise_name_the_missing_ones():
    mech = pm2e_pin.load_mechanism(model_path("three_rps.urdf"), ee_directions="translations")
    cfg = pm2e_pin.assemble(mech, "home")
    with pytest.raises(ModelError, match=r"cannot move end-effector 'platform' along x y at pose 'home'"):
        stiffness(mech, cfg)


def test_directions_that_the_mechanism_permits_are_accepted_and_labelled():
    mech = pm2e_pin.load_mechanism(model_path("three_rps.urdf"), ee_directions="rx ry z")
    res = stiffness(mech, pm2e_pin.assemble(mech, "home"))
    full = res.full.K
    assert res.K.rows == ("rx", "ry", "z")
    assert res.K["z", "z"] == full["z", "z"] and res.K["rx", "ry"] == full["rx", "ry"]


@pytest.mark.parametrize("text, problem", [("x q", "direction 'q' is not one of"), ("x x", "given twice"),
                                           ("", "names no direction")])
def test_bad_directions_are_one_clear_error(text, problem):
    with pytest.raises(ModelError, match=problem):
        pm2e_pin.load_mechanism(model_path("delta.urdf"), ee_directions=text)


def test_a_pm2e_with_declared_directions_gets_the_block_on_both_end_effectors(tmp_path):
    text = (model_path("mechanism_III.urdf")).read_text()
    for ee in ("ee1", "ee2"):
        text = text.replace(f'<pm2e:end_effector name="{ee}" link="{ee}">',
                            f'<pm2e:end_effector name="{ee}" link="{ee}" directions="x y">')
    path = tmp_path / "m3.urdf"
    path.write_text(text)
    mech = pm2e_pin.load_mechanism(path)
    full_mech = pm2e_pin.load_mechanism(model_path("mechanism_III.urdf"))
    res = stiffness(mech, pm2e_pin.assemble(mech, "III-a"))
    full = stiffness(full_mech, pm2e_pin.assemble(full_mech, "III-a")).K
    assert res.K.rows == ("e1.x", "e1.y", "e2.x", "e2.y") and res.constrained == ("e1.rz", "e2.rz")
    assert all(res.K[a, b] == full[a, b] for a in res.K.rows for b in res.K.rows)


def test_ball_closure_frames_that_cannot_meet_at_the_home_pose_are_one_line(tmp_path):
    text = model_path("delta.urdf").read_text().replace('<origin xyz="0.05 0 0" rpy="0 0 0"/>',
                                                        '<origin xyz="2.0 0 0" rpy="0 0 0"/>')
    assert text != model_path("delta.urdf").read_text()
    path = tmp_path / "far.urdf"
    path.write_text(text)
    mech = pm2e_pin.load_mechanism(path)
    with pytest.raises(pm2e_pin.PoseError, match=r"pose 'home': unreachable: loop 'leg1' cannot close: its end would "
                                                 r"be 1.84\d* m from its first joint, beyond the chain's reach"):
        pm2e_pin.assemble(mech, "home")
