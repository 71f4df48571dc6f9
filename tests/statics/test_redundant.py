"""A redundant serial arm nobody here wrote: the 7-joint Panda of example-robot-data, by the compliance route."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pm2e_pin
from pm2e_pin.errors import StiffnessError
from pm2e_pin.kinematics.assembly import with_kinematics
from pm2e_pin.model.extension import JointRole
from pm2e_pin.model.file_format import example_robot_data_dir
from pm2e_pin.statics.cartesian import net_wrench, stiffness
from pm2e_pin.statics.finite_difference import stiffness_fd
from pm2e_pin.statics.options import AnalysisOptions

PANDA = f"{example_robot_data_dir()}/panda_description/urdf/panda.urdf"
JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
K_JOINTS = [3000.0, 3000.0, 2500.0, 2500.0, 1200.0, 1000.0, 800.0]
POSE = {"panda_joint2": -0.4, "panda_joint4": -2.1, "panda_joint5": 0.3, "panda_joint6": 1.8, "panda_joint7": 0.6}


def panda(rest=None):
    roles = {n: JointRole(n, "actuated", k, None if rest is None else rest[n], None, "test")
             for n, k in zip(JOINTS, K_JOINTS)}
    return pm2e_pin.load_mechanism(PANDA, joint_stiffness=roles, end_effector_link="panda_hand")


def pinocchio_jacobian(mech, q):
    """J at the hand's origin, world axes, thesis order, computed with Pinocchio directly."""
    model = mech.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, model.getFrameId("panda_hand"), pin.LOCAL_WORLD_ALIGNED)
    cols = [model.idx_vs[model.getJointId(n)] for n in JOINTS]
    return np.vstack((J[3:], J[:3]))[:, cols]


def test_panda_K_from_the_compliance_route_equals_J_Kq_inv_J_T_inverse():
    mech = panda()
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({}, joints=POSE))
    assert mech.chains[0].connectivity == 7
    J = pinocchio_jacobian(mech, cfg.q)
    K_direct = np.linalg.inv(J @ np.diag(1 / np.array(K_JOINTS)) @ J.T)
    for loading in ("none", "thesis", "exact"):  # unloaded: the springs hold their current position
        K = stiffness(mech, cfg, loading).K.values
        assert np.abs(K - K_direct).max() <= 1e-12 * np.abs(K_direct).max(), loading


def equilibrium_rest(mech, cfg, W):
    """Rest values that make the joints' torques balance the end-effector wrench W: tau = J^T W."""
    J = pinocchio_jacobian(mech, cfg.q)
    tau = J.T @ W
    return {n: float(cfg.q[mech.model.idx_qs[mech.model.getJointId(n)]] + t / k)
            for n, t, k in zip(JOINTS, tau, K_JOINTS)}


def energy_fd(mech, q0, rest, step=1e-6):
    """K by central differences of the wrench the arm holds when its end-effector is displaced and its
    self-motion settles at least spring energy (Newton on the KKT system of min 1/2 sum k (q - q0)^2
    subject to the hand's pose): an independent check of the loaded compliance route."""
    model, data = mech.model, mech.model.createData()
    fid = model.getFrameId("panda_hand")
    cols = [model.idx_vs[model.getJointId(n)] for n in JOINTS]
    qi = [model.idx_qs[model.getJointId(n)] for n in JOINTS]
    k = np.array(K_JOINTS)
    r = np.array([rest[n] for n in JOINTS])
    pin.framesForwardKinematics(model, data, q0)
    M0 = data.oMf[fid].copy()

    def hold(target):
        q, lam = q0.copy(), np.zeros(6)
        for _ in range(30):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            M = data.oMf[fid]
            e = np.concatenate((M.translation - target.translation, pin.log3(M.rotation @ target.rotation.T)))
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, cols]
            J[3:] = pin.Jlog3(M.rotation @ target.rotation.T) @ J[3:]
            grad = k * (q[qi] - r) + J.T @ lam
            A = np.block([[np.diag(k), J.T], [J, np.zeros((6, 6))]])
            d = np.linalg.solve(A, -np.concatenate((grad, e)))
            q[qi] += d[:7]
            lam += d[7:]
            if np.abs(d).max() < 1e-14:
                break
        W = np.linalg.lstsq(np.vstack((pinocchio_jacobian(mech, q)[3:], pinocchio_jacobian(mech, q)[:3])).T,
                            -k * (q[qi] - r), rcond=None)[0]  # [f; m] at the hand
        return np.concatenate((W[3:], W[:3]))  # [m; f]
    K = np.zeros((6, 6))
    for a in range(6):
        W = []
        for sgn in (1, -1):
            t = np.zeros(6)
            t[a] = sgn * step
            R = pin.exp3(t[:3])
            W.append(hold(pin.SE3(R @ M0.rotation, M0.translation + t[3:])))
        K[:, a] = -(W[0] - W[1]) / (2 * step)
    return K


