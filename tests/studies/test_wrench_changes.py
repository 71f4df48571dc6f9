"""The wrench changes of a record (pm2e_pin.studies.wrench_changes): the measured change in a
turned and offset sensor frame by hand (Eqs. 3.22, 6.30), the predicted changes against the
re-assembled differential change (Eqs. 3.23, 6.1, 6.29), the static prediction (Eq. 5.62)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from support import validation_record as record

import pm2e_pin
from pm2e_pin.statics.frames import frame_points, wrench_map
from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import simulation as S
from pm2e_pin.studies import wrench_changes as W


def test_measured_change_by_hand_in_a_turned_and_offset_sensor_frame(mech_I):
    """Eq. 3.22 for a planar sensor at h_s = 0 (Mechanism I), turned with the platform: after a
    rotation dtheta and a shift (dx, dy), the reading [m, fx, fy] in B is, in A: forces turned by
    dtheta, moment about A's origin m + (r_B - r_A) x f."""
    theta, dth, d = math.pi / 4, 0.1, np.array([0.004, -0.002])
    r, cfg = record(mech_I, "I-d", "ee", f"rz={dth}rad,x={d[0]}m,y={d[1]}m", [0.3, 1.0, -2.0], [0.5, 2.0, 0.7])
    F = W.comparison_frame(mech_I, cfg, r, "measurement")
    assert np.allclose(F.rotation[:2, :2], [[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    got = W.measured_change(mech_I, cfg, r, F)
    c, s = math.cos(dth), math.sin(dth)
    f_A = np.array([[c, -s], [s, c]]) @ np.array([2.0, 0.7])  # B's axes are A's turned by dth
    c0, s0 = math.cos(theta), math.sin(theta)
    shift_A = np.array([[c0, s0], [-s0, c0]]) @ d  # the reference point moved by d (world), in A's axes
    m_A = 0.5 + shift_A[0] * f_A[1] - shift_A[1] * f_A[0]
    assert np.allclose(got, [m_A - 0.3, f_A[0] - 1.0, f_A[1] + 2.0], atol=1e-14)
    # the same change in the frame E (world axes at the reference point): the forces turned by theta
    E = W.comparison_frame(mech_I, cfg, r, "ee")
    in_E = W.measured_change(mech_I, cfg, r, E)
    R = np.array([[c0, -s0], [s0, c0]])
    assert np.allclose(in_E, [got[0], *(R @ got[1:])], atol=1e-14)


@pytest.mark.parametrize("pose, disp", [("I-d", "x=0.1mm"), ("I-d", "y=0.1mm"), ("I-g", "rz=0.002rad")])
def test_exact_predicts_the_differential_change_of_a_small_displacement(mech_I, pose, disp):
    """The exact K is the derivative of the wrench about points that move with the end-effector; in
    the sensor frame, fixed in space, it predicts the re-assembled change to first order only with
    the moment of the preload about the moved point (dp x f)."""
    r, cfg = record(mech_I, pose, "ee", disp, [0, 0, 0], [0, 0, 0])
    poses = W.Poses(mech_I, "x")
    F = W.comparison_frame(mech_I, cfg, r, "measurement")
    D = W.predicted_change(mech_I, poses, cfg, r, "differential", F)
    E = W.predicted_change(mech_I, poses, cfg, r, "exact", F)
    scale = np.abs(D).max()
    assert np.abs(E - D).max() < 2e-3 * scale  # first order: the displacement is 1e-4 m, 2e-3 rad
    res = pm2e_pin.stiffness(mech_I, cfg, "exact")
    plain = wrench_map(mech_I, frame_points(mech_I, cfg, "ee"), [F]) @ (-res.K.values @ r.displacement)
    if "rz" not in disp:  # without the moment-arm term the moment is off by dp x f
        assert abs(plain[0] - D[0]) > 0.05 * abs(D[0])


def test_exact_rigid_predicts_the_differential_change_of_mechanism_IV_along_its_dofs(mech_IV):
    poses = W.Poses(mech_IV, "x")
    for disp in ("e1.x=-0.1mm,e2.x=0.1mm", "e1.z=0.1mm,e2.z=0.1mm"):
        for ee in ("ee1", "ee2"):
            r, cfg = record(mech_IV, "IV-c", ee, disp, np.zeros(6), np.zeros(6))
            F = W.comparison_frame(mech_IV, cfg, r, "measurement")
            D = W.predicted_change(mech_IV, poses, cfg, r, "differential", F)
            E = W.predicted_change(mech_IV, poses, cfg, r, "exact-rigid", F)
            assert np.abs(E - D).max() < 2e-3 * np.abs(D).max(), (disp, ee)


def test_the_static_prediction_is_pm2e_wrench_in_the_measurement_frames_less_the_zero_reading(mech_IV):
    from pm2e_pin.statics.pm2e import static_wrenches
    eps = S.parse_resolutions(None)
    poses = W.Poses(mech_IV, None)
    b0, a0 = pm2e_pin.named_pose(mech_IV, "b0"), pm2e_pin.named_pose(mech_IV, "a0")
    W_b0 = static_wrenches(mech_IV, pm2e_pin.assemble(mech_IV, "b0"), "measurement").values
    W_a0 = static_wrenches(mech_IV, pm2e_pin.assemble(mech_IV, "a0"), "measurement").values
    for i, ee in enumerate(("ee1", "ee2")):
        plain = W.static_prediction(mech_IV, poses, M.Record(1, "r", b0, ee, eps, kind="static"))
        zeroed = W.static_prediction(mech_IV, poses, M.Record(1, "r", b0, ee, eps, kind="static", zero_pose=a0))
        assert np.allclose(plain, W_b0[6 * i:6 * i + 6], atol=1e-14)
        assert np.allclose(zeroed, W_b0[6 * i:6 * i + 6] - W_a0[6 * i:6 * i + 6], atol=1e-14)
