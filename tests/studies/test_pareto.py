"""The Pareto front of two objectives by the epsilon-constraint method (pm2e_pin.studies.pareto), on
Mechanism I with all springs scaled together (k = leg*_p.stiffness): K scales with k (the joints depend
on the pose only: tests/studies/test_design.py), so 'max worst kmin-trans' wants k at its upper bound,
'min mean kmax-trans' at its lower, and the front between them is the closed form k(eps) = eps k0 /
mean kmax-trans(k0), both objectives linear in k. The front is non-dominated, its epsilons and both
objectives monotone, every constrained design meets its bound."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

from pm2e_pin.formats import load_design
from pm2e_pin.studies.design import make_problem
from pm2e_pin.studies.design_problem import FEASIBLE, DesignError
from pm2e_pin.studies.pareto import pareto

OVER, FIXED = "x=0.15:0.21:2,y=0.12:0.17:2", "rz=0"
VARY = "leg*_p.stiffness=20:600"
F1, F2 = "max worst kmin-trans", "min mean kmax-trans"
POINTS = 4


@pytest.fixture(scope="module")
def front():
    problem = make_problem(load_design(MODELS / "mechanism_I.urdf"), [VARY], OVER, [F1, F2], fixed=FIXED)
    return pareto(problem, points=POINTS, starts=1, progress=False)


def test_the_front_runs_from_the_first_objectives_optimum_to_the_seconds(front):
    rows = front.rows()
    assert not front.partial and len(rows) == POINTS and all(r["status"] == "optimal" for r in rows)
    k = [r["parameters"]["leg*_p.stiffness"] for r in rows]
    assert k[0] == pytest.approx(600.0, rel=1e-9) and k[-1] == pytest.approx(20.0, rel=1e-9)  # measured: 7e-13
    eps = np.array(front.epsilons)
    assert eps[0] == pytest.approx(rows[0]["objectives"][F2], rel=1e-12)  # f2 at f1's optimum
    assert eps[-1] == pytest.approx(rows[-1]["objectives"][F2], rel=1e-9)  # f2's own optimum
    assert np.all(np.diff(eps) < 0)  # tightening the bound on a minimised f2
    assert np.abs(np.diff(eps) - np.diff(eps).mean()).max() < 1e-12 * eps.max()  # evenly spaced


def test_every_constrained_design_meets_its_bound_and_the_objectives_are_monotone(front):
    rows = front.rows()
    f1 = np.array([r["objectives"][F1] for r in rows])
    f2 = np.array([r["objectives"][F2] for r in rows])
    for eps, value in zip(front.epsilons[1:], f2[1:]):
        assert value <= eps * (1 + FEASIBLE)
    assert np.all(np.diff(f1) < 0) and np.all(np.diff(f2) < 0)


def test_no_design_of_the_front_dominates_another(front):
    points = [(r["objectives"][F1], r["objectives"][F2]) for r in front.rows()]
    for i, (a1, a2) in enumerate(points):
        for j, (b1, b2) in enumerate(points):
            if i != j:
                assert not (b1 >= a1 and b2 <= a2 and (b1 > a1 or b2 < a2)), (i, j)


def test_the_front_is_the_closed_form_of_springs_that_scale_k(front):
    """k(eps) = eps k0 / f2(k0) with k0 = 600 (the first design): the springs evenly spaced from 600 to 20,
    and f1 / f2 the same at every point (both linear in k)."""
    rows = front.rows()
    k = np.array([r["parameters"]["leg*_p.stiffness"] for r in rows])
    want = np.array(front.epsilons) * 600.0 / rows[0]["objectives"][F2]
    assert np.abs(k - want).max() < 1e-8 * 600  # measured: 1e-10
    assert np.abs(k - np.linspace(600, 20, POINTS)).max() < 1e-8 * 600
    ratio = np.array([r["objectives"][F1] / r["objectives"][F2] for r in rows])
    assert np.abs(ratio - ratio[0]).max() < 1e-9 * ratio[0]  # measured: 4e-15


def test_a_front_needs_two_objectives_and_two_points():
    design = load_design(MODELS / "mechanism_I.urdf")
    one = make_problem(design, [VARY], OVER, F1, fixed=FIXED)
    with pytest.raises(DesignError, match=r"^--objective: a Pareto front needs two objectives$"):
        pareto(one, progress=False)
    two = make_problem(design, [VARY], OVER, [F1, F2], fixed=FIXED)
    with pytest.raises(DesignError, match=r"^--pareto-points: 1: give at least 2 points$"):
        pareto(two, points=1, progress=False)
