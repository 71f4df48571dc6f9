"""statics/deformed.py: the deformed kinematics of a batch of states. At the rigid assembly the
end-effector placements are the assembly's and the joints' twists Pinocchio's; over several poses, a
coordinate's twist t_k is the derivative of each closure it moves (central differences of the closure
twists along the coordinate: a weld's twist changes by t_k, a point's [0; p_a - p_b] by the velocity
t_k gives the point at p_a), joints and element deformations alike."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
import pm2e_pin.statics.equilibrium as eq
from pm2e_pin.kinematics.screws import from_pinocchio
from pm2e_pin.statics.deformed import deformed_kinematics, end_effector_placements, rigid_data
from pm2e_pin.statics.elastic import elastic_model, rigid_states


@pytest.fixture(scope="module", params=["mechanism_I.urdf", "mechanism_II.urdf", "three_rps.mjcf.xml"])
def model(request):
    mech = pm2e_pin.load_mechanism(MODELS / request.param)
    cfgs = [pm2e_pin.assemble(mech, p) for p in list(mech.poses)[:3]]
    return mech, elastic_model(mech), cfgs


def kinematics(em, state, data):
    return deformed_kinematics(em, state, rigid_data(em, state.q, data))


def test_the_rigid_state_is_the_assembly(model):
    mech, em, cfgs = model
    state = rigid_states(em, cfgs)
    ee = np.array([[c.ee[n].homogeneous for n in mech.end_effectors] for c in cfgs])
    assert np.abs(end_effector_placements(em, state) - ee).max() < 1e-14  # measured: 2.2e-16
    data = pin.Data(mech.model)
    kin = kinematics(em, state, data)
    assert not kin.deformations.any()
    for n, cfg in enumerate(cfgs):
        J = pin.computeJointJacobians(mech.model, data, cfg.q)
        cols = [j[3] for j in em.joints]  # the joints' velocity indices
        spatial = from_pinocchio(J[:, cols])
        joint_coords = [em.joint_coordinate[j.name] for j in mech.joints]
        assert np.abs(kin.twists[n][:, joint_coords] - spatial[:, :len(joint_coords)]).max() < 1e-12


def test_closure_twists_change_by_the_coordinates_twists(model):
    mech, em, cfgs = model
    pb = eq.problem(em, False, frozenset())
    data = pin.Data(mech.model)
    h, worst, checked = 1e-6, 0.0, 0
    for cfg in cfgs:
        state = rigid_states(em, [cfg])
        kin0 = kinematics(em, state, data)
        for c, k in enumerate(pb.unknown):
            du = np.zeros((1, pb.size))
            du[0, c] = h
            plus = kinematics(em, eq.apply_step(pb, state, du, data), data)
            minus = kinematics(em, eq.apply_step(pb, state, -du, data), data)
            fd = (plus.closures[0] - minus.closures[0]) / (2 * h)
            t = kin0.twists[0, :, k]
            for i, cl in enumerate(em.closures):
                if cl.kind == "coupling":
                    continue
                rows = list(cl.rows)
                if np.abs(fd[i, rows]).max() < 1e-9:  # the coordinate does not move this closure's a frame
                    continue
                if cl.kind == "weld":
                    expected = t
                else:
                    expected = np.concatenate([np.zeros(3), t[3:] + np.cross(t[:3], kin0.points[0, i, 0])])
                worst = max(worst, np.abs(fd[i, rows] - expected[rows]).max() / max(1.0, np.abs(t).max()))
                checked += 1
    assert checked >= len(cfgs) * len(mech.chains) * 2
    assert worst < 1e-8  # measured: below 1.8e-10 (h = 1e-6)
