"""Eq. 6.29 (pm2e_pin.studies.differential): the change of the end-effector wrench(es) between a pose
and a close re-assembled one, in frames fixed where the end-effectors were, is -K dx to first order
(K the rigid ``exact`` stiffness, plus the moment of the force about the moved reference point, since
K's frames move with the end-effectors): the remainder is second order in the displacement."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.model.poses import Pose, displaced
from pm2e_pin.statics.frames import frame_points
from pm2e_pin.studies.differential import differential_wrench, displacement_in, wrenches_in

CASES = [  # model, pose, direction of the displacement (None: random, the model has six freedoms per EE)
    ("mechanism_I.urdf", "I-a", None), ("mechanism_I.urdf", "I-c", None), ("mechanism_I.urdf", "I-f", None),
    ("griffis_duffy_3rpr.urdf", "GD", None), ("griffis_duffy_6ups.urdf", "GD", None),
    ("mechanism_IV.urdf", "a0", np.r_[0, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0.0]),  # the EEs apart along x
]


def six(mech, sub) -> np.ndarray:
    t = np.zeros(6)
    t[[2, 3, 4] if mech.planar else slice(None)] = sub
    return t


def remainder(mech, cfg, frames, K, W0, dx) -> tuple[float, float]:
    """|dW - (-K dx + dp x f)| and |dW| of the displacement dx (stacked per end-effector)."""
    n = len(dx) // len(mech.end_effectors)
    placements, arm = {}, np.zeros_like(dx)
    for i, ee in enumerate(mech.end_effectors):
        t = six(mech, dx[i * n:(i + 1) * n])
        placements[ee] = displaced(cfg.ee[ee], t, cfg.reference_point(ee))
        m = np.cross(t[3:], six(mech, W0[i * n:(i + 1) * n])[3:])
        arm[i * n:i * n + (1 if mech.planar else 3)] = m[2] if mech.planar else m
    after = pm2e_pin.assemble(mech, Pose(placements), start=cfg, reference=cfg.reference_local)
    dW = differential_wrench(mech, cfg, after, frames).values
    return float(np.abs(dW - (-K @ dx + arm)).max()), float(np.abs(dW).max())


@pytest.mark.parametrize("name, pose, direction", CASES)
def test_the_wrench_change_is_minus_K_dx_to_first_order(name, pose, direction):
    mech = pm2e_pin.load_mechanism(model_path(name))
    cfg = pm2e_pin.assemble(mech, pose)
    frames = frame_points(mech, cfg, "ee")
    K = pm2e_pin.stiffness(mech, cfg, "exact", structural=False).K.values
    W0 = wrenches_in(mech, cfg, frames).values
    d = np.random.default_rng(0).normal(size=len(K)) if direction is None else direction
    errors = [remainder(mech, cfg, frames, K, W0, h * d) for h in (4e-4, 2e-4, 1e-4)]
    # measured: |remainder| / |dW| 1.6e-5 (GD 3RPR) to 7.0e-4 (Mechanism IV) at h = 1e-4; halving h
    # divides it by 3.9965 to 4.0003
    assert errors[-1][0] < 3e-3 * errors[-1][1]
    for (e0, _), (e1, _) in zip(errors, errors[1:]):
        assert 3.9 < e0 / e1 < 4.1, errors


def test_the_wrenches_in_two_frames_differ_by_the_moment_of_the_force(mech_I):
    """wrenches_in: the same force in any frame with world axes; the moment about a point shifted by
    r is m - r x f (Eq. 2.20)."""
    cfg = pm2e_pin.assemble(mech_I, "I-c")
    p = cfg.reference_point("ee")
    r = np.array([0.03, -0.02, 0.0])
    at_p = wrenches_in(mech_I, cfg, [pin.SE3(np.eye(3), p)])
    at_q = wrenches_in(mech_I, cfg, [pin.SE3(np.eye(3), p + r)])
    assert at_p.axes == ("rz", "x", "y")
    f = np.r_[at_p["x"], at_p["y"], 0.0]
    assert abs(f[:2]).max() > 1.0  # the preloaded springs push the end-effector
    assert np.allclose([at_q["x"], at_q["y"]], f[:2], rtol=1e-12, atol=0)
    assert np.isclose(at_q["rz"], at_p["rz"] - np.cross(r, f)[2], rtol=1e-10, atol=1e-12 * abs(f).max())


def test_a_displacement_in_frames_at_the_reference_point_with_world_axes_is_unchanged(gd_6ups):
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    twist = np.random.default_rng(2).normal(size=6)
    p = cfg.reference_point("ee")
    same = displacement_in(gd_6ups, cfg, twist, [pin.SE3(np.eye(3), p)])
    assert np.allclose(same, twist, rtol=0, atol=1e-14)
    r = np.array([0.1, 0.2, -0.05])  # the velocity of a point r further: v + w x r
    shifted = displacement_in(gd_6ups, cfg, twist, [pin.SE3(np.eye(3), p + r)])
    assert np.allclose(shifted, np.r_[twist[:3], twist[3:] + np.cross(twist[:3], r)], rtol=0, atol=1e-14)
