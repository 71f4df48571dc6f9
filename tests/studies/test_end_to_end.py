"""Acceptance, end to end: data simulated from one model at the thesis's measurement plan, with
seeded noise, validated against all models, rank the true model first, and the rank-sum test of
the errors' sizes (p_abs) tells it from every other model at p < 0.05.

Noise: the sensor's readings with standard deviations at its resolution (1/4000 N m, 1/100 N)
and the displacements' size off by 0.05 mm or 1 mrad (a tenth of the thesis's caliper). For
Mechanism I, ``exact`` and ``differential`` predict the same to about 1 % over the thesis's
5 mm and 1/8 rad (the finite displacement, measured below), less than that noise: they are not
told apart, and only ``none`` and ``thesis`` are taken as the true model there.
"""
from __future__ import annotations

import pytest

import pm2e_pin
from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import simulation as S
from pm2e_pin.studies import validation as V

NOISE = "m=0.25mNm,f=10mN,dp=0.05mm,dphi=1mrad"
CASES = [("mechanism_I", "none"), ("mechanism_I", "thesis")] + \
    [(m, t) for m in ("mechanism_III", "mechanism_IV") for t in ("none", "thesis", "exact", "differential")]
_MECH: dict = {}


def mech(name):
    if name not in _MECH:
        from conftest import model_path
        _MECH[name] = pm2e_pin.load_mechanism(model_path(f"{name}.urdf"))
    return _MECH[name]


def simulate_and_validate(name, truth, tmp_path, noise=NOISE, resolutions=None, seed=7):
    m = mech(name)
    plan = S.default_plan(m)
    eps = S.parse_resolutions(resolutions)
    sim = S.simulate(m, [pm2e_pin.named_pose(m, p) for p in plan["poses"]],
                     [S.parse_displacement(m, d) for d in plan["displacements"]], truth, eps,
                     S.parse_noise(noise, eps), seed=seed)
    M.write_measurements(tmp_path / "data.csv", m, sim.rows, comments=sim.comments)
    ignore = ("rz",) if name == "mechanism_III" else ()  # no moment reaches Mechanism III's jaws
    return V.validate(m, M.read_measurements(tmp_path / "data.csv", m), ignore=ignore)


@pytest.mark.parametrize("name, truth", CASES)
def test_the_true_model_ranks_first_and_significantly(name, truth, tmp_path):
    rep = simulate_and_validate(name, truth, tmp_path)
    pools = ["dof"] + (["constrained"] if rep.pools["constrained"] and truth != "differential" else [])
    for pool in pools:
        assert rep.ranking()[pool][0] == truth, (pool, rep.ranking())
        tests = [t for t in rep.tests() if t["pool"] == pool and truth in (t["a"], t["b"])]
        assert len(tests) == len([m for m in rep.models if rep.errors(m, pool)]) - 1
        assert all(t["p_abs"] < 0.05 for t in tests), (pool, tests)


def test_mechanism_I_exact_and_differential_differ_by_the_finite_displacement_only(tmp_path):
    """Without noise or quantisation: the tangent (exact) K misses the re-assembled changes over
    5 mm and 1/8 rad by a median 1.3 % (measured), less than the sensor's 1/100 N on changes of
    about 1 N; the thesis's loading term misses them by more, no loading term by most."""
    fine = "eps_dphi=1e-9rad,eps_dp=1e-9m,eps_m=1e-12Nm,eps_f=1e-12N"
    rep = simulate_and_validate("mechanism_I", "differential", tmp_path, noise=None, resolutions=fine)
    size = {m: rep.stats(m, "dof").median_abs for m in rep.models}
    assert size["differential"] < 1e-10
    assert size["exact"] < 0.02 < size["thesis"] < size["none"]
