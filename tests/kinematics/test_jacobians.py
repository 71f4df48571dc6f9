"""Twists of permission, wrenches of actuation and J_i^-1 against App. A (test oracle)."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.kinematics.jacobians import chain_screws, elastic_inverse_jacobian, inverse_jacobian, mobility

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


# ----------------------------------------------------------------------------- virtual joints (Sect. 2.2.2)

import re  # noqa: E402

from conftest import model_path  # noqa: E402

from pm2e_pin.statics.cartesian import stiffness  # noqa: E402


def _mech_II_with(tmp_path, restriction=None, name="m2.urdf"):
    """Mechanism II with its <pm2e:restriction> elements removed or replaced."""
    src = re.sub(r"\s*<pm2e:restriction [^>]*/>", "", model_path("mechanism_II.urdf").read_text())
    if restriction:
        src = src.replace("</robot>", "".join(restriction) + "</robot>")
    f = tmp_path / name
    f.write_text(src)
    return pm2e_pin.load_mechanism(f)


def test_mechanism_II_has_one_dof_and_is_overconstrained(mech_II):
    mob = mobility(mech_II, pm2e_pin.assemble(mech_II, "II-a"))
    assert (mob.dof, mob.constraints, mob.redundant) == (1, 9, 4)


def test_mechanism_II_wrenches_of_actuation_equal_eqs_2_50_to_2_52(mech_II):
    """Rows of J_i^-1 = w_j / (w_j . t_j) with the unit wrenches of Eqs. 2.50-2.52: forces along
    link 2 (through J2 and A), along B-A, and along link 1 (through B and J2)."""
    cfg = pm2e_pin.assemble(mech_II, "II-c")
    r = cfg.reference_point("ee")
    for chain in mech_II.chains:
        s = chain_screws(mech_II, cfg, chain)
        B = cfg.data.oMi[chain.joints[0].joint_id].translation
        J2 = cfg.data.oMi[chain.joints[1].joint_id].translation
        A = cfg.data.oMf[chain.tip_frame].translation
        r1, r2, f2 = ((Q - P) / np.linalg.norm(Q - P) for P, Q in ((B, J2), (J2, A), (B, A)))
        a = A - r
        unit = [np.r_[np.cross(a, r2), r2], np.r_[np.cross(a, f2), f2], np.r_[np.cross(J2 - r, r1), r1]]
        for j, w in enumerate(unit):
            assert np.allclose(s.wrenches_of_actuation[j], w / (w @ s.permission[:, j]), atol=1e-9), (chain.name, j)
            assert np.allclose(s.wrenches_of_actuation[j] @ s.restriction, 0, atol=1e-12)


def test_default_restriction_rule_reproduces_eqs_2_53_to_2_55(mech_II, tmp_path):
    """Without <pm2e:restriction>, the orthogonal complement of the twists of permission spans
    the same twists as Eqs. 2.53-2.55, and K comes out the same with 'thesis' (which holds them
    constant) and 'none'. ('exact' differentiates each rule as defined: twists given in the file
    turn with the end-effector, the complement follows the twists of permission.)"""
    default = _mech_II_with(tmp_path)
    cfg_t, cfg_d = pm2e_pin.assemble(mech_II, "II-a"), pm2e_pin.assemble(default, "II-a")
    for chain in mech_II.chains:
        Tt = chain_screws(mech_II, cfg_t, chain).restriction
        s = chain_screws(default, cfg_d, default.chain(chain.name))
        assert s.restriction_rule == "complement"
        assert np.linalg.matrix_rank(np.hstack((Tt, s.restriction)), tol=1e-9) == 3
    for loading in ("thesis", "none"):
        for structural in (True, False):
            Kt = stiffness(mech_II, cfg_t, loading, structural=structural).K.values
            Kd = stiffness(default, cfg_d, loading, structural=structural).K.values
            assert np.allclose(Kt, Kd, rtol=1e-9, atol=1e-9 * np.abs(Kt).max()), (loading, structural)


def test_unloaded_K_does_not_depend_on_the_twists_of_restriction_but_the_loading_term_may(mech_II, tmp_path):
    """Another choice, mixing a twist of permission ([s; 0] at O') into the first virtual joint:
    J_e^-T K_qe J_e^-1 with structural compliance is unchanged (Eq. 2.39 is invariant); the
    loading term changes, and so does Eq. 3.18's zero stiffness in the 'constrained' directions."""
    e3 = np.array([0.0, 0.0, 1.0])
    restriction = []
    for i, s in enumerate(([0, -1, 0], [1, 0, 0], [0, 1, 0]), start=1):
        s = np.array(s, dtype=float)
        tw = [np.r_[s, s], np.r_[e3, 0, 0, 0], np.r_[np.cross(e3, s), 0, 0, 0]]
        text = "; ".join(" ".join(f"{v:g}" for v in t) for t in tw)
        restriction.append(f'<pm2e:restriction chain="leg{i}" twists="{text}"/>\n')
    other = _mech_II_with(tmp_path, restriction, "other.urdf")
    cfg_t, cfg_o = pm2e_pin.assemble(mech_II, "II-a"), pm2e_pin.assemble(other, "II-a")

    def K(m, c, loading, structural):
        return stiffness(m, c, loading, structural=structural)

    a, b = K(mech_II, cfg_t, "none", True).K.values, K(other, cfg_o, "none", True).K.values
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(a).max())
    a, b = K(mech_II, cfg_t, "thesis", True).loading_part.values, K(other, cfg_o, "thesis", True).loading_part.values
    assert not np.allclose(a, b, rtol=1e-3, atol=1e-3 * np.abs(a).max())
    a, b = K(mech_II, cfg_t, "none", False).K.values, K(other, cfg_o, "none", False).K.values
    assert not np.allclose(a, b, rtol=1e-3, atol=1e-3 * np.abs(a).max())


