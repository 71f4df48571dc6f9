"""The elastic model's deformed kinematics (statics/elastic.py: the tree and its closures, a batch
of poses at once) against the product of the element displacements computed here chain by chain
with Pinocchio's SE3 algebra, J_r by central differences of log(exp)."""
from __future__ import annotations

import gc
import re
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
from pm2e_pin.statics.options import AnalysisOptions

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
    """A model and a batch of one state with every element deformed at random (1e-3 rad or m)."""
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


# ----------------------------------------------------------------------------- legs against the general route,
# with structural compliance and on the freedoms (issue 20)

#: the bundled models with structural elements
WITH_ELEMENTS = ["mechanism_II.urdf", "mechanism_IV.urdf", "rrr_1dof.urdf", "three_rps.urdf"]
#: lower mobility and no elements: no finite K on either route (their constrained directions are rigid)
RIGID_LOWER_MOBILITY = ["three_rps.mjcf.xml", "three_rps_gepetto.pm2e.xml"]


def bundled_models() -> list[str]:
    return sorted(p.name for p in MODELS.iterdir() if p.suffix == ".urdf" or p.name.endswith((".pm2e.xml",
                                                                                                ".mjcf.xml")))


def test_every_bundled_model_is_compared_on_both_routes():
    """The three comparisons cover every model file in models/ (a new one must join one of them)."""
    assert sorted(FINITE_RIGID + WITH_ELEMENTS + RIGID_LOWER_MOBILITY) == bundled_models()


def rigid_elastic_part(mech, cfg) -> np.ndarray:
    """The elastic model's elastic part at the rigid assembly (nothing settles, the closure wrenches are
    zero), at the end-effector reference points: the general route's counterpart of Eq. 2.59 / 6.2."""
    from pm2e_pin.statics.equilibrium import evaluate, problem
    from pm2e_pin.statics.frames import frame_adjoint, frame_points
    from pm2e_pin.statics.elastic import rest_array, rest_values
    from pm2e_pin.statics.loads import NO_LOADS
    from pm2e_pin.statics.newton import Equilibrium, Solution
    em = elastic_model(mech, AnalysisOptions(structural=True, torsion=None))
    pb = problem(em)
    state, rest = rigid_states(em, [cfg]), rest_array(em, [rest_values(mech, cfg)])
    ev = evaluate(pb, state, rest, NO_LOADS, cfg.reference_local, pin.Data(mech.model))
    eq = Equilibrium(em, pb, Solution(state, ev, np.zeros(1, int), np.zeros(1)), rest, NO_LOADS, cfg.reference_local)
    Ad = frame_adjoint(mech, frame_points(mech, cfg, "ee"))
    return Ad.T @ eq.stiffness()[1][0] @ Ad


def legs_none(mech, cfg, structural=True):
    from pm2e_pin.statics.pm2e import graph_stiffness
    return graph_stiffness(mech, cfg, AnalysisOptions(loading="none", structural=structural))