def test_loaded_panda_exact_K_equals_energy_minimising_finite_differences():
    q_pose = pm2e_pin.assemble(panda(), pm2e_pin.Pose({}, joints=POSE))
    W = np.array([5.0, -3.0, 20.0, 1.0, -0.5, 0.8])  # thesis order [m; f]
    rest = equilibrium_rest(panda(), q_pose, W)
    mech = panda(rest)
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({}, joints=POSE))
    res = stiffness(mech, cfg, "exact")
    assert np.allclose(res.wrench.values, W, rtol=1e-9, atol=1e-9)
    assert np.allclose(net_wrench(mech, cfg).values, W, rtol=1e-9, atol=1e-9)
    K_fd = energy_fd(mech, cfg.q, rest)
    assert np.abs(res.K.values - K_fd).max() / np.abs(K_fd).max() < 1e-6
    unloaded = stiffness(mech, cfg, "none").K.values
    assert np.abs(res.K.values - unloaded).max() / np.abs(unloaded).max() > 1e-4  # the load matters here


@pytest.mark.parametrize("loading", ["thesis", "none"])
def test_a_redundant_arm_out_of_equilibrium_is_refused_with_the_reason(loading):
    mech = panda({n: 0.0 for n in JOINTS})
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({}, joints=POSE))
    with pytest.raises(StiffnessError, match="not in equilibrium.*self-motion"):
        stiffness(mech, cfg, loading)


def test_exact_lets_a_redundant_arm_s_self_motion_settle_with_the_end_effector_held():
    """The elastic model holds the end-effector and lets every joint settle: the self-motion moves
    until the springs' torques have no component along it, and K is taken there."""
    mech = panda({n: 0.0 for n in JOINTS})
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({}, joints=POSE))
    res = stiffness(mech, cfg, "exact")
    moved = np.array([res.configuration.joint_value(mech, n) - cfg.joint_value(mech, n) for n in JOINTS])
    assert np.abs(moved).max() > 1e-3  # the self-motion moved
    from pm2e_pin.statics.redundant import arm_jacobian, balancing_wrench
    at = with_kinematics(mech, res.configuration)  # a result keeps no Pinocchio Data
    balancing_wrench(mech, at, arm_jacobian(mech, at)[1])  # balanced there
    K_fd = stiffness_fd(mech, cfg).values
    assert np.abs(res.K.values - K_fd).max() / np.abs(K_fd).max() < 1e-6


def test_finite_differences_of_a_redundant_arm_equal_exact():
    mech = panda()
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({}, joints=POSE))
    K_fd = stiffness_fd(mech, cfg).values
    K = stiffness(mech, cfg, "exact").K.values
    assert np.abs(K - K_fd).max() / np.abs(K_fd).max() < 1e-6


@pytest.mark.parametrize("loading", ["none", "thesis", "exact"])
def test_the_compliance_route_of_a_non_redundant_arm_is_eq_2_43(ur10, loading):
    """C = J (K_q + G)^-1 J^T for the loaded 6-joint UR10 gives Eq. 2.43's J^-T (K_q + G) J^-1."""
    from pm2e_pin.statics.pm2e import graph_stiffness
    from pm2e_pin.statics.redundant import redundant_stiffness
    cfg = pm2e_pin.assemble(ur10, "loaded")
    options = AnalysisOptions(loading=loading)
    a, b = redundant_stiffness(ur10, cfg, options).K.values, graph_stiffness(ur10, cfg, options).K.values
    assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


@pytest.mark.parametrize("loading", ["thesis", "none"])
def test_the_compliance_route_refuses_another_frame_by_name(loading):
    """The compliance route's K is at the hand's reference point: the world frame is refused by name (it
    was labelled ee and given silently), and exact gives it."""
    mech = panda()
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({}, joints=POSE))
    with pytest.raises(StiffnessError, match="redundant arm gives K at the end-effector's reference point"):
        stiffness(mech, cfg, loading=loading, frame="world")
    assert stiffness(mech, cfg, loading="exact", frame="world").frame == "world"
