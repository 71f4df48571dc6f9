"""A serial arm nobody here wrote: the UR10 of example-robot-data as a one-chain mechanism."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.cli.common import parse_joint_stiffness
from pm2e_pin.model.file_format import example_robot_data_dir
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.finite_difference import stiffness_fd

UR10_URDF = f"{example_robot_data_dir()}/ur_description/urdf/ur10_robot.urdf"


def test_ur10_loads_as_one_chain_from_the_sidecar(ur10):
    (chain,) = ur10.chains
    assert chain.connectivity == 6 and chain.start == "world" and chain.end == "tool0"
    assert [j.role.role for j in chain.joints] == ["actuated"] * 6


@pytest.mark.parametrize("pose", ["ready", "loaded"])
def test_ur10_exact_K_equals_finite_differences_of_J_inv_T_tau(ur10, pose):
    cfg = pm2e_pin.assemble(ur10, pose)
    K = stiffness(ur10, cfg, "exact").K.values
    K_fd = stiffness_fd(ur10, cfg).values
    assert np.abs(K - K_fd).max() / np.abs(K).max() < 1e-6


def test_ur10_unloaded_K_is_the_classic_J_inv_T_Kq_J_inv(ur10):
    """At its rest pose the arm's K is J^-T diag(k) J^-1 with J Pinocchio's frame Jacobian."""
    import pinocchio as pin

    from pm2e_pin.kinematics.screws import from_pinocchio

    cfg = pm2e_pin.assemble(ur10, "ready")
    K = stiffness(ur10, cfg, "exact").K.values
    fid = ur10.chains[0].tip_frame
    J = from_pinocchio(pin.getFrameJacobian(ur10.model, cfg.data, fid, pin.LOCAL_WORLD_ALIGNED))
    Jinv = np.linalg.inv(J[:, ur10.chains[0].idx_v])
    k = np.diag([j.role.stiffness for j in ur10.chains[0].joints])
    assert np.allclose(K, Jinv.T @ k @ Jinv, rtol=1e-10, atol=1e-6)


def test_plain_ur10_with_stiffness_on_the_command_line():
    roles = parse_joint_stiffness("*=5e4@0")
    mech = pm2e_pin.load_mechanism(UR10_URDF, joint_stiffness=roles, end_effector_link="tool0")
    pose = pm2e_pin.Pose({}, joints={"shoulder_lift_joint": -1.0, "elbow_joint": 1.2, "wrist_1_joint": -1.5,
                                     "wrist_2_joint": -1.4})
    cfg = pm2e_pin.assemble(mech, pose)
    K = stiffness(mech, cfg, "exact").K.values
    assert np.abs(K - stiffness_fd(mech, cfg).values).max() / np.abs(K).max() < 1e-6