@pytest.mark.parametrize("model", WITH_ELEMENTS)
def test_the_general_route_gives_the_legs_structural_numbers(model):
    """At every named pose, ``none`` with structural compliance on the legs (Eq. 2.59, Eq. 6.2 with the
    compliance ratios of Eqs. 5.38-5.46 for a PM2E) equals the elastic model's elastic part at the rigid
    assembly (measured: 1.5e-14 of max|K| at most), except for Mechanism IV. There leg 2 stands on the loop
    link n2 between the end-effectors, which M_t (Eqs. 5.41-5.50) moves with the chain's rigid joint rates
    plus the compliance ratios' share of the constrained motion, leg 2 neglected (Eq. 5.37); the elastic
    model lets n2 move as the loop's elements deform and settle under leg 2 (docs/pm2e.md). Measured over
    its 24 named poses: 1.84 % (e0) to 2.47 % (a2) of max|K|, asserted in [1.8 %, 2.5 %]; its rx and ry
    diagonals 1.40 to 1.83 times the elastic model's, the others within 2.5 %. The note printed with
    ``none`` says so for Mechanism IV only."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    compliant_loop = model == "mechanism_IV.urdf"
    ratios = []
    for pose in mech.poses:
        cfg = pm2e_pin.assemble(mech, pose)
        res = legs_none(mech, cfg)
        a, b = res.K.values, rigid_elastic_part(mech, cfg)
        rel = np.abs(a - b).max() / np.abs(b).max()
        assert any("M_t" in n for n in res.notes) == compliant_loop, (model, res.notes)
        if not compliant_loop:
            assert rel < 1e-13, (model, pose, rel)  # 1.5e-14 (3-RPS)
            continue
        assert 0.018 < rel < 0.025, (pose, rel)
        rot = [k for k, ax in enumerate(res.K.rows) if ax.endswith(("rx", "ry"))]
        ratios.append(np.diag(a)[rot] / np.diag(b)[rot])
        others = [k for k in range(len(a)) if k not in rot]
        assert np.abs(np.diag(a)[others] / np.diag(b)[others] - 1).max() < 0.026, pose  # 2.50 %
    if compliant_loop:
        assert 1.39 < np.min(ratios) < 1.41 and 1.82 < np.max(ratios) < 1.84  # 1.398, 1.833


@pytest.mark.parametrize("model", ["mechanism_II.urdf", "rrr_1dof.urdf", "mechanism_IV.urdf"])
def test_the_elastic_model_is_the_minimum_of_the_elastic_energy(model):
    """Which route is the exact linear elasticity: the elastic model's elastic part at the rigid assembly
    equals the minimum of the energy of the same joints and elements, assembled in tests/elastic_energy.py
    from Pinocchio's joint Jacobians alone, at every named pose (measured: 2.4e-10 of max|K| at most, Mechanism
    IV; the KKT system's condition number is about 4e9). So Mechanism IV's ``none`` is the one that is off."""
    from elastic_energy import energy_minimum
    from pm2e_pin.statics.frames import frame_adjoint, frame_points
    mech = pm2e_pin.load_mechanism(MODELS / model)
    for pose in mech.poses:
        cfg = pm2e_pin.assemble(mech, pose)
        e = energy_minimum(mech, cfg)
        Ad = frame_adjoint(mech, frame_points(mech, cfg, "ee"))
        b = rigid_elastic_part(mech, cfg)
        assert e.residual < 1e-8
        assert np.abs(Ad.T @ e.K @ Ad - b).max() < 1e-9 * np.abs(b).max(), (model, pose)


def with_leg2_scaled(tmp_path, s: float):
    """Mechanism IV with leg 2's E and G (its beams and its cross flexure) times ``s``."""
    text = (MODELS / "mechanism_IV.urdf").read_text()

    def scale(m):
        tag = m.group(0)
        if 'name="leg2_' not in tag:
            return tag
        return re.sub(r'\b(E|G)="([^"]+)"', lambda v: f'{v.group(1)}="{float(v.group(2)) * s!r}"', tag)
    path = tmp_path / f"mechanism_IV_leg2_{s:g}.urdf"
    path.write_text(re.sub(r"<pm2e:(beam|cross_flexure)[^>]*>", scale, text))
    return pm2e_pin.load_mechanism(path)


