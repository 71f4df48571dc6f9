"""model/poses.py: named poses of a model file, URDF roll-pitch-yaw, typed poses, and the finite-twist
chart used for finite differences."""
from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS
from lxml import etree

import pm2e_pin
from pm2e_pin.errors import PoseError
from pm2e_pin.model.extension import NS
from pm2e_pin.model.poses import (displaced, named_pose, parse_assignments, parse_pose_text, placement, pose_dict,
                                  pose_text)

RNG = np.random.default_rng(19)


def rotation_about(axis, angle):
    return pin.exp3(np.asarray(axis, float) * angle)


def test_rpy_is_urdf_convention():
    """R = Rz(yaw) Ry(pitch) Rx(roll), checked against products of Pinocchio's exponential map."""
    for roll, pitch, yaw in RNG.uniform(-1.5, 1.5, (50, 3)):
        R = placement((0, 0, 0), (roll, pitch, yaw)).rotation
        expected = rotation_about([0, 0, 1], yaw) @ rotation_about([0, 1, 0], pitch) @ rotation_about([1, 0, 0], roll)
        assert np.abs(R - expected).max() < 1e-14  # measured: 4e-16


def test_pose_text_round_trip_spatial_and_planar():
    """parse_pose_text(pose_text(M)) is M (to the 6 digits pose_text prints), pose_dict its exact inverse."""
    for _ in range(100):
        xyz, rpy = RNG.uniform(-1, 1, 3), RNG.uniform(-1.5, 1.5, 3)  # |pitch| < pi/2: one rpy per rotation
        M = placement(xyz, rpy)
        d = pose_dict(M, planar=False)
        assert np.abs(np.array([d[k] for k in ("roll", "pitch", "yaw")]) - rpy).max() < 1e-13  # measured: 2e-15
        back = parse_pose_text(",".join(f"{k}={v!r}" for k, v in d.items()), planar=False)
        assert np.abs(back.homogeneous - M.homogeneous).max() < 1e-13
        printed = parse_pose_text(pose_text(M, planar=False), planar=False)
        assert np.abs(printed.homogeneous - M.homogeneous).max() < 1e-5  # 6 significant digits
        planar = placement((xyz[0], xyz[1], 0.0), (0.0, 0.0, rpy[2]))
        dp = pose_dict(planar, planar=True)
        assert set(dp) == {"x", "y", "rz"} and abs(dp["rz"] - rpy[2]) < 1e-13
        assert np.abs(parse_pose_text(pose_text(planar, True), True).homogeneous - planar.homogeneous).max() < 1e-5


def test_named_pose_is_what_the_file_declares():
    """Every named pose of Mechanism III: its placements are the file's xyz and rpy."""
    path = MODELS / "mechanism_III.urdf"
    mech = pm2e_pin.load_mechanism(path)
    declared = etree.parse(str(path)).getroot().findall(f"{{{NS}}}pose")
    assert [p.get("name") for p in declared] == list(mech.poses)
    for el in declared:
        pose = named_pose(mech, el.get("name"))
        assert pose.name == el.get("name") and pose.label == f"pose '{el.get('name')}'"
        ees = el.findall(f"{{{NS}}}ee")
        assert sorted(e.get("name") for e in ees) == sorted(pose.ee) == sorted(mech.end_effectors)
        for ee_el in ees:
            M = pose.ee[ee_el.get("name")]
            xyz = [float(v) for v in ee_el.get("xyz").split()]
            rpy = [float(v) for v in (ee_el.get("rpy") or "0 0 0").split()]
            assert np.abs(M.translation - xyz).max() < 1e-15
            assert np.abs(pin.rpy.matrixToRpy(M.rotation) - rpy).max() < 1e-13


@pytest.mark.parametrize("text, problem", [
    ("x=1,w=2", "unknown coordinate 'w' (names: x, y, rz)"),
    ("x=1,x=2", "coordinate 'x' given twice"),
    ("x", "'x' is not name=value"),
    ("x=abc", "'abc' is not a number"),
    ("y=nan", "'nan' is not finite"),
])
def test_typed_pose_errors(text, problem):
    with pytest.raises(PoseError) as exc:
        parse_pose_text(text, planar=True)
    assert str(exc.value).startswith("--ee: ") and problem in str(exc.value)


def test_assignments_omitted_are_absent():
    assert parse_assignments(" x=1 , ,rz=-0.5", ("x", "y", "rz"), "--ee", "coordinate") == {"x": 1.0, "rz": -0.5}
    M = parse_pose_text("rz=0.3", planar=True)
    assert np.abs(M.translation).max() == 0.0 and re.fullmatch(r"x=0,y=0,rz=0\.3", pose_text(M, True))


def test_displaced_inverts_to_its_twist():
    """The finite-twist chart: M' = displaced(M, [dphi; dp], r) rotates by exp(dphi) about r and moves r by
    dp, so log3(R' R^T) = dphi and r' = r + dp, for random twists up to 1 rad and 1 m."""
    for _ in range(200):
        M = placement(RNG.uniform(-1, 1, 3), RNG.uniform(-1.5, 1.5, 3))
        twist = np.concatenate([RNG.uniform(-1, 1, 3) * RNG.uniform(0, 1) / np.sqrt(3), RNG.uniform(-1, 1, 3)])
        r = RNG.uniform(-1, 1, 3)
        Md = displaced(M, twist, r)
        assert np.abs(pin.log3(Md.rotation @ M.rotation.T) - twist[:3]).max() < 5e-14  # measured: 5e-16
        # a point rigidly attached to M at r moves to r + dp
        local = M.actInv(r)
        assert np.abs(Md.act(local) - (r + twist[3:])).max() < 1e-13  # measured: 1.7e-15
        # the inverse displacement undoes it
        back = displaced(Md, np.concatenate([-twist[:3], -twist[3:]]), r + twist[3:])
        assert np.abs(back.homogeneous - M.homogeneous).max() < 5e-14  # measured: 6e-16


def test_displaced_derivative_at_zero_is_the_twist():
    """Central differences of displaced(M, h t, r) at h = 0: the velocity of a body point p is
    dp + dphi x (p - r), and dR/dh R^T = [dphi]x."""
    h = 1e-6
    for _ in range(20):
        M = placement(RNG.uniform(-1, 1, 3), RNG.uniform(-1.5, 1.5, 3))
        t, r, p = RNG.standard_normal(6), RNG.uniform(-1, 1, 3), RNG.uniform(-1, 1, 3)
        local = M.actInv(p)
        v = (displaced(M, h * t, r).act(local) - displaced(M, -h * t, r).act(local)) / (2 * h)
        assert np.abs(v - (t[3:] + np.cross(t[:3], p - r))).max() < 1e-8  # measured: 3.4e-10 (h = 1e-6)
        dR = (displaced(M, h * t, r).rotation - displaced(M, -h * t, r).rotation) / (2 * h)
        assert np.abs(dR @ M.rotation.T - pin.skew(t[:3])).max() < 1e-8


def test_unknown_pose_names_the_known_ones():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_II.urdf")
    with pytest.raises(PoseError, match=r"pose 'II-z': unknown pose name \(known: II-a, II-b, II-c"):
        named_pose(mech, "II-z")
