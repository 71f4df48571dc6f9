"""The assembly of many poses at once (pm2e_pin.kinematics.batched_assembly) against
Pinocchio and the single-pose assembly, on every bundled model."""
from __future__ import annotations

import numpy as np

from pm2e_pin.kinematics.assembly import home_configuration
from pm2e_pin.kinematics.batched import BatchedMechanism, State
from pm2e_pin.kinematics.batched_assembly import solve, wrap_angles
from pm2e_pin.model.mechanism import wrap_angle


def test_solve_converges_to_the_single_pose_assembly_from_perturbed_seeds(batched_model):
    mech, kin = batched_model
    cfg = home_configuration(mech)
    base = kin.state_of(cfg)
    rng = np.random.default_rng(2)
    N = 20
    planar = np.array([1.0, 1.0, 0.0]) if mech.planar else 1.0
    seeds = State(base.qj + 0.02 * rng.normal(size=(N, base.qj.shape[1])), np.repeat(base.Rb, N, 0),
                  np.repeat(base.pb, N, 0) + 1e-3 * rng.normal(size=(N,) + base.pb.shape[1:]) * planar)
    targets = {n: (np.repeat(M.rotation[None], N, 0), np.repeat(M.translation[None], N, 0)) for n, M in cfg.ee.items()}
    sol = solve(kin, seeds, targets)
    assert sol.ok.all()
    assert sol.residual.max() < 1e-12
    q_single = np.array([cfg.q[j.idx_q] for j in kin.coordinates])
    d = sol.state.qj - q_single
    d = np.where(kin.revolute, np.angle(np.exp(1j * d)), d)  # a joint at +-pi may be wrapped either way
    assert np.abs(d).max() < 1e-10


def test_a_pose_out_of_reach_is_returned_as_not_assembled(mech_I):
    kin = BatchedMechanism(mech_I)
    cfg = home_configuration(mech_I)
    s = kin.state_of(cfg)
    far = {n: (M.rotation[None], M.translation[None] + np.array([[5.0, 0.0, 0.0]])) for n, M in cfg.ee.items()}
    sol = solve(kin, s, far)
    assert not sol.ok[0]


def test_wrap_angles_is_wrap_angle_batched():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(50, 3)) * 10
    limits = np.array([[-np.pi, np.pi], [0.0, 2 * np.pi], [-20.0, 20.0]])
    center = np.array([0.0, 4.7, 1.0])
    out = wrap_angles(q, limits, center, np.array([True, True, True]))
    ref = np.array([[wrap_angle(v, *limits[k], center[k]) for k, v in enumerate(row)] for row in q])
    assert np.abs(out - ref).max() < 1e-12
