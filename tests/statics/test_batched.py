"""The batched Eq. 2.43 / 6.2 (pm2e_pin.statics.batched) is the single-pose analysis, pose by pose."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.errors import SingularityError
from pm2e_pin.kinematics.batched import NotBatchable, BatchedMechanism, State
from pm2e_pin.kinematics.batched_assembly import assembled
from pm2e_pin.statics.batched import BatchedAnalysis, check_batchable
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.options import AnalysisOptions

CASES = {  # model: the frames it is analysed in
    "mechanism_I.urdf": ("ee",), "griffis_duffy_3rpr.urdf": ("ee",), "griffis_duffy_6ups.urdf": ("ee",),
    "mechanism_II.urdf": ("ee",), "rrr_1dof.urdf": ("ee",), "three_rps.urdf": ("ee",), "ur10.pm2e.xml": ("ee",),
    "mechanism_III.urdf": ("ee", "world", "measurement"), "mechanism_IV.urdf": ("ee", "world", "measurement"),
    "pm2e_five_legs.urdf": ("ee", "world"),
}


def batched_poses(mech, kin, names):
    """Every named pose assembled, as one batch, with its configuration and whether the single-pose
    API refuses its K as singular (``SingularityError``): a named pose that does not assemble fails."""
    cfgs, singular = [], []
    for name in names:
        cfg = pm2e_pin.assemble(mech, name)
        try:
            pm2e_pin.stiffness(mech, cfg, "none", structural=False)
            singular.append(False)
        except SingularityError:
            singular.append(True)
        cfgs.append(cfg)
    states = [kin.state_of(c) for c in cfgs]
    state = State(*(np.concatenate([getattr(s, a) for s in states]) for a in ("qj", "Rb", "pb")))
    ees = {n: (np.array([c.ee[n].rotation for c in cfgs]), np.array([c.ee[n].translation for c in cfgs]))
           for n in mech.end_effectors}
    sol = assembled(kin, state, ees, np.ones(len(cfgs), dtype=bool), 0)  # wrapped joints, as assembly leaves them
    return cfgs, sol.state, ees, np.array(singular)


def variants(mech, model):
    """(loading, moment arm, structural, frame) of every analysis the batched route covers."""
    arms = ("ee", "base") if len(mech.end_effectors) == 1 else ("ee",)
    return [(loading, arm, structural, frame) for loading in ("thesis", "none") for structural in (True, False)
            for frame in CASES[model] for arm in (arms if loading == "thesis" else ("ee",))]


@pytest.mark.parametrize("model", sorted(CASES))
def test_batched_analysis_equals_the_single_pose_analysis_at_every_named_pose(model):
    mech = pm2e_pin.load_mechanism(model_path(model))
    kin = BatchedMechanism(mech)
    cfgs, state, ees, singular = batched_poses(mech, kin, list(mech.poses))
    assert len(cfgs) == len(mech.poses) and (~singular).any()  # every named pose compared or refused by both
    P = kin.placements(state)
    for loading, arm, structural, frame in variants(mech, model):
        options = pm2e_pin.AnalysisOptions(loading=loading, moment_arm=arm, structural=structural, frame=frame)
        out = BatchedAnalysis(kin, options)(P, state, ees)
        assert not out.ok[singular].any(), "a pose the single-pose API refuses as singular is analysed"
        assert out.ok[~singular].all()
        for k in np.flatnonzero(~singular):
            ref = pm2e_pin.stiffness(mech, cfgs[k], options)
            assert out.axes == ref.axes
            scale = np.abs(ref.K.values).max()
            assert np.abs(out.K[k] - ref.K.values).max() <= 1e-12 * scale, (loading, structural, frame)
            assert np.abs(out.wrench[k] - ref.wrench.values).max() <= 1e-12 * max(
                scale, np.abs(ref.wrench.values).max())


@pytest.mark.parametrize("model, loading, loads, why", [
    ("mechanism_I.urdf", "exact", None, "elastic model"),
    ("mechanism_I.urdf", "thesis", Loads({"ee": np.array([0, 0, 0, 1.0, 0, 0])}), "loads"),
    ("delta.urdf", "thesis", None, "declared end-effector directions"),
])
def test_what_the_batched_analysis_does_not_cover_is_said(model, loading, loads, why):
    mech = pm2e_pin.load_mechanism(model_path(model))
    with pytest.raises(NotBatchable, match=why):
        check_batchable(mech, AnalysisOptions(loading=loading, loads=loads))


def test_a_singular_pose_is_not_ok(ur10):
    kin = BatchedMechanism(ur10)
    cfg = pm2e_pin.assemble(ur10, "ready")
    singular = pm2e_pin.assemble(ur10, "wrist-singular")
    with pytest.raises(pm2e_pin.SingularityError):
        pm2e_pin.stiffness(ur10, singular)
    cfgs = [cfg, singular]
    states = [kin.state_of(c) for c in cfgs]
    state = State(*(np.concatenate([getattr(s, a) for s in states]) for a in ("qj", "Rb", "pb")))
    ees = {n: (np.array([c.ee[n].rotation for c in cfgs]), np.array([c.ee[n].translation for c in cfgs]))
           for n in ur10.end_effectors}
    out = BatchedAnalysis(kin)(kin.placements(state), state, ees)
    assert list(out.ok) == [True, False]