def test_mechanism_IV_m_t_is_exact_with_a_soft_leg_2_and_places_n2_by_the_rigid_kinematics(tmp_path):
    """Why Mechanism IV's routes differ (docs/pm2e.md). 1. The difference is leg 2's: with leg 2's E and G
    scaled by 1e-3 its Frobenius norm scales by 1e-3 (measured: 1.0060 to 1.0186 x 1e-3 at a0, b0, e0, f2, the
    same at 1e-6: first order, M_t's placement of n2; leg 2's feedback on the loop is second order and takes
    off 0.6 to 1.8 % at full stiffness). 2. With leg 2 negligible (1e-12),
    M_t's twist of n2 differs from the energy minimum's by T_before b - T_after a: the deformations C w of
    the loop's elements after and before n2 (w the wrench the chain carries), in the coordinates of the
    joints before and after n2 (a, b = T^-1 C w), which the real loop's joints take up and M_t leaves out
    (measured: 2.06 rad of n2's rz per rad of relative rx at a0; the formula to 1e-6 of that)."""
    from elastic_energy import energy_minimum
    from pm2e_pin.statics.pm2e_jacobian import pm2e_jacobian
    from pm2e_pin.statics.structural import element_compliances
    full, soft = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf"), with_leg2_scaled(tmp_path, 1e-3)
    for pose in ("a0", "b0", "e0", "f2"):
        d = [np.linalg.norm(legs_none(m, c).K.values - rigid_elastic_part(m, c))
             for m, c in ((m, pm2e_pin.assemble(m, pose)) for m in (full, soft))]
        assert 1.004e-3 < d[1] / d[0] < 1.02e-3, pose
    mech = with_leg2_scaled(tmp_path, 1e-12)
    cfg = pm2e_pin.assemble(mech, "a0")
    jac = pm2e_jacobian(mech, cfg)
    ks = jac.ee_chains[jac.position["n2"][0]]
    C = ks.connectivity
    T, Tinv, Wc = ks.twists, ks.inverse_jacobian, ks.wrenches_of_constraint
    before = sum(1 for step in ks.joint_chain if step < jac.position["n2"][1])
    data = pin.Data(mech.model)
    pin.framesForwardKinematics(mech.model, data, cfg.q)
    Cb, Ca = (sum(element_compliances(mech.model, data, [e for e in mech.elements if e.chain == step.chain.name],
                                      np.zeros(3))) for step in ks.chain.steps)
    rel = np.hstack((-np.eye(6), np.eye(6)))  # t_e2 - t_e1
    w = Wc.T @ np.linalg.solve(Wc @ (Ca + Cb) @ Wc.T, Wc @ rel)
    a, b = (Tinv @ Cb @ w)[:C], (Tinv @ Ca @ w)[:C]
    predicted = T[:, :before] @ b[:before] - T[:, before:C] @ a[before:]
    e = energy_minimum(mech, cfg)
    off = jac.B("n2") - e.rows(mech.model.getFrameId("n2", pin.BODY)) @ e.Z
    assert 2.0 < np.abs(off).max() < 2.1  # 2.062
    assert np.abs(off - predicted).max() < 1e-6 * np.abs(off).max()  # 4.5e-7


@pytest.mark.parametrize("model", RIGID_LOWER_MOBILITY + WITH_ELEMENTS)
def test_the_general_route_gives_the_legs_numbers_on_the_freedoms(model):
    """Lower-mobility mechanisms without structural compliance have no finite K on either route: with it on,
    both refuse ``none`` and ``exact`` by name (the 3-RPS from MJCF and Gepetto have no elements). What is
    comparable is the stiffness on the freedoms: K on the freedoms of the elastic model's compliance
    (statics/compliance.py, ``none``, closures rigid) equals F^T K F with K Eq. 3.18's leg-route K (zero
    stiffness in the constrained directions) and F the compliance's freedoms, at every named pose (measured:
    8.3e-14 of max|K| at most, Mechanism IV; rank 3 for the 3-RPS, 1 for Mechanism II and the RRR, 2 for
    Mechanism IV)."""
    from pm2e_pin.errors import StiffnessError
    from pm2e_pin.statics.compliance import compliance
    mech = pm2e_pin.load_mechanism(MODELS / model)
    for pose in mech.poses:
        cfg = pm2e_pin.assemble(mech, pose)
        if model in RIGID_LOWER_MOBILITY:
            for loading in ("none", "exact"):
                with pytest.raises(StiffnessError, match="no structural compliance"):
                    pm2e_pin.stiffness(mech, cfg, loading)
        c = compliance(mech, cfg, AnalysisOptions(loading="none", structural=False))
        assert c.settled == 0.0 and c.rank == {"three_rps": 3, "mechanism_II": 1, "rrr_1dof": 1,
                                               "mechanism_IV": 2}[model.split(".")[0].removesuffix("_gepetto")]
        F = c.freedoms.values
        a, b = F.T @ legs_none(mech, cfg, structural=False).K.values @ F, c.K_freedoms.values
        assert np.abs(a - b).max() < 5e-13 * np.abs(b).max(), (model, pose)
