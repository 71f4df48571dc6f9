"""The batched kinematics of many poses (pm2e_pin.kinematics.batched): forward kinematics and joint
twists against Pinocchio at random configurations, on every bundled model."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

import pm2e_pin
from pm2e_pin.kinematics.assembly import home_configuration, with_kinematics
from pm2e_pin.kinematics.batched import State
from pm2e_pin.kinematics.jacobians import spatial_twists


def test_forward_kinematics_and_twists_match_pinocchio_at_random_configurations(batched_model):
    mech, kin = batched_model
    cfg = home_configuration(mech)
    rng = np.random.default_rng(1)
    base = kin.state_of(cfg)
    N = 7
    state = State(base.qj + rng.normal(size=(N, base.qj.shape[1])), np.repeat(base.Rb, N, 0),
                  np.repeat(base.pb, N, 0))
    P = kin.placements(state)
    q = kin.q(state)
    for n in range(N):
        data = pin.Data(mech.model)
        pin.forwardKinematics(mech.model, data, q[n])
        for j in range(mech.model.njoints):
            assert np.abs(P.R[n, j] - data.oMi[j].rotation).max() < 1e-14
            assert np.abs(P.p[n, j] - data.oMi[j].translation).max() < 1e-14
        at = with_kinematics(mech, pm2e_pin.Configuration(q[n], cfg.ee, cfg.reference_local, 0.0, 0.0))
        for k, c in enumerate(mech.chains):
            S = spatial_twists(mech, at, c)[:, :len(c.joints)]
            assert np.abs(kin.chain_twists(P, k)[n] - S).max() < 1e-14
