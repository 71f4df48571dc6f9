"""statics/newton.py: ``equilibrium(...)``, the entry point of every elastic analysis. At its solution the
residual is below the tolerance; K_O = Y A^-1 B - Z is -dW/dx, central differences of the held
end-effectors' wrench re-solved with the end-effectors moved; K_O is symmetric where nothing is
preloaded (the springs at rest there) and not where the springs are preloaded; Newton's method
converges from a perturbed start to the same state. Mechanisms I, II, IV and the 6-UPS."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.model.poses import displaced
from pm2e_pin.statics.elastic import ElasticState, elastic_model, rest_array, rest_values, rigid_states
from pm2e_pin.statics.newton import NEWTON_TOL, ROUND_OFF_FLOOR, equilibrium

MODELS_ = ["mechanism_I.urdf", "mechanism_II.urdf", "griffis_duffy_6ups.urdf", "mechanism_IV.urdf"]


@pytest.fixture(scope="module", params=MODELS_)
def setup(request):
    mech = pm2e_pin.load_mechanism(MODELS / request.param)
    cfg = pm2e_pin.assemble(mech, next(iter(mech.poses)))
    em = elastic_model(mech)
    rest = rest_values(mech, cfg)
    relaxed = {n: float(cfg.q[mech.joint(n).idx_q]) for n in rest}  # every spring at rest at the pose
    return mech, cfg, em, rigid_states(em, [cfg]), {"preloaded": rest_array(em, [rest]),
                                                   "relaxed": rest_array(em, [relaxed])}


def solve(setup, state, rest="preloaded"):
    _, cfg, em, _, rests = setup
    return equilibrium(em, state, rests[rest], reference_local=cfg.reference_local)


def test_the_residual_is_below_the_tolerance(setup):
    _, _, _, state, _ = setup
    for rest in ("preloaded", "relaxed"):
        eq = solve(setup, state, rest)
        assert eq.solution.residual[0] < max(NEWTON_TOL, ROUND_OFF_FLOOR)
        assert eq.solution.residual[0] < 1e-14  # measured: below 7e-16 on these models
        assert eq.solution.iterations[0] <= 3  # measured: 0 to 3 (quadratic from the rigid assembly)


def moved(mech, q, link, twist):
    """q with the floating joint of body ``link`` moved by a finite twist at the world origin."""
    model = mech.model
    jid = mech.bodies[link].joint_id
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    placed = displaced(data.oMi[jid], twist, np.zeros(3))
    local = (data.oMi[model.parents[jid]] * model.jointPlacements[jid]).inverse() * placed
    out = q.copy()
    out[model.idx_qs[jid]:model.idx_qs[jid] + 7] = pin.SE3ToXYZQUAT(local)
    return out


@pytest.mark.parametrize("rest", ["preloaded", "relaxed"])
def test_K_O_is_minus_the_derivative_of_the_held_wrench(setup, rest):
    mech, _, em, state, _ = setup
    K = solve(setup, state, rest).stiffness()[0][0]
    h, rows, ees = 1e-6, list(em.rows), list(mech.end_effectors)
    checked = range(K.shape[0]) if K.shape[0] <= 6 else range(0, K.shape[0], 2)  # a PM2E: half (time)
    fd = K.copy()
    for col in checked:
        e, axis = divmod(col, em.m)
        W = []
        for sign in (1.0, -1.0):
            t = np.zeros(6)
            t[rows[axis]] = sign * h
            q = moved(mech, state.q[0], mech.end_effectors[ees[e]].link, t)
            W.append(solve(setup, ElasticState(q[None], state.eta, state.lam, state.targets), rest).wrenches()[0])
        fd[:, col] = -(W[0] - W[1]) / (2 * h)
    assert not np.array_equal(fd[:, 0], K[:, 0])
    assert np.abs(fd - K).max() < 3e-9 * np.abs(K).max()  # measured: 1.5e-11 to 2.9e-11 relative (h = 1e-6)


def test_K_O_is_symmetric_where_nothing_is_preloaded(setup):
    """A conservative system without preload: K_O symmetric (measured 2e-16 relative). With the
    springs preloaded, the loading term makes it asymmetric (measured 2e-5 to 3e-2 relative)."""
    _, _, _, state, _ = setup
    K = solve(setup, state, "relaxed").stiffness()[0][0]
    assert np.abs(K - K.T).max() < 1e-14 * np.abs(K).max()
    assert np.linalg.eigvalsh((K + K.T) / 2).min() > -1e-12 * np.abs(K).max()
    K = solve(setup, state, "preloaded").stiffness()[0][0]
    assert np.abs(K - K.T).max() > 1e-6 * np.abs(K).max()


def test_a_perturbed_start_converges_to_the_same_state(setup):
    """From deformed elements (1e-3 in every element coordinate) and random closure wrenches, Newton's
    method finds the state it finds from the rigid assembly: joints, deformations and the closures'
    wrenches in their rows."""
    mech, _, em, state, _ = setup
    rng = np.random.default_rng(1)
    start = ElasticState(state.q, state.eta + 1e-3 * rng.standard_normal(state.eta.shape),
                         state.lam + rng.standard_normal(state.lam.shape), state.targets)
    for rest in ("preloaded", "relaxed"):
        ref, other = solve(setup, state, rest), solve(setup, start, rest)
        assert other.solution.iterations[0] >= 1
        assert np.abs(other.state.q - ref.state.q).max() < 1e-13  # measured: below 3e-14 (rad, m)
        if state.eta.size:
            assert np.abs(other.state.eta - ref.state.eta).max() < 5e-14  # measured: 7e-16
        scale = max(np.abs(ref.wrenches()).max(), 1e-6 * em.stiffest)
        for i, cl in enumerate(em.closures):
            rows = list(cl.rows)
            diff = np.abs(other.state.lam[0, i, rows] - ref.state.lam[0, i, rows]).max()
            assert diff < 5e-10 * scale, cl  # measured: 7.6e-12 relative
