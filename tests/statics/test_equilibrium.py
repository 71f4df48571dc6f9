"""The equilibrium equations of the elastic model (statics/equilibrium.py) and their solve
(statics/newton.py): the Jacobian against central differences of the equations, a batch of poses
against the poses one by one, and the error of a singular system.

What ``exact`` is and what is proven about its K (finite differences, the symmetry law, ...) is in
test_tangent.py; here, that the equations and their derivatives those tests rely on are right.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS
from support import with_inertials

import pm2e_pin
import pm2e_pin.statics.equilibrium as eq
from pm2e_pin.errors import StiffnessError
from pm2e_pin.statics import newton
from pm2e_pin.statics.elastic import ElasticState, elastic_model, rest_array, rest_values, rigid_states
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.tangent import actuated_joints
from pm2e_pin.statics.options import AnalysisOptions

BUNDLED = sorted(p.name for p in MODELS.glob("*.urdf"))


def loads_for(mech) -> Loads:
    """Gravity on every link and a wrench on every end-effector."""
    g = np.array([0.0, -9.81, 0.0]) if mech.planar else np.array([0.0, 0.0, -9.81])
    return Loads({ee: np.array([0.01, -0.02, 0.03, 0.5, -0.3, 0.2]) for ee in mech.end_effectors}, g)


def equations(pb, state, rest, loads, cfg, free):
    ev = eq.evaluate(pb, state, rest, loads, cfg.reference_local, pin.Data(pb.em.mech.model))
    return ev, ev.R_full[0]


@pytest.mark.parametrize("model", BUNDLED)
def test_the_jacobian_is_the_derivative_of_the_equations(model, tmp_path):
    """Every column of the Jacobian (unknown coordinates and closure wrenches) against central
    differences of every balance, at a deformed state with closure wrenches, gravity and loads on, the
    end-effectors held and free; the closures' rows at the closed assembly, where the closures'
    first order is exact (their wrenches' work is exact at any state)."""
    mech = pm2e_pin.load_mechanism(with_inertials(MODELS / model, tmp_path))
    cfg = pm2e_pin.assemble(mech, next(iter(mech.poses)))
    em = elastic_model(mech)
    rng = np.random.default_rng(3)
    rest = rest_array(em, [rest_values(mech, cfg)])
    checked = 0
    for free, held in ((False, frozenset()), (True, actuated_joints(mech))):
        try:
            eq.check_rigid_chains(em, free)
        except eq.RigidChainError:  # rigid lower-mobility legs between held bodies: no elastic solution there
            assert not free and not mech.elements
            continue
        checked += 1
        pb = eq.problem(em, free, held)
        st = rigid_states(em, [cfg])
        deformed = ElasticState(st.q, 1e-4 * rng.standard_normal(st.eta.shape), rng.standard_normal(st.lam.shape),
                                st.targets)
        for state, rows in ((deformed, np.arange(em.n)), (st, np.arange(pb.full))):
            worst, scale = jacobian_error(pb, state, rest, loads_for(mech), cfg, free, rows)
            assert worst < 1e-6 * scale, (model, free, worst, scale)  # measured: below 1e-8 relative
    assert checked  # every model is checked with its end-effectors free at least


def jacobian_error(pb, state, rest, loads, cfg, free, rows):
    """The largest difference between the Jacobian's columns and central differences of the equations'
    rows ``rows``, and the largest entry."""
    ev, _ = equations(pb, state, rest, loads, cfg, free)
    J = eq.jacobian(pb, ev)[0][:, pb.equations]
    h = 1e-6
    worst, scale = 0.0, 0.0
    for c in range(pb.size):
        du = np.zeros((1, pb.size))
        du[0, c] = h
        data = pin.Data(pb.em.mech.model)
        _, plus = equations(pb, eq.apply_step(pb, state, du, data), rest, loads, cfg, free)
        _, minus = equations(pb, eq.apply_step(pb, state, -du, data), rest, loads, cfg, free)
        fd = (plus - minus) / (2 * h)
        r = rows[rows < len(fd)]
        worst = max(worst, float(np.abs(fd[r] - J[r, c]).max()))
        scale = max(scale, float(np.abs(J[r, c]).max()))
    return worst, scale


def test_couplings_and_tendon_springs_are_in_the_jacobian():
    """The 2F-85 copy (a joint coupling of its drivers, a servo on their tendon, two connects, the pads
    free): every column against central differences, at a state with random closure wrenches and
    coupling forces (measured: 7e-10 of the largest entry)."""
    from conftest import ROOT

    from pm2e_pin import formats
    from pm2e_pin.model.extension import JointRole
    from pm2e_pin.model.poses import Pose
    roles = {n: JointRole(n, "locked", where="--lock") for n in ("right_coupler_joint", "left_coupler_joint")}
    mech = formats.load_mechanism(ROOT / "tests" / "formats" / "mjcf" / "gripper_2f85.xml", joint_stiffness=roles,
                                  end_effector_link="right_pad,left_pad")
    cfg = pm2e_pin.assemble(mech, Pose({}, None, {"right_driver_joint": 0.3, "left_driver_joint": 0.3}))
    em = elastic_model(mech)
    assert em.tendons and any(cl.kind == "coupling" for cl in em.closures)
    pb = eq.problem(em, True)
    st = rigid_states(em, [cfg])
    state = ElasticState(st.q, st.eta, np.random.default_rng(5).standard_normal(st.lam.shape), st.targets)
    worst, scale = jacobian_error(pb, state, rest_array(em, [rest_values(mech, cfg)]), Loads(), cfg, True,
                                  np.arange(pb.full))
    assert worst < 1e-7 * scale, (worst, scale)


def test_a_stack_of_poses_is_the_poses_one_by_one():
    """The equilibrium of a batch of poses (Mechanism IV at every named pose, solved together) equals
    each pose's alone: the batched Newton steps do not mix poses, and a pose that has converged
    stays where it is while the others go on."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    em = elastic_model(mech)
    cfgs = [pm2e_pin.assemble(mech, p) for p in mech.poses]
    rests = rest_array(em, [rest_values(mech, c) for c in cfgs])
    together = newton.equilibrium(em, rigid_states(em, cfgs), rests, reference_local=cfgs[0].reference_local)
    K, K_el = together.stiffness()
    for n, cfg in enumerate(cfgs):
        alone = newton.equilibrium(em, rigid_states(em, [cfg]), rests[[n]], reference_local=cfg.reference_local)
        K1, K1_el = alone.stiffness()
        assert np.abs(K[n] - K1[0]).max() <= 1e-12 * np.abs(K1).max(), mech.poses
        assert np.abs(K_el[n] - K1_el[0]).max() <= 1e-12 * np.abs(K1_el).max()
        assert np.abs(together.state.q[n] - alone.state.q[0]).max() < 1e-12
    assert len(set(together.solution.iterations.tolist())) > 1  # the poses took different numbers of steps


def test_a_free_motion_without_stiffness_is_a_singular_system(tmp_path):
    """Mechanism I with zero-stiffness legs and its end-effector free: nothing resists the platform's
    motion, and the equilibrium is refused by name, not solved to a number."""
    text = (MODELS / "mechanism_I.urdf").read_text()
    path = tmp_path / "m.urdf"
    path.write_text(text.replace('role="passive_compliant" stiffness="114.2" rest="0.092"', 'role="zero_stiffness"'))
    mech = pm2e_pin.load_mechanism(path)
    cfg = pm2e_pin.assemble(mech, "I-a")
    em = elastic_model(mech)
    with pytest.raises(StiffnessError, match="singular"):
        newton.equilibrium(em, rigid_states(em, [cfg]), rest_array(em, [rest_values(mech, cfg)]),
                           Loads(wrenches={"ee": np.array([0.0, 0.0, 0.1, 1.0, 0.0, 0.0])}),
                           reference_local=cfg.reference_local, free_ees=True)


# ----------------------------------------------------------------------------- redundant rows, idle freedoms

GEPETTO_FIVE_BAR = MODELS.parent / "tests" / "formats" / "gepetto" / "five_bar" / "robot.urdf"


def _five_bar_problem(free: bool):
    from pm2e_pin.formats import load_mechanism
    from pm2e_pin.model.extension import JointRole
    roles = {n: JointRole(n, "actuated", 100.0) for n in ("mot1", "mot2")}
    mech = load_mechanism(GEPETTO_FIVE_BAR, joint_stiffness=roles)
    cfg = pm2e_pin.assemble(mech, "home")
    em = elastic_model(mech, AnalysisOptions(structural=False))
    pb = eq.problem(em, free_ees=free)
    ev = eq.evaluate(pb, rigid_states(em, [cfg]), rest_array(em, [rest_values(mech, cfg)]), Loads(),
                     cfg.reference_local, pin.Data(mech.model))
    return mech, em, pb, ev


def test_a_weld_on_a_planar_loop_has_its_three_out_of_plane_rows_redundant_round_off_and_all():
    """The six rows of a 6-D weld closing a planar loop in a spatial analysis: the three out of the
    plane are zero up to round-off (1e-17 beside 1), and are the redundant ones."""
    mech, em, pb, ev = _five_bar_problem(free=True)
    weld = pb.closure_columns[0]
    dropped = eq.redundant_components(pb, ev)
    rows = [em.rows[k - weld.start] for k in dropped if weld.start <= k < weld.stop]
    assert sorted(rows) == [0, 1, 5]  # rx, ry, z (thesis order rx ry rz x y z): the loop is in the xy plane


def test_the_idle_spin_of_two_coaxial_closure_revolutes_is_held_by_one_of_them():
    mech, em, pb, ev = _five_bar_problem(free=True)
    idle = eq.idle_joints(pb, ev)
    assert len(idle) == 1 and idle <= {"closedloop1_A", "closedloop1_B"}
    held = eq.problem(em, True, idle)
    cfg = pm2e_pin.assemble(mech, "home")
    ev_held = eq.evaluate(held, ev.state, rest_array(em, [rest_values(mech, cfg)]), Loads(), cfg.reference_local,
                          pin.Data(mech.model))
    assert eq.idle_joints(held, ev_held) == frozenset()
