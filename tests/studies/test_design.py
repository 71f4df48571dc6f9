"""``pm2e_pin.design``: a known optimum, gradients against central differences at another step, the
answer against a dense sweep of the same box, infeasible problems."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin as pm
from pm2e_pin.formats import load_design
from pm2e_pin.studies.design import design, make_problem
from pm2e_pin.studies.design_problem import Bound, DesignError
from pm2e_pin.studies.gradients import central_differences
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.sweeps import design_sweep

MECH_I = MODELS / "mechanism_I.urdf"
OVER, FIXED = "x=0.15:0.21:4,y=0.12:0.17:3", "rz=0"


def _worst(mech, metric):
    m = stiffness_map(mech, make_grid(mech, OVER, FIXED), metrics=[metric], progress=False)
    assert m.reachable.all()
    return float(np.min(m[metric])) if metric.startswith("k") else float(np.max(m[metric]))


def test_the_least_spring_that_gives_a_worst_stiffness_is_the_closed_form():
    """Every spring of Mechanism I scaled by s scales K by s (tau = -k (q - q0) and K_q both scale; the
    joints depend on the pose only: tests/cli/test_sweep.py), so min mean kmax-trans subject to worst
    kmin-trans >= V has its optimum at k* = V k0 / worst kmin-trans(k0), the constraint active."""
    mech = pm.load_mechanism(MECH_I)
    k0 = 114.2
    worst0 = _worst(mech, "kmin-trans")
    V = 1.3 * worst0
    r = pm.design(mech, vary=["leg*_p.stiffness=20:600"], over=OVER, fixed=FIXED, objective="min mean kmax-trans",
                  constraints=["worst kmin-trans >= " + repr(V)], starts=2, progress=False)
    assert r.status == "optimal" and r.converged
    k = r.parameters["leg*_p.stiffness"]
    assert k == pytest.approx(V * k0 / worst0, rel=1e-4)
    (c,) = r.constraint_rows()
    assert c["active"] and c["value"] == pytest.approx(V, rel=1e-6)
    check = pm.load_mechanism(MECH_I, overrides=[("leg*_p.stiffness", k)])
    assert r.objectives[0] == pytest.approx(float(np.mean(stiffness_map(
        check, make_grid(check, OVER, FIXED), metrics=["kmax-trans"], progress=False)["kmax-trans"])), rel=1e-12)


def test_the_mirror_symmetry_of_mechanism_I_fixes_the_first_spring_at_the_third():
    """Legs 1 and 3 of Mechanism I are mirror images about x = 0.18 m, and so is the grid: the worst
    cond-trans F(k1, k2, k3) = F(k3, k2, k1); it is invariant under scaling all springs, so with k3 fixed
    the involution (k1, k2) -> (k3^2 / k1, k3 k2 / k1) preserves it, and a unique optimum lies on its
    fixed line k1 = k3. Every start (the Latin hypercube's too) ends there."""
    d = load_design(MECH_I)
    r = design(d, ["leg1_p.stiffness=50:300", "leg2_p.stiffness=50:300"], "x=0.15:0.21:5,y=0.12:0.17:5",
               "min worst cond-trans", fixed=FIXED, starts=3, seed=1, progress=False)
    assert r.status == "optimal"
    k3 = d.parameters()["leg3_p.stiffness"].value
    assert max(abs(s.u0[0] - r.problem.u([k3, 0])[0]) for s in r.starts) > 0.2  # a start far from it
    for s in r.starts:
        assert s.success and s.best.x[0] == pytest.approx(k3, rel=1e-4)
        assert s.best.objectives[0] == pytest.approx(r.objectives[0], rel=1e-6)


def test_the_gradient_of_every_pose_s_metric_is_the_same_at_another_step():
    """The central differences of the whole map (step STEP * max(|x|, HI - LO)) against those with a
    step 4 times larger, at random designs of two parameters (a dimension and a spring)."""
    d = load_design(MECH_I)
    p = make_problem(d, ["leg1_r1.origin.y=0.17:0.19", "leg2_p.stiffness=60:300"], OVER, "max worst kmin-trans",
                     fixed=FIXED)
    rng = np.random.default_rng(7)
    for u in rng.random((4, 2)):
        x = p.x(u)

        def f(xx):
            e = p.evaluate(xx)
            return np.concatenate([e.values[n] for n in p.metric_names]) if e.ok else None

        steps = np.array([b.step(v) for b, v in zip(p.bounds, x)])
        J1, n1 = central_differences(f, x, steps)
        J4, _ = central_differences(f, x, 4 * steps)
        assert n1 == 1 + 2 * len(x)
        assert np.isfinite(J1).all() and np.abs(J1).max() > 0
        for j in range(len(x)):
            scale = np.abs(J1[:, j]).max()
            assert np.abs(J1[:, j] - J4[:, j]).max() < 4e-6 * scale, (x, j)  # measured: at most 1.3e-6


def test_two_parameters_beat_the_dense_sweep_of_the_same_box():
    d = load_design(MECH_I)
    vary = ["leg1_p.stiffness=50:300", "leg2_p.stiffness=50:300"]
    r = design(d, vary, OVER, "min worst cond-trans", fixed=FIXED, starts=3, progress=False)
    s = design_sweep(d, ["leg1_p.stiffness=50:300:11", "leg2_p.stiffness=50:300:11"], OVER, ["cond-trans"],
                     fixed=FIXED, progress=False)
    best = float(np.nanmin(s.worst["cond-trans"]))
    assert r.status == "optimal"
    assert r.objectives[0] <= best
    assert r.evaluations < len(s)  # and it analysed fewer designs than the sweep
    mech = d.mechanism(r.assignments())
    assert _worst(mech, "cond-trans") == pytest.approx(r.objectives[0], rel=1e-12)


def test_a_constraint_no_design_meets_is_infeasible_with_the_least_violating_design():
    d = load_design(MECH_I)
    mech = d.mechanism()
    top = _worst(d.mechanism({"leg1_p.stiffness": 300.0, "leg2_p.stiffness": 300.0, "leg3_p.stiffness": 300.0}),
                 "kmin-trans")
    r = design(d, ["leg*_p.stiffness=50:300"], OVER, "min mean kmax-trans", [f"worst kmin-trans >= {2 * top!r}"],
               fixed=FIXED, starts=2, progress=False)
    assert r.status == "infeasible" and r.violation > 0
    # the least-violating design is the stiffest springs (the constraint's value grows with them)
    assert r.parameters["leg*_p.stiffness"] == pytest.approx(300.0, rel=1e-6)
    assert r.constraints[0] == pytest.approx(top, rel=1e-9)
    assert mech.name == "mechanism_I"


@pytest.mark.parametrize("objective, problem", [
    ("min worst kmin-trans", "the worst kmin-trans is its least value over the grid"),
    ("max worst cond", "the worst cond is its largest value over the grid"),
    ("maximise worst kmin-trans", "is not 'min|max worst|mean METRIC'"),
])
def test_an_objective_that_would_make_the_worst_case_worse_is_refused(objective, problem):
    with pytest.raises(DesignError, match=problem):
        make_problem(load_design(MECH_I), ["leg1_p.stiffness=50:300"], OVER, objective, fixed=FIXED)


def test_the_bounds_are_checked_at_both_ends():
    b = make_problem(load_design(MECH_I), ["leg*_p.stiffness=50:300"], OVER, "max worst kmin-trans").bounds[0]
    assert isinstance(b, Bound) and b.names == ("leg1_p.stiffness", "leg2_p.stiffness", "leg3_p.stiffness")
    assert b.unit == "N/m" and b.step(100.0) == pytest.approx(1e-4 * 250)
    with pytest.raises(pm.ModelError, match="must be positive"):
        make_problem(load_design(MECH_I), ["leg*_p.stiffness=-5:300"], OVER, "max worst kmin-trans")


def test_a_mechanism_that_differs_from_its_file_is_refused_by_name():
    changed = pm.load_mechanism(MECH_I, overrides=[("leg1_p.stiffness", 200.0)])
    with pytest.raises(DesignError, match="differs from its model file"):
        pm.design(changed, vary=["leg2_p.stiffness=50:300"], over=OVER, fixed=FIXED, objective="max worst kmin-trans")
    directions = pm.load_mechanism(MECH_I, ee_directions="x y")
    with pytest.raises(DesignError, match="differs from its model file"):
        pm.design(directions, vary=["leg2_p.stiffness=50:300"], over=OVER, fixed=FIXED,
                  objective="max worst kmin-trans")


def test_a_design_that_loses_poses_is_never_scored_on_fewer():
    """Moving leg 1's base outwards stiffens the poses it still reaches but loses 3 of the 12 beyond
    x = -0.09 m (the prismatic joint's limit): the worst kmin-trans over the poses reached is then 171
    N/m, above any design that reaches them all. The answer reaches them all and lies at that edge,
    at least as good as the sweep's best design that reaches them all."""
    d = load_design(MECH_I)
    over = "x=0.15:0.24:4,y=0.12:0.2:3"
    s = design_sweep(d, ["leg1_r1.origin.x=-0.12:0.0:7"], over, ["kmin-trans"], fixed=FIXED, progress=False)
    assert s.reachable.min() < s.points  # part of the box loses poses
    lost = s.reachable < s.points
    assert np.nanmin(s.worst["kmin-trans"][lost]) > np.nanmax(s.worst["kmin-trans"][~lost])
    r = design(d, ["leg1_r1.origin.x=-0.12:0.0"], over, "max worst kmin-trans", fixed=FIXED, starts=3,
               progress=False)
    assert r.status == "optimal" and r.converged
    best_whole = np.nanmax(s.worst["kmin-trans"][~lost])
    assert best_whole <= r.objectives[0] < np.nanmin(s.worst["kmin-trans"][lost])
    m = stiffness_map(d.mechanism(r.assignments()), make_grid(d.mechanism(r.assignments()), over, FIXED),
                      metrics=["kmin-trans"], progress=False)
    assert m.reachable.all() and float(np.min(m["kmin-trans"])) == pytest.approx(r.objectives[0], rel=1e-12)
    assert s.values["leg1_r1.origin.x"][lost].max() < r.parameters["leg1_r1.origin.x"]


def test_fewer_starts_than_workers_spread_each_gradient_with_the_serial_answer():
    """One start on two workers: each gradient's designs are tasks (on a LocalCluster of --workers 2, and on a
    running cluster by its address); the same iterates, so the same design and values as serial."""
    import distributed
    kw = dict(vary=["leg*_p.rest=0.07:0.12", "leg1_r1.origin.y=0.17:0.19"], over="x=0.15:0.21:4,y=0.12:0.17:3",
              fixed="rz=0", objective="min worst cond-trans", constraints=["worst kmin-trans >= 150"], starts=1,
              progress=False)
    d = load_design(MECH_I)
    serial = design(d, **kw)
    local = design(d, workers=2, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        remote = design(d, scheduler=c.scheduler_address, **kw)
        assert "metrics_at" in c.scheduler.task_prefixes  # the gradients' designs ran there
    for r in (local, remote):
        assert r.status == serial.status == "optimal"
        assert r.x == pytest.approx(serial.x, rel=1e-12, abs=0)
        assert r.objectives == pytest.approx(serial.objectives, rel=1e-12)
        assert r.constraints == pytest.approx(serial.constraints, rel=1e-12)
        assert (r.iterations, r.evaluations) == (serial.iterations, serial.evaluations)
