"""Twists of permission, wrenches of actuation and J_i^-1 against App. A (test oracle)."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.jacobians import chain_screws, inverse_jacobian, mobility, elastic_inverse_jacobian

E3 = np.array([0.0, 0.0, 1.0])
PLANAR = [2, 3, 4]


def appendix_a_wrenches(q2, s2, a):
    """Eqs. A.1-A.6: unit twists and wrenches of a leg of Mechanism I (6-vectors)."""
    n = np.cross(E3, s2)
    t = [np.concatenate((E3, -np.cross(q2 * s2 - a, E3))), np.concatenate((np.zeros(3), s2)),
         np.concatenate((E3, np.cross(a, E3)))]
    w = [np.concatenate((np.cross(a, n), n)), np.concatenate((np.cross(a, s2), s2)),
         np.concatenate((-np.cross(q2 * s2 - a, n), n))]
    return t, w


@pytest.mark.parametrize("pose", ["I-a", "I-d", "I-e"])
def test_mechanism_I_inverse_jacobian_equals_eq_3_3(mech_I, pose):
    """Row j of J_i^-1 is w_j^T / (w_j^T t_j) with the twists and wrenches of App. A."""
    cfg = pm2e_pin.assemble(mech_I, pose)
    p = cfg.reference_point("ee")
    for chain in mech_I.chains:
        screws = chain_screws(mech_I, cfg, chain)
        q1, q2 = cfg.q[chain.joints[0].idx_q], cfg.q[chain.joints[1].idx_q]
        s2 = np.array([np.cos(q1), np.sin(q1), 0.0])
        a = cfg.data.oMf[chain.tip_frame].translation - p
        t, w = appendix_a_wrenches(q2, s2, a)
        assert np.allclose(screws.permission, np.array(t).T[PLANAR], atol=1e-12)
        expected = np.array([wj[PLANAR] / (wj @ tj) for wj, tj in zip(w, t)])
        assert np.allclose(screws.inverse_jacobian, expected, atol=1e-9)


def test_wrenches_are_reciprocal_to_all_twists_but_their_own(gd_6ups):
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    for chain in gd_6ups.chains:
        s = chain_screws(gd_6ups, cfg, chain)
        assert np.allclose(s.wrenches_of_actuation @ s.permission, np.eye(6), atol=1e-10)


def test_elastic_inverse_jacobian_keeps_the_spring_rows(mech_I):
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    screws = [chain_screws(mech_I, cfg, c) for c in mech_I.chains]
    assert inverse_jacobian(screws).shape == (9, 3)
    Je = elastic_inverse_jacobian(screws)
    assert Je.shape == (3, 3)
    assert np.allclose(Je, inverse_jacobian(screws)[[1, 4, 7]])


def test_spring_wrench_of_the_6ups_is_a_force_along_the_leg(gd_6ups):
    """Eq. 4.23: the wrench of actuation of the spring is [a_i x s_i3; s_i3] (unit)."""
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    r = cfg.reference_point("ee")
    for chain in gd_6ups.chains:
        w = chain_screws(gd_6ups, cfg, chain).inverse_jacobian[2]
        A = cfg.data.oMf[chain.tip_frame].translation
        B = cfg.data.oMi[chain.base_joint.joint_id].translation
        s = (A - B) / np.linalg.norm(A - B)
        assert np.allclose(w, np.concatenate((np.cross(A - r, s), s)), atol=1e-10)


def test_mobility(mech_I, gd_6ups, ur10):
    for mech, pose in ((mech_I, "I-a"), (gd_6ups, "GD"), (ur10, "ready")):
        mob = mobility(mech, pm2e_pin.assemble(mech, pose))
        assert mob.dof == mech.dim and mob.redundant == 0


def test_singular_chain_is_reported(ur10):
    cfg = pm2e_pin.assemble(ur10, "wrist-singular")
    with pytest.raises(pm2e_pin.SingularityError, match=r"chain 'tool'.*linearly dependent.*'wrist-singular'"):
        chain_screws(ur10, cfg, ur10.chains[0])
