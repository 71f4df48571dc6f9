"""statics/pm2e_jacobian.py (Ch. 5): M_t maps the two end-effector twists onto every terminal link's
twist (Eqs. 5.47-5.50), J^-1 = J_n^-1 M_t every joint's rate (Eq. 5.52), both against central
differences of the re-assembled mechanism; the compliance ratios of internal chains in series
(Eq. 5.46); the end-effector wrenches M_t^T W_n (Eq. 5.62) against the elastic model's equilibrium."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.labelled import analysis_rows
from pm2e_pin.model.poses import Pose, displaced
from pm2e_pin.statics.pm2e_jacobian import (analysis_point, ee_wrenches_at_origin, leg_wrenches, pm2e_axes,
                                            pm2e_inverse_jacobian, pm2e_jacobian)
from pm2e_pin.statics.tangent import held_equilibrium
from pm2e_pin.statics.options import AnalysisOptions

H = 1e-6
#: full-mobility internal loops (M_t is kinematic), and the relative error of central differences of the
#: re-assembly measured with h = 1e-6 (the five-leg PM2E's assembly is solved to about 1e-13 m)
RIGID_PM2ES = {"mechanism_III.urdf": 4e-11, "pm2e_five_legs.urdf": 7.5e-9}


def origin_twist(before: pin.SE3, after: pin.SE3, rows) -> np.ndarray:
    """The displacement before -> after as a twist at the world origin (rotation; motion of the body
    point at the origin), analysis rows."""
    D = after * before.inverse()
    return np.concatenate([pin.log3(D.rotation), D.translation])[rows]


def central_differences(mech, cfg, measure, angles=None):
    """d measure / d[t_e1; t_e2] (end-effector twists at the world origin) by re-assembly; ``angles``: a
    mask of the measured entries that are angles (their differences wrapped to (-pi, pi])."""
    rows = analysis_rows(mech.planar)
    dim, ees = len(rows), list(mech.end_effectors)
    cols = []
    for k in range(len(ees) * dim):
        out = []
        for sign in (1.0, -1.0):
            x = np.zeros(len(ees) * dim)
            x[k] = sign * H
            placements = {}
            for e, name in enumerate(ees):
                t = np.zeros(6)
                t[rows] = x[e * dim:(e + 1) * dim]
                placements[name] = displaced(cfg.ee[name], t, np.zeros(3))
            moved = pm2e_pin.assemble(mech, Pose(placements), start=cfg, reference=cfg.reference_local)
            out.append(measure(moved))
        d = out[0] - out[1]
        if angles is not None:
            d = np.where(angles, np.angle(np.exp(1j * d)), d)
        cols.append(d / (2 * H))
    return np.column_stack(cols)


@pytest.fixture(scope="module", params=list(RIGID_PM2ES))
def rigid_pm2e(request):
    mech = pm2e_pin.load_mechanism(MODELS / request.param)
    return mech, [pm2e_pin.assemble(mech, p) for p in list(mech.poses)[:3]], RIGID_PM2ES[request.param]


def test_M_t_is_the_terminal_links_motion(rigid_pm2e):
    mech, cfgs, measured = rigid_pm2e
    rows = analysis_rows(mech.planar)
    for cfg in cfgs:
        jac = pm2e_jacobian(mech, cfg)
        links = jac.graph.terminal_links
        assert len(links) > 2 and set(jac.position) == set(links) - set(jac.graph.ee_links)
        frames = [mech.bodies[b].frame_id for b in links]
        fd = central_differences(mech, cfg, lambda c: np.concatenate(
            [origin_twist(cfg.data.oMf[f], c.data.oMf[f], rows) for f in frames]))
        Mt = jac.M_t
        assert Mt.shape == (len(links) * len(rows), 2 * len(rows))
        assert np.abs(fd - Mt).max() < 50 * measured * np.abs(Mt).max()
        # EE1's block row is [I, 0], EE2's [0, I]
        dim = len(rows)
        assert np.array_equal(jac.B(jac.graph.ee_links[0]), np.hstack((np.eye(dim), np.zeros((dim, dim)))))
        assert np.array_equal(jac.B(jac.graph.ee_links[1]), np.hstack((np.zeros((dim, dim)), np.eye(dim))))


def test_J_inverse_is_every_joints_rate(rigid_pm2e):
    """The rows of J^-1 = J_n^-1 M_t of every real joint (legs and internal chains) are its rates per
    end-effector twist; the rows' labels name the joints (and an internal chain's constrained
    coordinates), its columns e1.* and e2.*."""
    mech, cfgs, measured = rigid_pm2e
    for cfg in cfgs[:2]:
        Jinv = pm2e_inverse_jacobian(mech, cfg)
        assert Jinv.cols == pm2e_axes(mech, pm2e_jacobian(mech, cfg).graph)
        assert Jinv.cols[0].startswith("e1.") and Jinv.cols[-1].startswith("e2.")
        names = {j.name for j in mech.joints}
        real = [i for i, label in enumerate(Jinv.rows) if label in names]
        assert sorted(Jinv.rows[i] for i in real) == sorted(names)  # each joint once
        assert all(".constrained" in Jinv.rows[i] for i in set(range(len(Jinv.rows))) - set(real))
        idx = [mech.joint(Jinv.rows[i]).idx_q for i in real]
        revolute = np.array([mech.joint(Jinv.rows[i]).kind == "revolute" for i in real])
        fd = central_differences(mech, cfg, lambda c: c.q[idx], revolute)
        J = Jinv.values[real]
        assert np.abs(fd - J).max() < 50 * measured * np.abs(J).max()


def test_ee_wrenches_are_the_elastic_models_at_the_rigid_assembly(rigid_pm2e):
    """[W_e1; W_e2] = M_t^T W_n, W_n the legs' spring wrenches on the terminal links (Eq. 5.62), equals
    the wrenches the elastic model's equilibrium (the end-effectors held, nothing to deform) applies on
    the end-effectors, at the world origin."""
    mech, cfgs, measured = rigid_pm2e
    for cfg in cfgs:
        jac = pm2e_jacobian(mech, cfg)
        assert not analysis_point(mech, cfg).any()  # a PM2E's screws at the world origin
        W = ee_wrenches_at_origin(jac, leg_wrenches(cfg, jac))
        eq = held_equilibrium(mech, cfg, AnalysisOptions(structural=False))
        W_el = eq.wrenches()[0]
        assert np.abs(W - W_el).max() < 1e-13 * np.abs(W).max(), (W, W_el)  # measured: 8e-15


def test_compliance_ratios_share_the_constrained_motion():
    """Mechanism IV: internal chains with constrained directions (flexures in series); each end-effector
    chain's ratios M_q,l = C_l (sum C_m)^-1 add up to I, with eigenvalues in [0, 1] (each chain's share
    of the constrained motion), and C_l symmetric positive semi-definite."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    for pose in list(mech.poses)[:3]:
        jac = pm2e_jacobian(mech, pm2e_pin.assemble(mech, pose))
        for ks in jac.ee_chains:
            n_c = ks.twists.shape[0] - ks.connectivity
            assert n_c > 0 and len(ks.compliance_ratios) == len(ks.chain.steps)
            total = sum(ks.compliance_ratios)
            assert np.abs(total - np.eye(n_c)).max() < 3e-14  # measured: 2.9e-15
            for M, C in zip(ks.compliance_ratios, ks.constrained_compliance):
                assert np.abs(C - C.T).max() < 1e-14 * np.abs(C).max()  # measured: 1.1e-16
                assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()
                ev = np.linalg.eigvals(M)
                assert np.abs(ev.imag).max() < 1e-12 and ev.real.min() > -1e-12 and ev.real.max() < 1 + 1e-12
            # the selector after every step takes the whole chain: P of EE2 is I
            assert np.abs(ks.twists @ ks.selector(len(ks.chain.steps)) @ ks.inverse_jacobian
                          - np.eye(ks.twists.shape[0])).max() < 3e-14  # measured: 2.2e-15


def test_a_pm_has_M_t_identity_and_its_reference_point():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    cfg = pm2e_pin.assemble(mech, "I-c")
    jac = pm2e_jacobian(mech, cfg)
    assert np.array_equal(jac.M_t, np.eye(3))
    assert np.array_equal(analysis_point(mech, cfg), cfg.reference_point("ee"))
    assert pm2e_axes(mech, jac.graph) == ("rz", "x", "y")
