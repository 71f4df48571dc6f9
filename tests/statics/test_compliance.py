"""Compliance (statics/compliance.py): C = dx/dw with the end-effectors free, K on the freedoms."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS, ROOT

import pm2e_pin
from pm2e_pin.errors import StiffnessError
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.compliance import compliance

GENERAL = ROOT / "tests" / "model" / "general"
FULL_MOBILITY = [("mechanism_I.urdf", "I-b"), ("griffis_duffy_6ups.urdf", "GD"), ("mechanism_II.urdf", "II-c"),
                 ("mechanism_IV.urdf", "IV-b"), ("pm2e_five_legs.urdf", "open"),
                 ("ur10.pm2e.xml", "loaded"), ("rrr_1dof.urdf", "low")]


@pytest.mark.parametrize("model,pose", FULL_MOBILITY)
def test_where_k_is_finite_c_is_its_inverse(model, pose):
    """C (free end-effectors held by the wrench that keeps them at the pose, a dead load) times the
    exact K (held end-effectors, body-fixed reference points) is the identity: the two routes are
    one model (measured: 1e-13 at most)."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    cfg = pm2e_pin.assemble(mech, pose)
    K = stiffness(mech, cfg, "exact").K.values
    C = compliance(mech, cfg, "exact").C.values
    assert np.abs(C @ K - np.eye(len(K))).max() < 1e-10, model


@pytest.mark.parametrize("model,pose", [("five_bar.urdf", "left"), ("delta.urdf", "offset")])
def test_an_end_effector_with_fewer_freedoms_has_a_compliance_of_their_rank(model, pose):
    """The five-bar's point and the Delta's platform translate only: C on all axes has the rank of
    their freedoms (2, 3), and on the declared directions it is the inverse of the declared K."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    cfg = pm2e_pin.assemble(mech, pose)
    for loading in ("exact", "none"):
        res = compliance(mech, cfg, loading)
        K = stiffness(mech, cfg, loading).K
        assert res.rank == len(K.rows), (model, loading)
        idx = [res.C.rows.index(a) for a in K.rows]
        assert np.abs(res.C.values[np.ix_(idx, idx)] @ K.values - np.eye(len(idx))).max() < 1e-10
        others = [i for i, a in enumerate(res.C.rows) if a not in K.rows]
        assert np.abs(res.C.values[others]).max() < 1e-12 * np.abs(res.C.values).max()  # no motion there
        F = res.freedoms.values  # the freedoms are in the declared directions, and K on them is C's inverse there
        assert np.abs(F[others]).max() < 1e-12
        Cf = np.linalg.pinv(F) @ res.C.values @ np.linalg.pinv(F).T
        assert np.abs(Cf @ res.K_freedoms.values - np.eye(res.rank)).max() < 1e-8


def test_a_motion_nothing_resists_is_refused_not_given_a_huge_number():
    """Mechanism I at I-a without its loading term: the springs' lines of action meet at a point, so
    the elastic part resists no rotation about it (the thesis's k_phi comes from the loading term):
    loading none has no bounded compliance, and says so."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    cfg = pm2e_pin.assemble(mech, "I-a")
    with pytest.raises(StiffnessError, match=r"the compliance \(none\) is not bounded"):
        compliance(mech, cfg, "none")
    assert compliance(mech, cfg, "exact").rank == 3


def test_a_tree_mechanism_has_the_compliance_of_the_same_mechanism_as_legs():
    """The five-bar written as a tree (a closure between its two distal links, the end-effector the
    first one's end) has the compliance of the bundled five-bar (legs closing on a point body)."""
    tree = pm2e_pin.load_mechanism(GENERAL / "five_bar_tree.urdf")
    legs = pm2e_pin.load_mechanism(MODELS / "five_bar.urdf")
    for pose in legs.poses:
        for loading in ("exact", "none"):
            a = compliance(tree, pm2e_pin.assemble(tree, pose), loading).C.values
            b = compliance(legs, pm2e_pin.assemble(legs, pose), loading).C.values
            assert np.abs(a - b).max() < 1e-12 * np.abs(b).max(), (pose, loading)
