"""The elastic model's deformed kinematics (statics/elastic.py, all chains at once on stacked
arrays) against the product of the element displacements computed here chain by chain with
Pinocchio's SE3 algebra, J_r by central differences of log(exp)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.kinematics.screws import adjoint, exp_twist, from_pinocchio
from pm2e_pin.statics.elastic import deformed_kinematics, elastic_layout, rigid_kinematics, rigid_state
from pm2e_pin.statics.structural import element_placement

WITH_ELEMENTS = [("mechanism_II.urdf", "II-c"), ("mechanism_IV.urdf", "IV-e"), ("three_rps.urdf", "tilted"),
                 ("pm2e_five_legs.urdf", "twist"), ("griffis_duffy_3rpr.urdf", "GD")]


def deformed_at_random(name, pose, seed):
    """A layout and a state with every element deformed at random (1e-3 rad or m)."""
    mech = pm2e_pin.load_mechanism(MODELS / name)
    cfg = pm2e_pin.assemble(mech, pose)
    layout = elastic_layout(mech)
    state = rigid_state(layout, cfg)
    rng = np.random.default_rng(seed)
    for c in layout.chains:
        for _, ec in c.elements:
            state.eta[ec.element.name] = rng.normal(size=ec.size) * 1e-3
    return mech, layout, state


def product_formula(mech, layout, state, data):
    """Per chain: its twists and its deformed tip by D_e = F_e exp(delta_e) F_e^-1 composed along the
    chain (F_e at the rigid placement), the joints' twists Ad(D) of their rigid ones, a closure's
    pair rotating about the world axes through the tip."""
    out = {}
    for cl in layout.chains:
        chain = cl.chain
        goal = data.oMf[chain.end_frame] if chain.end_frame is not None else None
        D, twists = pin.SE3.Identity(), np.zeros((6, cl.n))
        for i, (kind, it) in enumerate(cl.items):
            o = cl.offsets[i]
            if kind == "joint":
                j = chain.joints[it]
                twists[:, o] = adjoint(D) @ from_pinocchio(pin.getJointJacobian(mech.model, data, j.joint_id,
                                                                                 pin.WORLD)[:, j.idx_v])
            elif kind == "element":
                F = element_placement(mech.model, data, it.element)
                if it.on_end_body:
                    F = data.oMf[chain.tip_frame] * (goal.inverse() * F)
                delta = it.U @ state.eta[it.element.name]
                F_down = D * F * exp_twist(delta)
                twists[:, o:o + it.size] = adjoint(F_down) @ right_jacobian_fd(delta) @ it.U
                D = F_down * F.inverse()
        tip = D * data.oMf[chain.tip_frame]
        for i, (kind, it) in enumerate(cl.items):
            if kind == "pair":  # a rotation about a world axis through the deformed tip point
                axis = np.eye(3)[it]
                twists[:, cl.offsets[i]] = np.concatenate((axis, np.cross(tip.translation, axis)))
        out[chain.name] = (twists, tip)
    return out


def right_jacobian_fd(delta, h=1e-7):
    """J_r by central differences of log(exp(delta)^-1 exp(delta + h e_c)) (an independent route)."""
    J = np.zeros((6, 6))
    for c in range(6):
        e = np.zeros(6)
        e[c] = h
        plus = pin.log6(exp_twist(delta).inverse() * exp_twist(delta + e)).vector
        minus = pin.log6(exp_twist(delta).inverse() * exp_twist(delta - e)).vector
        J[:, c] = from_pinocchio((plus - minus) / (2 * h))
    return J


@pytest.mark.parametrize("name,pose", WITH_ELEMENTS)
def test_deformed_kinematics_is_the_product_of_the_element_displacements(name, pose):
    for seed in range(3):
        mech, layout, state = deformed_at_random(name, pose, seed)
        data = pin.Data(mech.model)
        rigid_kinematics(mech.model, data, state.cfg.q)
        kin = deformed_kinematics(state, data)
        reference = product_formula(mech, layout, state, data)
        for c, cl in enumerate(layout.chains):
            twists, tip = reference[cl.chain.name]
            # measured: 1.3e-9, the central differences of J_r in the reference
            assert np.abs(kin.chain_twists(cl.chain.name) - twists).max() < 1e-8, (name, cl.chain.name)
            # the closure is log(goal^-1 tip): compare the tips through it where the chain closes on a frame
            if cl.chain.end_frame is not None and not cl.chain.pair_dofs:
                goal = data.oMf[cl.chain.end_frame]
                closure = adjoint(goal) @ from_pinocchio(pin.log6(goal.inverse() * tip).vector)
                assert np.abs(kin.closures[c] - closure).max() < 1e-15, (name, cl.chain.name)  # measured: 9e-17


def test_undeformed_kinematics_are_the_mechanisms():
    """With no element deformed, every joint's twist is the mechanism's rigid one."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    cfg = pm2e_pin.assemble(mech, "IV-a")
    layout = elastic_layout(mech)
    data = pin.Data(mech.model)
    rigid_kinematics(mech.model, data, cfg.q)
    kin = deformed_kinematics(rigid_state(layout, cfg), data)
    for cl in layout.chains:
        for k, j in zip(cl.joint_coordinate, cl.chain.joints):
            rigid = from_pinocchio(pin.getJointJacobian(mech.model, data, j.joint_id, pin.WORLD)[:, j.idx_v])
            assert np.abs(kin.chain_twists(cl.chain.name)[:, k] - rigid).max() < 1e-15
