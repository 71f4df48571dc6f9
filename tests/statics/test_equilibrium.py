"""The equilibrium solve of the elastic model (statics/equilibrium.py): its block structure, its
chord steps, its states built from stacked arrays, its round-off floor and a singular system.

What ``exact`` is and what is proven about its K (finite differences, the symmetry law, ...) is in
test_tangent.py; here, that the solve finds the equilibrium those tests rely on by the shortcuts
it takes.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from support import with_inertials

import pm2e_pin
import pm2e_pin.statics.equilibrium as eq
from pm2e_pin.errors import StiffnessError
from pm2e_pin.statics.elastic import ElasticState, elastic_layout, rigid_state
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.tangent import actuated_coordinates

BUNDLED = sorted(p.name for p in MODELS.glob("*.urdf"))


def loads_for(mech) -> Loads:
    """Gravity on every link and a wrench on every end-effector."""
    g = np.array([0.0, -9.81, 0.0]) if mech.planar else np.array([0.0, 0.0, -9.81])
    return Loads({ee: np.array([0.01, -0.02, 0.03, 0.5, -0.3, 0.2]) for ee in mech.end_effectors}, g)


def disturbed(layout, state, rng) -> ElasticState:
    """A state near ``state`` with every element deformed and every chain wrench changed."""
    coords = state.deformation_coordinates + 1e-4 * rng.standard_normal(state.deformation_coordinates.shape)
    lambdas = state.chain_wrenches + rng.standard_normal(state.chain_wrenches.shape)
    return ElasticState.from_stacked(layout, state.cfg, coords, lambdas, state.pairs)


@pytest.mark.parametrize("model", BUNDLED)
def test_the_jacobian_is_block_diagonal_over_the_systems_blocks(model, tmp_path):
    """No equation couples two blocks of unknowns (the chains joined by free bodies, with those
    bodies), which every solve relies on: A and its elastic part are exactly zero outside the
    blocks, for end-effectors held and free, actuators held, gravity and end-effector loads on, at a
    deformed state with chain wrenches; the blocks cover the unknowns once."""
    mech = pm2e_pin.load_mechanism(with_inertials(MODELS / model, tmp_path))
    cfg = pm2e_pin.assemble(mech, next(iter(mech.poses)))
    layout = elastic_layout(mech)
    rng = np.random.default_rng(3)
    for free_ees, held in ((False, frozenset()), (True, actuated_coordinates(layout))):
        try:
            sys_ = eq.system(layout, free_ees=free_ees, held=held)
        except eq.RigidChainError:
            continue
        covered = np.concatenate([np.arange(sys_.size)[b] for b in sys_.blocks])
        assert np.array_equal(np.sort(covered), np.arange(sys_.size)), model
        inside = np.zeros((sys_.size, sys_.size), dtype=bool)
        for b in sys_.blocks:
            inside[b, b] = True
        state = disturbed(layout, rigid_state(layout, cfg), rng)
        ev = eq.evaluate(sys_, state, eq.rest_values(mech, cfg), loads_for(mech))
        for A in (ev.A, ev.elastic_part[0]):
            assert not A[~inside].any(), (model, free_ees)
        assert ev.A[inside].any()


def test_mechanism_iv_has_four_blocks():
    """Mechanism IV: legs 1 and 3 alone (held end-effectors at both ends), leg 2 with the loops
    through the free body n2, and the loop between the two end-effectors."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    sys_ = eq.system(elastic_layout(mech))
    assert [b.stop - b.start for b in sys_.blocks] == [26, 26, 60, 21]


def test_chord_steps_reach_the_equilibrium_of_newton_steps(monkeypatch):
    """With chord steps (the last Jacobian, where predicted to converge) the solve ends where Newton
    steps alone end, over Mechanisms II's and IV's poses with fewer Jacobians and no more
    evaluations of the equations (no chord step that was predicted to converge failed to)."""
    counts = {}
    mechs = [pm2e_pin.load_mechanism(MODELS / name) for name in ("mechanism_II.urdf", "mechanism_IV.urdf")]
    for chords in (True, False):
        if not chords:
            monkeypatch.setattr(eq, "CHORD_CONTRACTION", -1.0)  # no step qualifies
        results = []
        for mech in mechs:
            layout = elastic_layout(mech)
            for pose in mech.poses:
                cfg = pm2e_pin.assemble(mech, pose)
                results.append(eq.solve(eq.system(layout), rigid_state(layout, cfg), eq.rest_values(mech, cfg)))
        counts[chords] = results
    for a, b in zip(counts[True], counts[False]):
        assert a.residual < eq.NEWTON_TOL and b.residual < eq.NEWTON_TOL
        assert np.abs(a.state.cfg.q - b.state.cfg.q).max() < 1e-14  # measured: 1.6e-15
        la, lb = a.state.chain_wrenches, b.state.chain_wrenches
        assert np.abs(la - lb).max() < 1e-12 * np.abs(lb).max()
        Ka, _ = eq.origin_stiffnesses(eq.system(a.state.layout), a.evaluation)
        Kb, _ = eq.origin_stiffnesses(eq.system(b.state.layout), b.evaluation)
        assert np.abs(Ka - Kb).max() < 1e-11 * np.abs(Kb).max()
    assert sum(s.jacobians for s in counts[True]) < sum(s.jacobians for s in counts[False])
    assert [s.evaluations for s in counts[True]] == [s.evaluations for s in counts[False]]


