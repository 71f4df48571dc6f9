"""The elastic model's deformed kinematics (statics/elastic.py: the tree and its closures, a stack
of poses at once) against the product of the element displacements computed here chain by chain
with Pinocchio's SE3 algebra, J_r by central differences of log(exp)."""
from __future__ import annotations

import gc
import weakref

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.kinematics.jacobians import spatial_twists
from pm2e_pin.kinematics.screws import adjoint, exp_twist, from_pinocchio
from pm2e_pin.model.elements import chain_items
from pm2e_pin.statics.deformed import deformed_kinematics, rigid_data
from pm2e_pin.statics.elastic import ElasticState, elastic_model, rigid_states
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
    """A model and a stack of one state with every element deformed at random (1e-3 rad or m)."""
    mech = pm2e_pin.load_mechanism(model)
    cfg = pm2e_pin.assemble(mech, pose)
    em = elastic_model(mech)
    rng = np.random.default_rng(seed)
    st = rigid_states(em, [cfg])
    return mech, em, cfg, ElasticState(st.q, rng.normal(size=st.eta.shape) * 1e-3, st.lam, st.targets)


def columns(em, c: int) -> list[int]:
    """The coordinates of chain c in the model, in the chain's order from its start body: joints and
    elements (:func:`~pm2e_pin.model.elements.chain_items`)."""
    mech = em.mech
    chain = mech.chains[c]
    first = {e.element.name: (e.first, e.size) for e in em.elements}
    out = []
    for kind, it in chain_items(mech.model, chain, mech.elements_of(chain)):
        if kind == "joint":
            out.append(em.joint_coordinate[chain.joints[it].name])
        else:
            k, size = first[it.name]
            out += range(k, k + size)
    return out


def eta_of(em, state, name):
    start = 0
    for e in em.elements:
        if e.element.name == name:
            return e, state.eta[0, start:start + e.size]
        start += e.size
    raise KeyError(name)


def product_formula(mech, em, state, data):
    """Per chain: its twists and its deformed tip by D_e = F_e exp(delta_e) F_e^-1 composed along the
    chain (F_e at the rigid placement), the joints' twists Ad(D) of their rigid ones."""
    out = {}
    for c, chain in enumerate(mech.chains):
        goal = data.oMf[chain.end_frame] if chain.end_frame is not None else None  # (an end body has a frame)
        D, twists = pin.SE3.Identity(), []
        for kind, it in chain_items(mech.model, chain, mech.elements_of(chain)):
            if kind == "joint":
                j = chain.joints[it]
                twists.append(adjoint(D) @ from_pinocchio(pin.getJointJacobian(mech.model, data, j.joint_id,
                                                                               pin.WORLD)[:, j.idx_v]))
            else:
                e, eta = eta_of(em, state, it.name)
                F = element_placement(mech.model, data, it)
                if e.on_end_body:
                    F = data.oMf[chain.tip_frame] * (goal.inverse() * F)
                delta = e.U @ eta
                F_down = D * F * exp_twist(delta)
                twists += list((adjoint(F_down) @ right_jacobian_fd(delta) @ e.U).T)
                D = F_down * F.inverse()
        out[chain.name] = (np.array(twists).T, D * data.oMf[chain.tip_frame])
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
        mech, em, cfg, state = deformed_at_random(model, pose, seed)
        data = pin.Data(mech.model)
        kin = deformed_kinematics(em, state, rigid_data(em, state.q, data))
        pin.computeJointJacobians(mech.model, data, cfg.q)
        pin.updateFramePlacements(mech.model, data)
        reference = product_formula(mech, em, state, data)
        targets = list(em.targets)
        for i, cl in enumerate(em.closures):
            chain = mech.chains[cl.chain]
            twists, tip = reference[chain.name]
            # measured: 1.3e-9, the central differences of J_r in the reference
            assert np.abs(kin.twists[0][:, columns(em, cl.chain)] - twists).max() < 1e-8, (model.name, chain.name)
            goal = pin.SE3(state.targets[0, targets.index(cl.target)]) if cl.b is None else data.oMf[cl.b]
            if cl.kind == "weld":
                closure = adjoint(goal) @ from_pinocchio(pin.log6(goal.inverse() * tip).vector)
            else:  # a point: the a frame's origin less the b frame's
                closure = np.concatenate((np.zeros(3), tip.translation - goal.translation))
            assert np.abs(kin.closures[0, i] - closure).max() < 1e-15, (model.name, chain.name)  # measured: 1.3e-16


