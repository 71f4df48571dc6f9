"""``exact`` on a batch of poses (statics/batched_tangent.py) equals ``exact`` pose by pose."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.statics.batched import NotBatchable, check_batch_covers
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.batched_tangent import BatchedTangent
from pm2e_pin.statics.options import AnalysisOptions

#: the bundled models whose every named pose is reached by its end-effector placements and has a finite exact K
STACKED = ["griffis_duffy_3rpr.urdf", "griffis_duffy_6ups.urdf", "mechanism_I.urdf", "mechanism_II.urdf",
           "mechanism_III.urdf", "mechanism_IV.urdf", "pm2e_five_legs.urdf", "rrr_1dof.urdf"]


@pytest.mark.parametrize("model", STACKED)
@pytest.mark.parametrize("frame", ["ee", "world"])
def test_the_stack_of_every_named_pose_gives_each_pose_s_exact_k_and_wrench(model, frame):
    """Measured: 8e-14 of max |K| at most (Mechanism I), the wrench alike."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    cfgs = [pm2e_pin.assemble(mech, p) for p in mech.poses]
    out = BatchedTangent(mech, AnalysisOptions(frame=frame))(np.array([c.q for c in cfgs]),
                                            {n: (np.array([c.ee[n].rotation for c in cfgs]),
                                                 np.array([c.ee[n].translation for c in cfgs]))
                                             for n in mech.end_effectors}, cfgs[0].reference_local)
    assert out.ok.all()
    for n, cfg in enumerate(cfgs):
        ref = stiffness(mech, cfg, "exact", frame=frame)
        scale = np.abs(ref.K.values).max()
        assert np.abs(out.K[n] - ref.K.values).max() <= 1e-12 * scale, (model, n)
        assert np.abs(out.wrench[n] - ref.wrench.values).max() <= 1e-12 * max(1.0, np.abs(ref.wrench.values).max())


def test_what_the_stack_does_not_cover_is_said(mech_I):
    with pytest.raises(NotBatchable, match="loads"):
        check_batch_covers(mech_I, Loads({"ee": np.array([0, 0, 0.01, 1.0, 0, 0])}))
    arm = pm2e_pin.load_mechanism(MODELS / "delta.urdf")  # declares its end-effector's directions
    with pytest.raises(NotBatchable, match="declared"):
        BatchedTangent(arm)
