"""The mobility of any topology (statics/mobility.py, the closures' first order) against the thesis's
count for legs (kinematics.jacobians.mobility, the wrenches of constraint, Sect. 2.2), on every bundled
model with legs and at every named pose: the same degrees of freedom, the same count of redundant
constraints (Mechanisms II and IV: 4) and the same subspace of end-effector twists."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.errors import PoseError, SingularityError
from pm2e_pin.kinematics import jacobians
from pm2e_pin.statics.mobility import closure_mobility, mobility

BUNDLED = sorted(p.name for p in MODELS.glob("*.urdf")) + ["ur10.pm2e.xml", "three_rps.mjcf.xml",
                                                          "three_rps_gepetto.pm2e.xml"]


@pytest.mark.parametrize("model", BUNDLED)
def test_the_closures_count_gives_the_legs_mobility_and_twists(model):
    mech = pm2e_pin.load_mechanism(MODELS / model)
    assert mech.has_legs
    compared = 0
    for pose in mech.poses:
        try:
            cfg = pm2e_pin.assemble(mech, pose)
        except (PoseError, SingularityError):
            continue
        legs, general = jacobians.mobility(mech, cfg), closure_mobility(mech, cfg)
        assert (general.dof, general.redundant) == (legs.dof, legs.redundant), (model, pose)
        assert mobility(mech, cfg).dof == legs.dof
        if legs.twists is not None and legs.dof:  # the same subspace of end-effector twists (projectors)
            P_legs = legs.twists @ legs.twists.T
            P_general = general.twists @ general.twists.T
            assert np.abs(P_legs - P_general).max() < 1e-12, (model, pose)  # measured: 1.1e-14 (Mechanism IV)
        compared += 1
    assert compared >= 1 and compared >= len(mech.poses) - 1  # the UR10's wrist-singular pose at most
