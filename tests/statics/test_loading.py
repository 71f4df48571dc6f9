"""statics/loading.py: the loading term of Eq. 2.43 per chain, J_i^-T G_i J_i^-1.

- ``exact``: the derivative of the wrench W_i = J_i^-T tau_i that chain i applies, the joint torques
  held (-dW_i/dx), against central differences of the re-assembled chain;
- ``thesis`` differs from it by sum_i [(F_i . a_i) I - a_i F_i^T] in the rotation block only
  (docs/loading-term.md), a_i the chain's attachment point from the reference point, F_i its force;
- ``moment_arm="base"`` changes the rotation block only (Sect. 4.2.3);
- unknown options are refused by name.
Mechanism I at its eight poses and the 6-UPS at GD and nearby poses (spring preload: tau != 0)."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.errors import StiffnessError
from pm2e_pin.kinematics.jacobians import chain_screws
from pm2e_pin.labelled import analysis_rows
from pm2e_pin.model.poses import Pose, displaced
from pm2e_pin.statics.joint_space import chain_torques
from pm2e_pin.statics.loading import EXACT, THESIS, THESIS_BASE_ARM, chain_loading_term, check_options


def poses_of(name):
    """Mechanism I: its eight named poses; the 6-UPS: GD and four poses a few mm and degrees from it."""
    mech = pm2e_pin.load_mechanism(MODELS / name)
    cfgs = [pm2e_pin.assemble(mech, p) for p in mech.poses]
    if len(cfgs) == 1:
        rng = np.random.default_rng(5)
        ee = mech.end_effector.name
        home = cfgs[0]
        for _ in range(4):
            t = np.concatenate([rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.005, 0.005, 3)])
            M = displaced(home.ee[ee], t, home.reference_point(ee))
            cfgs.append(pm2e_pin.assemble(mech, Pose({ee: M}), start=home, reference=home.reference_local))
    return mech, cfgs


@pytest.fixture(scope="module", params=["mechanism_I.urdf", "griffis_duffy_6ups.urdf"])
def model(request):
    return poses_of(request.param)


def chain_wrench(mech, cfg, chain, tau):
    return chain_screws(mech, cfg, chain).inverse_jacobian.T @ tau


def test_exact_is_the_derivative_of_the_chains_wrench_at_fixed_torques(model):
    mech, cfgs = model
    ee = mech.end_effector.name
    rows = analysis_rows(mech.planar)
    h = 1e-6
    for cfg in cfgs:
        r = cfg.reference_point(ee)
        for chain in mech.chains:
            screws = chain_screws(mech, cfg, chain)
            tau = chain_torques(cfg, screws)
            assert np.abs(tau).max() > 0.1  # preloaded springs: a loading term to check
            L = chain_loading_term(mech, cfg, screws, tau, EXACT)
            fd = np.zeros_like(L)
            for k, row in enumerate(rows):
                W = []
                for sign in (1.0, -1.0):
                    t = np.zeros(6)
                    t[row] = sign * h
                    moved = pm2e_pin.assemble(mech, Pose({ee: displaced(cfg.ee[ee], t, r)}), start=cfg,
                                              reference=cfg.reference_local)
                    W.append(chain_wrench(mech, moved, chain, tau))
                fd[:, k] = -(W[0] - W[1]) / (2 * h)
            # measured: 6.3e-11 relative (h = 1e-6)
            assert np.abs(fd - L).max() < 5e-9 * np.abs(L).max(), (cfg.label, chain.name)


def test_thesis_differs_from_exact_by_the_turning_attachment_vector(model):
    mech, cfgs = model
    ee = mech.end_effector.name
    rows = analysis_rows(mech.planar)
    for cfg in cfgs:
        r = cfg.reference_point(ee)
        for chain in mech.chains:
            screws = chain_screws(mech, cfg, chain)
            tau = chain_torques(cfg, screws)
            W = np.zeros(6)
            W[rows] = screws.inverse_jacobian.T @ tau
            F, a = W[3:], cfg.data.oMf[chain.tip_frame].translation - r
            D = np.zeros((6, 6))
            D[:3, :3] = np.dot(F, a) * np.eye(3) - np.outer(a, F)
            exact = chain_loading_term(mech, cfg, screws, tau, EXACT)
            thesis = chain_loading_term(mech, cfg, screws, tau, THESIS)
            # measured: 4.1e-16 relative to the largest entry
            assert np.abs(exact - thesis - D[np.ix_(rows, rows)]).max() < 4e-14 * np.abs(exact).max()
            assert np.abs(D).max() > 1e-3 * np.abs(exact).max()  # the difference is not negligible


def test_the_base_moment_arm_changes_the_moment_rows_only(model):
    """The base point's moment arm (Sect. 4.2.3) changes the moment a chain's force gives, never the
    force: per chain, only the rotation rows of its loading term differ from the thesis's."""
    mech, cfgs = model
    rot = [i for i, a in enumerate(mech.axes) if a.startswith("r")]
    trans = [i for i, a in enumerate(mech.axes) if not a.startswith("r")]
    for cfg in cfgs[:3]:
        for chain in mech.chains:
            screws = chain_screws(mech, cfg, chain)
            tau = chain_torques(cfg, screws)
            thesis = chain_loading_term(mech, cfg, screws, tau, THESIS)
            diff = chain_loading_term(mech, cfg, screws, tau, THESIS_BASE_ARM) - thesis
            assert np.abs(diff[trans]).max() < 1e-14 * np.abs(thesis).max()  # measured: 2.7e-16
            assert np.abs(diff[np.ix_(rot, rot)]).max() > 1e-3 * np.abs(thesis).max()


def test_no_torque_no_loading_term():
    mech, cfgs = poses_of("mechanism_I.urdf")
    screws = chain_screws(mech, cfgs[0], mech.chains[0])
    zero = np.zeros(len(screws.rows))
    for rule in (THESIS, EXACT, THESIS_BASE_ARM):
        assert not chain_loading_term(mech, cfgs[0], screws, zero, rule).any()


@pytest.mark.parametrize("args, problem", [
    (("exactly", "ee"), "loading: 'exactly' is not one of thesis, exact, none"),
    (("thesis", "tip"), "moment arm: 'tip' is not one of ee, base"),
    (("exact", "base"), "moment arm: the base-point moment arm applies to the thesis loading term only"),
    (("thesis", "ee", "sideways"), "torsion: 'sideways' is not one of"),
])
def test_unknown_options_are_refused(args, problem):
    with pytest.raises(StiffnessError) as exc:
        check_options(*args)
    assert str(exc.value).startswith(problem)


def test_known_options_pass():
    for loading in ("thesis", "exact", "none"):
        check_options(loading, "ee")
    check_options("thesis", "base")
