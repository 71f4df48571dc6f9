"""A design problem parsed from text (pm2e_pin.studies.design_problem), on Mechanism I: bounds
(--vary NAME=LO:HI, the names a pattern resolves to, their unit, the difference step), objectives and
constraints (a worst case only made better), the scaling of x to [0, 1], a design's assignments, one
design analysed against its own stiffness map, and the violation of constraints; refusals name the
option and the problem."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from hypothesis import given, settings
from hypothesis import strategies as st

from pm2e_pin.formats import load_design
from pm2e_pin.model.overrides import ParameterError
from pm2e_pin.studies.design import make_problem
from pm2e_pin.studies.design_problem import (FEASIBLE, STEP, DesignError, Evaluation, aggregates, better,
                                             parse_bound, parse_constraint, parse_objective, violation)
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map

OVER, FIXED = "x=0.15:0.21:2,y=0.12:0.17:2", "rz=0"


@pytest.fixture(scope="module")
def design():
    return load_design(MODELS / "mechanism_I.urdf")


@pytest.fixture(scope="module")
def mech(design):
    return design.mechanism()


def test_a_bound_names_the_parameters_its_pattern_resolves_to(design):
    b = parse_bound(design, "leg*_p.stiffness=20:600", {})
    assert (b.name, b.names, b.lo, b.hi) == ("leg*_p.stiffness", ("leg1_p.stiffness", "leg2_p.stiffness",
                                                                    "leg3_p.stiffness"), 20.0, 600.0)
    assert b.unit == design.parameters()["leg1_p.stiffness"].unit
    y = parse_bound(design, " leg1_r1.origin.y = 0.17 : 0.19 ", {})
    assert (y.names, y.lo, y.hi, y.unit) == (("leg1_r1.origin.y",), 0.17, 0.19, "m")
    # the step: STEP * max(|x|, HI - LO)
    assert b.step(300.0) == STEP * 580.0 and b.step(-1000.0) == STEP * 1000.0


@pytest.mark.parametrize("text, problem", [
    ("leg1_p.stiffness", "'leg1_p.stiffness' is not NAME=LO:HI"),
    ("leg1_p.stiffness=1:2:3", "is not NAME=LO:HI"),
    ("=1:2", "is not NAME=LO:HI"),
    ("leg1_p.stiffness=a:2", "LO and HI must be numbers"),
    ("leg1_p.stiffness=1:inf", "LO and HI must be finite"),
    ("leg1_p.stiffness=5:5", "LO = 5 must be less than HI = 5")])
def test_a_bound_that_is_not_one_is_refused_naming_it(design, text, problem):
    with pytest.raises(ParameterError) as err:
        parse_bound(design, text, {})
    assert str(err.value).startswith("--vary: ") and problem in str(err.value)


def test_objectives_and_constraints_are_parsed_from_text(mech):
    g = parse_objective(mech, "max worst kmin-trans")
    assert (g.sense, g.aggregate, g.metric.name, g.describe()) == ("max", "worst", "kmin-trans",
                                                                    "max worst kmin-trans")
    assert parse_objective(mech, "min worst cond-trans").sense == "min"
    assert parse_objective(mech, "min mean kmax-trans").aggregate == "mean"  # a mean either way
    c = parse_constraint(mech, "  worst kmin-trans>=5e2 ")
    assert (c.aggregate, c.metric.name, c.op, c.value) == ("worst", "kmin-trans", ">=", 500.0)
    c = parse_constraint(mech, "mean cond-trans >= 2")
    assert (c.op, c.value) == (">=", 2.0)


@pytest.mark.parametrize("text, problem", [
    ("max kmin-trans", "'max kmin-trans' is not 'min|max worst|mean METRIC'"),
    ("best worst kmin-trans", "is not 'min|max worst|mean METRIC'"),
    ("min worst kmin-trans", "the worst kmin-trans is its least value over the grid; a design can make it "
     "better ('max worst kmin-trans'), or give 'mean'"),
    ("max worst cond-trans", "the worst cond-trans is its largest value over the grid")])
def test_an_objective_that_is_not_one_or_makes_a_worst_case_worse_is_refused(mech, text, problem):
    with pytest.raises(DesignError) as err:
        parse_objective(mech, text)
    assert str(err.value).startswith("--objective: ") and problem in str(err.value)


@pytest.mark.parametrize("text, problem", [
    ("worst kmin-trans > 5", "is not 'worst|mean METRIC <=|>= VALUE'"),
    ("worst kmin-trans >= x", "'x' is not a number"),
    ("worst kmin-trans >= nan", "the bound must be finite"),
    ("worst kmin-trans <= 5", "bound it as 'worst kmin-trans >= VALUE', or give 'mean'"),
    ("worst cond-trans >= 5", "bound it as 'worst cond-trans <= VALUE'"),
    ("worst K[x,y] <= -1", "a bound on |K[x,y]| must be >= 0")])
def test_a_constraint_that_is_not_one_is_refused_naming_it(mech, text, problem):
    with pytest.raises(DesignError) as err:
        parse_constraint(mech, text)
    assert str(err.value).startswith("--constraint: ") and problem in str(err.value)


@pytest.fixture(scope="module")
def problem(design):
    return make_problem(design, ["leg*_p.stiffness=20:600", "leg1_r1.origin.y=0.17:0.19"], OVER,
                        "max worst kmin-trans", constraints=["mean kmax-trans <= 600", "worst cond-trans <= 1.2"],
                        fixed=FIXED)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-0.5, 1.5), min_size=2, max_size=2))
def test_x_of_u_is_the_box_scaled_and_clipped_and_u_inverts_it(problem, u):
    x = problem.x(np.array(u))
    lo, hi = np.array([20.0, 0.17]), np.array([600.0, 0.19])
    assert np.all(x >= lo) and np.all(x <= hi)
    assert np.abs(problem.u(x) - np.clip(u, 0, 1)).max() < 1e-12  # measured: 2e-16


def test_a_designs_assignments_and_settings(problem):
    x = np.array([123.0, 0.18])
    assert problem.assignments(x) == {"leg1_p.stiffness": 123.0, "leg2_p.stiffness": 123.0,
                                      "leg3_p.stiffness": 123.0, "leg1_r1.origin.y": 0.18}
    assert problem.settings(x) == {"leg*_p.stiffness": 123.0, "leg1_r1.origin.y": 0.18}
    assert problem.metric_names == ("kmin-trans", "kmax-trans", "cond-trans")


def test_one_design_is_its_stiffness_map_and_its_aggregates_and_violation_follow(problem, design):
    x = np.array([300.0, 0.18])
    ev = problem.evaluate(x)
    assert ev.ok and ev.reachable == ev.points == 4
    mech = design.mechanism(problem.assignments(x))
    m = stiffness_map(mech, make_grid(mech, OVER, FIXED), metrics=list(problem.metric_names), progress=False)
    for name in problem.metric_names:
        assert np.abs(ev.values[name] - m[name]).max() <= 1e-12 * np.abs(m[name]).max()  # measured: 0
    objectives, constraints = aggregates(problem, ev)
    assert objectives[0] == pytest.approx(float(np.min(m["kmin-trans"])), rel=1e-12)
    assert constraints == [pytest.approx(float(np.mean(m["kmax-trans"])), rel=1e-12),
                           pytest.approx(float(np.max(m["cond-trans"])), rel=1e-12)]
    # both bounds missed at this design (measured: mean kmax-trans 715 N/m > 600, worst cond-trans 1.56 > 1.2)
    short = [(constraints[0] - 600.0) / 600, (constraints[1] - 1.2) / 1.2]
    assert min(short) > 0.1
    assert violation(problem, ev, [600.0, 1.2]) == pytest.approx(sum(short), rel=1e-12)


def test_violation_is_zero_within_feasible_and_worse_than_any_for_a_design_without_a_score(problem):
    values = {"kmin-trans": np.array([1.0]), "kmax-trans": np.array([600.0 * (1 + 0.5 * FEASIBLE)]),
              "cond-trans": np.array([1.2 * (1 + 2 * FEASIBLE)])}
    ev = Evaluation(np.zeros(2), values, 1, 1)
    # within FEASIBLE of its bound a constraint counts as met; beyond it, its relative shortfall counts
    assert violation(problem, ev, [600.0, 1.2]) == pytest.approx(2 * FEASIBLE, rel=1e-6)
    lost = Evaluation(np.zeros(2), {}, 3, 4, "1 of 4 poses unreachable")
    assert not lost.ok and violation(problem, lost, [600.0, 1.2]) == 1.25
    assert all(np.isnan(v) for v in aggregates(problem, lost)[0])
    assert violation(problem, Evaluation(np.zeros(2), {}, 0, 0, "design not analysed"), [1, 1]) == 2.0


def test_better_is_the_senses_order():
    assert better("max", 2.0, 1.0) and not better("max", 1.0, 2.0)
    assert better("min", 1.0, 2.0) and not better("min", 1.0, 1.0)