def test_every_chord_step_taken_on_the_bundled_models_reaches_the_tolerance(monkeypatch):
    """A chord step is taken only where it is predicted to converge (CHORD_MARGIN): on every
    bundled model's poses, the evaluation after a chord step that followed a Newton step is below
    the tolerance (the round-off floor's waiting steps aside)."""
    log = []
    evaluate, with_jacobian = eq.evaluate, eq.with_jacobian

    def logged_evaluate(*args, **kwargs):
        ev = evaluate(*args, **kwargs)
        log.append(["chord", float(np.abs(ev.R / eq.scale_of(ev, args[0])).max())])
        return ev

    def logged_jacobian(*args, **kwargs):
        if kwargs.get("elastic_part") is False:  # a Newton step's
            log[-1][0] = "newton"
        return with_jacobian(*args, **kwargs)

    monkeypatch.setattr(eq, "evaluate", logged_evaluate)
    monkeypatch.setattr(eq, "with_jacobian", logged_jacobian)
    chords = 0
    for model in BUNDLED:
        mech = pm2e_pin.load_mechanism(MODELS / model)
        layout = elastic_layout(mech)
        for pose in mech.poses:
            cfg = pm2e_pin.assemble(mech, pose)
            log.clear()
            sol = eq.solve(eq.system(layout), rigid_state(layout, cfg), eq.rest_values(mech, cfg))
            for before, step, after in zip(log, log[1:], log[2:]):
                if before[0] == "newton" and step[0] == "chord" and sol.residual < eq.NEWTON_TOL:
                    chords += 1
                    assert after[1] < eq.NEWTON_TOL, (model, pose)
    assert chords >= 10  # measured: 11 (Mechanisms II and IV)


def test_a_state_from_stacked_arrays_is_the_state_from_dicts():
    """ElasticState.from_stacked keeps its arrays as the cached stacked properties: the equations
    are exactly those of the same state built from dicts."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    cfg = pm2e_pin.assemble(mech, "IV-a")
    layout = elastic_layout(mech)
    sys_ = eq.system(layout)
    stacked = disturbed(layout, rigid_state(layout, cfg), np.random.default_rng(5))
    plain = ElasticState(layout, cfg, {k: v.copy() for k, v in stacked.eta.items()},
                         {k: v.copy() for k, v in stacked.wrenches.items()}, stacked.pairs)
    assert np.array_equal(plain.deformation_coordinates, stacked.deformation_coordinates)
    assert np.array_equal(plain.chain_wrenches, stacked.chain_wrenches)
    rest = eq.rest_values(mech, cfg)
    a, b = eq.evaluate(sys_, stacked, rest), eq.evaluate(sys_, plain, rest)
    assert np.array_equal(a.R, b.R) and np.array_equal(a.A, b.A) and np.array_equal(a.B, b.B)


def test_the_round_off_floor_returns_the_best_state_with_its_own_jacobian():
    """The Delta at home stops at the round-off floor, above the tolerance: the solve returns its
    best state, and the evaluation it carries (which K is taken from) is that state's, its
    Pinocchio data computed there again."""
    mech = pm2e_pin.load_mechanism(MODELS / "delta.urdf")
    cfg = pm2e_pin.assemble(mech, "home")
    layout = elastic_layout(mech)
    sys_ = eq.system(layout)
    rest = eq.rest_values(mech, cfg)
    sol = eq.solve(sys_, rigid_state(layout, cfg), rest)
    assert eq.NEWTON_TOL < sol.residual < eq.ROUND_OFF_FLOOR  # measured: 2.3e-11
    assert sol.evaluations > sol.iterations + 1  # steps were taken past it
    fresh = eq.evaluate(sys_, sol.state, rest)
    assert np.array_equal(sol.evaluation.R, fresh.R) and np.array_equal(sol.evaluation.A, fresh.A)


def test_a_free_motion_without_stiffness_is_a_singular_system(tmp_path):
    """The 5-bar with its motors of zero stiffness and its end-effector free moves without
    stiffness: the solve says the equations are singular (one line, no numbers)."""
    text = (MODELS / "five_bar.urdf").read_text()
    for motor, rest in (("leg1_motor", "0.421957"), ("leg2_motor", "2.819635")):
        text = text.replace(f'name="{motor}" role="actuated" stiffness="50.0" rest="{rest}"',
                            f'name="{motor}" role="zero_stiffness"')
    path = tmp_path / "five_bar_free.urdf"
    path.write_text(text)
    mech = pm2e_pin.load_mechanism(path)
    cfg = pm2e_pin.assemble(mech, "home")
    layout = elastic_layout(mech)
    with pytest.raises(StiffnessError, match="the equations are singular"):
        eq.solve(eq.system(layout, free_ees=True), rigid_state(layout, cfg), eq.rest_values(mech, cfg),
                 Loads({"ee": np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])}))
