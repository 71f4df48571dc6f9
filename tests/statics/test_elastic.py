"""The elastic model's deformed kinematics (statics/elastic.py, all chains at once on stacked
arrays) against the product of the element displacements computed here chain by chain with
Pinocchio's SE3 algebra, J_r by central differences of log(exp)."""
from __future__ import annotations

import gc
import weakref
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.kinematics.jacobians import spatial_twists
from pm2e_pin.kinematics.screws import adjoint, exp_twist, from_pinocchio
from pm2e_pin.statics.elastic import deformed_kinematics, elastic_layout, rigid_kinematics, rigid_state
from pm2e_pin.statics.structural import element_placement

# elements on chain links and start bodies (II, IV, the 1-DoF RRR), with ball closures (3-RPS); a
# serial arm closing on its target (UR10); point closures without elements (Delta)
CASES = [("mechanism_II.urdf", "II-c"), ("mechanism_IV.urdf", "IV-e"), ("rrr_1dof.urdf", "high"),
         ("three_rps.urdf", "tilted"), ("ur10.pm2e.xml", "loaded"), ("delta.urdf", "offset")]
END_BODY_BEAM = ('<pm2e:beam name="loop12_end_beam" link="n2" chain="loop12" length="0.05" b="0.003" h="0.016" '
                 'E="1.95e9" G="740e6"><pm2e:origin xyz="-0.02 0.01 0.005" rpy="0 0 0.3"/></pm2e:beam>')


@pytest.fixture
def mechanism_IV_end_body_element(tmp_path):
    """Mechanism IV with a beam on body n2 assigned to internal chain loop12, which ends there: an
    element on its chain's end body (no bundled model has one)."""
    path = tmp_path / "mechanism_IV.urdf"
    path.write_text((MODELS / "mechanism_IV.urdf").read_text().replace("</robot>", END_BODY_BEAM + "\n</robot>"))
    return path


def deformed_at_random(model, pose, seed):
    """A layout and a state with every element deformed at random (1e-3 rad or m)."""
    mech = pm2e_pin.load_mechanism(model)
    cfg = pm2e_pin.assemble(mech, pose)
    layout = elastic_layout(mech)
    rng = np.random.default_rng(seed)
    eta = {ec.element.name: rng.normal(size=ec.size) * 1e-3 for c in layout.chains for _, ec in c.elements}
    return mech, layout, replace(rigid_state(layout, cfg), eta=eta)


def product_formula(mech, layout, state, data):
    """Per chain: its twists and its deformed tip by D_e = F_e exp(delta_e) F_e^-1 composed along the
    chain (F_e at the rigid placement), the joints' twists Ad(D) of their rigid ones, a closure's
    pair rotating about the world axes through the tip."""
    out = {}
    for cl in layout.chains:
        chain = cl.chain
        goal = data.oMf[chain.end_frame] if chain.end_frame is not None else None  # (an end body has a frame)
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


def check_against_product_formula(model, pose):
    for seed in range(3):
        mech, layout, state = deformed_at_random(model, pose, seed)
        data = pin.Data(mech.model)
        rigid_kinematics(mech.model, data, state.cfg.q)
        kin = deformed_kinematics(state, data)
        reference = product_formula(mech, layout, state, data)
        for c, cl in enumerate(layout.chains):
            twists, tip = reference[cl.chain.name]
            # measured: 1.3e-9, the central differences of J_r in the reference
            assert np.abs(kin.chain_twists(cl.chain.name) - twists).max() < 1e-8, (model.name, cl.chain.name)
            goal = (data.oMf[cl.chain.end_frame] if cl.chain.end_frame is not None else
                    next(state.cfg.ee[n] for n, e in mech.end_effectors.items() if e.link == cl.chain.end))
            if cl.chain.name in state.pairs:
                tip = pin.SE3(state.pairs[cl.chain.name] @ tip.rotation, tip.translation)
            closure = adjoint(goal) @ from_pinocchio(pin.log6(goal.inverse() * tip).vector)
            assert np.abs(kin.closures[c] - closure).max() < 1e-15, (model.name, cl.chain.name)  # measured: 1.3e-16


@pytest.mark.parametrize("name,pose", CASES)
def test_deformed_kinematics_is_the_product_of_the_element_displacements(name, pose):
    check_against_product_formula(MODELS / name, pose)


def test_an_element_on_its_chains_end_body_deforms_the_chain(mechanism_IV_end_body_element):
    layout = elastic_layout(pm2e_pin.load_mechanism(mechanism_IV_end_body_element))
    assert [ec.element.name for c in layout.chains for _, ec in c.elements if ec.on_end_body] == ["loop12_end_beam"]
    check_against_product_formula(mechanism_IV_end_body_element, "IV-e")


@pytest.mark.parametrize("name,pose", CASES)
def test_undeformed_kinematics_are_the_mechanisms(name, pose):
    """With no element deformed (where a solve starts, and where deformed_kinematics skips its
    identity products), every joint's and pair's twist is the rigid chain's
    (:func:`~pm2e_pin.kinematics.jacobians.spatial_twists`, the rigid-leg analyses' twists), and
    every twist and closure is the product formula's at zero deformation."""
    mech = pm2e_pin.load_mechanism(MODELS / name)
    cfg = pm2e_pin.assemble(mech, pose)
    layout = elastic_layout(mech)
    data = pin.Data(mech.model)
    rigid_kinematics(mech.model, data, cfg.q)
    state = rigid_state(layout, cfg)
    kin = deformed_kinematics(state, data)
    reference = product_formula(mech, layout, state, data)
    for c, cl in enumerate(layout.chains):
        pairs = [cl.offsets[i] for i, (kind, _) in enumerate(cl.items) if kind == "pair"]
        columns = list(cl.joint_coordinate) + pairs
        rigid = spatial_twists(mech, cfg, cl.chain)
        assert np.abs(kin.chain_twists(cl.chain.name)[:, columns] - rigid).max() < 1e-15, (name, cl.chain.name)
        twists, _ = reference[cl.chain.name]
        assert np.abs(kin.chain_twists(cl.chain.name) - twists).max() < 1e-14, (name, cl.chain.name)  # 4.4e-16
    assert np.abs(kin.closures).max() < 1e-14  # the assembly closes (measured: 6.8e-16)


def test_the_caches_do_not_keep_a_mechanism_alive():
    """The layouts and systems cached for ``exact`` refer to their mechanism weakly: a design sweep
    that loads a mechanism per value does not keep them all."""
    from pm2e_pin.statics.cartesian import stiffness
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    stiffness(mech, pm2e_pin.assemble(mech, "IV-a"), "exact")
    alive = weakref.ref(mech)
    del mech
    gc.collect()
    assert alive() is None