@pytest.mark.parametrize("name,pose", CASES)
def test_deformed_kinematics_is_the_product_of_the_element_displacements(name, pose):
    check_against_product_formula(MODELS / name, pose)


def test_an_element_on_its_chains_end_body_deforms_the_chain(mechanism_IV_end_body_element):
    em = elastic_model(pm2e_pin.load_mechanism(mechanism_IV_end_body_element))
    assert [e.element.name for e in em.elements if e.on_end_body] == ["loop12_end_beam"]
    check_against_product_formula(mechanism_IV_end_body_element, "IV-e")


@pytest.mark.parametrize("name,pose", CASES)
def test_undeformed_kinematics_are_the_mechanisms(name, pose):
    """With no element deformed (where a solve starts, and where deformed_kinematics skips its
    identity products), every joint's and pair's twist is the rigid chain's
    (:func:`~pm2e_pin.kinematics.jacobians.spatial_twists`, the rigid-leg analyses' twists), and
    every twist and closure is the product formula's at zero deformation."""
    mech = pm2e_pin.load_mechanism(MODELS / name)
    cfg = pm2e_pin.assemble(mech, pose)
    em = elastic_model(mech)
    data = pin.Data(mech.model)
    state = rigid_states(em, [cfg])
    kin = deformed_kinematics(em, state, rigid_data(em, state.q, data))
    pin.computeJointJacobians(mech.model, data, cfg.q)
    pin.updateFramePlacements(mech.model, data)
    reference = product_formula(mech, em, state, data)
    for cl in em.closures:
        chain = mech.chains[cl.chain]
        joints = [em.joint_coordinate[j.name] for j in chain.joints]
        rigid = spatial_twists(mech, cfg, chain)[:, :len(joints)]  # (then the twists of a closure's pair)
        assert np.abs(kin.twists[0][:, joints] - rigid).max() < 1e-15, (name, chain.name)
        twists, _ = reference[chain.name]
        assert np.abs(kin.twists[0][:, columns(em, cl.chain)] - twists).max() < 1e-14, (name, chain.name)  # 4.4e-16
    assert np.abs(kin.closures).max() < 1e-14  # the assembly closes (measured: 6.8e-16)


def test_the_caches_do_not_keep_a_mechanism_alive():
    """The elastic models cached for ``exact`` refer to their mechanism weakly: a design sweep that
    loads a mechanism per value does not keep them all."""
    from pm2e_pin.statics.cartesian import stiffness
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    stiffness(mech, pm2e_pin.assemble(mech, "IV-a"), "exact")
    alive = weakref.ref(mech)
    del mech
    gc.collect()
    assert alive() is None


def as_a_tree(mech):
    """The same mechanism without its leg decomposition: the general route (closures between frames)."""
    import dataclasses
    return dataclasses.replace(mech, chains=(), legs_problem="analysed as a tree for the test", elements=(),
                               restrictions={})


#: the bundled models whose K is finite without structural compliance (the lower-mobility ones hold their
#: constrained directions rigidly there: K is infinite, on both routes)
FINITE_RIGID = ["arm_2r.urdf", "delta.urdf", "five_bar.urdf", "griffis_duffy_3rpr.urdf", "griffis_duffy_6ups.urdf",
                "mechanism_I.urdf", "mechanism_III.urdf", "pm2e_five_legs.urdf", "ur10.pm2e.xml"]


@pytest.mark.parametrize("model", FINITE_RIGID)
def test_the_general_route_gives_the_legs_numbers(model):
    """At every named pose, ``none`` (the thesis's J_e route on legs, the elastic model's on a tree) and
    ``exact`` of the mechanism read as legs equal those of the same mechanism as a tree with closures
    (measured: 1.2e-15 of max |K| at most)."""
    from pm2e_pin.errors import SingularityError
    from pm2e_pin.statics.cartesian import stiffness
    mech = pm2e_pin.load_mechanism(MODELS / model)
    tree = as_a_tree(mech)
    assert mech.has_legs and not tree.has_legs
    for pose in mech.poses:
        cfg, cfg_tree = pm2e_pin.assemble(mech, pose), pm2e_pin.assemble(tree, pose)
        for loading in ("none", "exact"):
            try:
                a = stiffness(mech, cfg, loading, structural=False).K.values
            except SingularityError:  # the UR10's wrist-singular pose: refused on both routes
                with pytest.raises(SingularityError):
                    stiffness(tree, cfg_tree, loading, structural=False)
                continue
            b = stiffness(tree, cfg_tree, loading, structural=False).K.values
            assert np.abs(a - b).max() < 1e-12 * np.abs(a).max(), (model, pose, loading)
