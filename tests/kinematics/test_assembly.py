"""Assembly against the closed-form inverse kinematics of the thesis (test oracles only)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.model.poses import Pose, parse_pose_text
from pm2e_pin.studies.published import (
    SECT_4_3_1_JOINTS,
    SECT_4_3_2_JOINTS,
    TABLE_3_1,
    TABLE_3_2,
    app_a_inverse_kinematics,
    app_b_joint_angles,
)


def same_angle(a, b, tol):
    return abs(math.remainder(a - b, 2 * math.pi)) < tol


def printed_as(value, printed, digits=4):
    """``printed`` is ``value`` at the thesis's precision: rounded or truncated to ``digits``
    decimals (the thesis does both: 5.30015 rad is printed 5.3001)."""
    return printed in (round(value, digits), math.floor(value * 10 ** digits) / 10 ** digits)


def printed_angle(value, printed):
    return printed_as(value % (2 * math.pi), printed)


#: the closed-form inverse kinematics (App. A, App. B) is met to round-off: 6e-14 and 2.4e-13
#: rad or m measured; these bounds are a few times that
IK_TOL_I, IK_TOL_II = 2e-13, 1e-12


def joint_values(mech, cfg, chain):
    return [float(cfg.q[j.idx_q]) for j in mech.chain(chain).joints]


@pytest.mark.parametrize("pose", sorted(TABLE_3_1))
def test_mechanism_I_joints_equal_appendix_A_inverse_kinematics(mech_I, pose):
    cfg = pm2e_pin.assemble(mech_I, pose)
    assert cfg.residual < 1e-12
    for i, (q1, q2, q3) in enumerate(app_a_inverse_kinematics(*TABLE_3_1[pose]), start=1):
        r1, p, r2 = joint_values(mech_I, cfg, f"leg{i}")
        assert same_angle(r1, q1, IK_TOL_I) and abs(p - q2) < IK_TOL_I and same_angle(r2, q3, IK_TOL_I), (pose, i)


def test_griffis_duffy_3rpr_joints_equal_sect_4_3_1(gd_3rpr):
    cfg = pm2e_pin.assemble(gd_3rpr, "GD")
    for leg, (q1, q2) in SECT_4_3_1_JOINTS.items():
        r1, p, _ = joint_values(gd_3rpr, cfg, leg)
        assert printed_angle(r1, float(q1)) and printed_as(p, float(q2)), (leg, r1, p)


def test_griffis_duffy_6ups_joints_equal_sect_4_3_2(gd_6ups):
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    for leg, (q1, q2, q3) in SECT_4_3_2_JOINTS.items():
        u1, u2, p, *_ = joint_values(gd_6ups, cfg, leg)
        assert printed_angle(u1, float(q1)) and printed_angle(u2, float(q2)) and printed_as(p, float(q3)), \
            (leg, u1, u2, p)


def test_griffis_duffy_6ups_platform_points(gd_6ups):
    """The assembled attachment points are p + R a_i with R = Rz(pi/2) Rx(3pi/4) Rz(0.9553) (ZXZ)."""
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    c, s = math.cos, math.sin

    def rz(t):
        return np.array([[c(t), -s(t), 0], [s(t), c(t), 0], [0, 0, 1]])

    def rx(t):
        return np.array([[1, 0, 0], [0, c(t), -s(t)], [0, s(t), c(t)]])

    R = rz(math.pi / 2) @ rx(3 * math.pi / 4) @ rz(0.9553)
    p = np.array([0.10, 0.04, 0.12])
    u = 0.07
    a = [(u, 0, 0), (u, 0, 0), (u / 2, u * math.sqrt(3) / 2, 0), (u / 2, u * math.sqrt(3) / 2, 0), (0, 0, 0),
         (0, 0, 0)]
    for i, ai in enumerate(a):
        tip = cfg.data.oMf[gd_6ups.chain(f"leg{i + 1}").tip_frame].translation
        assert np.allclose(tip, p + R @ np.array(ai), atol=1e-12)


def test_assembly_is_deterministic_and_path_independent(mech_I):
    """The branch does not depend on what was solved before: the same pose gives the same q."""
    first = pm2e_pin.assemble(mech_I, "I-e").q
    pm2e_pin.assemble(mech_I, "I-g")
    again = pm2e_pin.assemble(mech_I, "I-e").q
    assert np.array_equal(first, again)


def test_explicit_pose_equals_named_pose(mech_I):
    named = pm2e_pin.assemble(mech_I, "I-d")
    explicit = pm2e_pin.assemble(mech_I, Pose({"ee": parse_pose_text(f"x=0.18,y=0.14,rz={math.pi / 4}", True)}))
    assert np.allclose(named.q, explicit.q, atol=1e-12)


def test_unreachable_pose_is_an_error_naming_the_joint(mech_I):
    pose = Pose({"ee": parse_pose_text("x=0.6,y=0.147,rz=0", True)}, name="far")
    with pytest.raises(pm2e_pin.PoseError, match=r"pose 'far'.*unreachable.*leg\d_p"):
        pm2e_pin.assemble(mech_I, pose)


def test_unreachable_spatial_pose_is_an_error(gd_6ups):
    pose = Pose({"ee": parse_pose_text("x=0.1,y=0.04,z=2.0", False)})
    with pytest.raises(pm2e_pin.PoseError, match="unreachable"):
        pm2e_pin.assemble(gd_6ups, pose)


def test_unknown_pose_name_lists_the_known_ones(mech_I):
    with pytest.raises(pm2e_pin.PoseError, match="unknown pose name.*I-a"):
        pm2e_pin.assemble(mech_I, "I-z")


@pytest.mark.parametrize("text, message", [
    ("x=0.1,q=2", "unknown coordinate 'q'"),
    ("x=0.1,x=0.2", "given twice"),
    ("x=abc", "not a number"),
    ("x", "not name=value"),
])
def test_bad_pose_text(text, message):
    with pytest.raises(pm2e_pin.PoseError, match=message):
        parse_pose_text(text, planar=True)


def test_serial_arm_pose_from_joint_values_has_zero_residual(ur10):
    cfg = pm2e_pin.assemble(ur10, "loaded")
    assert cfg.residual == 0.0
    assert math.isclose(cfg.joint_value(ur10, "elbow_joint"), 1.515, abs_tol=1e-12)


@pytest.mark.parametrize("pose, p_z", sorted(TABLE_3_2.items()))
def test_mechanism_II_joints_equal_appendix_B_inverse_kinematics(mech_II, pose, p_z):
    cfg = pm2e_pin.assemble(mech_II, pose)
    assert cfg.residual < 1e-12
    expected = app_b_joint_angles(p_z)
    for leg in ("leg1", "leg2", "leg3"):
        for got, want in zip(joint_values(mech_II, cfg, leg), expected):
            assert same_angle(got, want, IK_TOL_II), (leg, got, want)
    # the spring's rest value 3 pi / 2 and its joint value are on the same turn
    assert abs(joint_values(mech_II, cfg, "leg1")[1] - 1.5 * math.pi) < 0.5


def test_mechanism_II_off_its_one_degree_of_freedom_is_unreachable(mech_II):
    with pytest.raises(pm2e_pin.PoseError, match="unreachable: loop 'leg\\d' cannot close"):
        pm2e_pin.assemble(mech_II, Pose({"ee": parse_pose_text("x=0.01,z=0.197", False)}))