def test_wrong_number_of_twists_of_restriction_is_an_error(tmp_path):
    with pytest.raises(pm2e_pin.ModelError, match="needs 3 twists of restriction, not 1"):
        _mech_II_with(tmp_path, ['<pm2e:restriction chain="leg1" twists="0 0 0 0 1 0"/>'])


def test_dependent_twists_of_restriction_are_a_singularity(tmp_path):
    bad = ['<pm2e:restriction chain="leg1" twists="0 0 1 0 0 0; 0 0 1 0 0 0; 1 0 0 0 0 0"/>']
    m = _mech_II_with(tmp_path, bad)
    with pytest.raises(pm2e_pin.SingularityError, match="twists of restriction are not independent"):
        stiffness(m, pm2e_pin.assemble(m, "II-a"))


def test_straight_leg_is_a_singularity_naming_chain_and_pose(tmp_path):
    """A leg with its three joint centres on a line: dependent twists of permission."""
    import math

    from pm2e_pin.model.poses import Pose, parse_pose_text

    src = model_path("mechanism_II.urdf").read_text()
    src = re.sub(r'lower="3\.71[0-9]*" upper="5\.71[0-9]*"', 'lower="-6.3" upper="6.3"', src)
    f = tmp_path / "wide.urdf"
    f.write_text(src)
    m = pm2e_pin.load_mechanism(f)
    bz = math.sqrt(0.285 ** 2 - 0.1575 ** 2)
    q1 = math.pi + math.atan2(bz, 0.1575)
    joints = {}
    for i in (1, 2, 3):
        joints.update({f"leg{i}_r1": q1, f"leg{i}_r2": 0.0, f"leg{i}_r3": 1.5 * math.pi - q1})
    cfg = pm2e_pin.assemble(m, Pose({"ee": parse_pose_text(f"z={0.071 + bz}", False)}, "straight", joints))
    with pytest.raises(pm2e_pin.SingularityError,
                       match=r"chain 'leg1': its twists of permission are linearly dependent at pose 'straight'"):
        stiffness(m, cfg)


def test_pm2e_mobility_mechanism_IV_grips_and_moves_along_z(mech_IV):
    """Sect. 6.2.3: a 2-DoF overconstrained PM2E: gripping (relative x of the jaws) and a
    shared motion along Z, at every named pose."""
    grip = np.zeros(12)
    grip[[3, 9]] = -1.0, 1.0
    lift = np.zeros(12)
    lift[[5, 11]] = 1.0
    for pose in mech_IV.poses:
        mob = mobility(mech_IV, pm2e_pin.assemble(mech_IV, pose))
        assert mob.dof == 2 and mob.redundant > 0
        for t in (grip, lift):  # translations: the same twist at the origin as at the jaws
            t = t / np.linalg.norm(t)
            assert np.allclose(mob.twists @ (mob.twists.T @ t), t, atol=1e-9)


def test_pm2e_mobility_mechanism_III_is_every_planar_motion_of_the_jaws(mech_III):
    """Sect. 6.2.2 calls it 4-DoF with the jaws kept parallel: the four translations; the two
    rotations are free too (no moment reaches the jaws), so the jaws' twists span all six."""
    for pose in mech_III.poses:
        mob = mobility(mech_III, pm2e_pin.assemble(mech_III, pose))
        assert (mob.dof, mob.constraints, mob.redundant) == (6, 6, 0)
