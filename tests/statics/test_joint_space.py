"""statics/joint_space.py: joint torques tau = -k (q - rest) (docs/architecture.md "Conventions", Eq.
2.27) and a chain's stiffness in elastic joint space: diag(k) for springs and actuators (Eq. 3.18),
with the structural compliance in series where the chain has elements (Eqs. 2.36-2.39)."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from lxml import etree

import pm2e_pin
from pm2e_pin.errors import StiffnessError
from pm2e_pin.kinematics.jacobians import chain_screws
from pm2e_pin.model.extension import NS
from pm2e_pin.statics.joint_space import (chain_torques, elastic_joint_stiffness, kinematic_compliance,
                                          spring_torques)
from pm2e_pin.statics.structural import chain_compliance
from pm2e_pin.statics.options import AnalysisOptions


def declared_joints(path):
    """name -> (role, stiffness, rest) as the file's <pm2e:joint> elements give them."""
    out = {}
    for el in etree.parse(str(path)).getroot().iter(f"{{{NS}}}joint"):
        k, rest = el.get("stiffness"), el.get("rest")
        out[el.get("name")] = (el.get("role"), k and float(k), rest and float(rest))
    return out


@pytest.fixture(scope="module")
def mech_I():
    return pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")


def test_spring_torques_oppose_the_extension(mech_I):
    """Mechanism I at all its poses: each prismatic spring's torque is -k (q - rest) with k and rest from
    the file (114.2 N/m, 0.092 m), zero for the zero-stiffness revolutes; a leg longer than the spring's
    free length is pulled back (tau < 0)."""
    declared = declared_joints(MODELS / "mechanism_I.urdf")
    signs = set()
    for pose in mech_I.poses:
        cfg = pm2e_pin.assemble(mech_I, pose)
        for chain in mech_I.chains:
            tau = spring_torques(cfg, chain)
            for t, j in zip(tau, chain.joints):
                role, k, rest = declared[j.name]
                q = cfg.q[j.idx_q]
                if role == "zero_stiffness":
                    assert t == 0.0
                else:
                    assert abs(t - (-k * (q - rest))) <= 1e-12 * k * abs(q - rest)  # the same product
                    assert np.sign(t) == -np.sign(q - rest)
                    signs.add(np.sign(t))
            screws = chain_screws(mech_I, cfg, chain)
            full = chain_torques(cfg, screws)
            assert np.array_equal(full[:len(tau)], tau) and not full[len(tau):].any()  # virtual joints: none
    assert signs == {-1.0, 1.0} or signs == {-1.0}  # the poses stretch the springs (rest 0.092 m)


@pytest.mark.parametrize("model", ["mechanism_I.urdf", "griffis_duffy_6ups.urdf", "five_bar.urdf", "delta.urdf"])
def test_stiffness_without_elements_is_diag_k(model):
    """Chains without elements: K_qe = diag(k) of the elastic joints (the file's stiffness), zeros in
    the virtual joints; K_qe,k^-1 = diag(1/k)."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    declared = declared_joints(MODELS / model)
    cfg = pm2e_pin.assemble(mech, next(iter(mech.poses)))
    for chain in mech.chains:
        screws = chain_screws(mech, cfg, chain)
        k = [declared[j.name][1] for j in chain.joints if j.role.elastic]
        assert k and None not in k
        nv = len(screws.rows) - screws.connectivity
        for structural in (False, True):
            K = elastic_joint_stiffness(mech, cfg, screws, AnalysisOptions(structural=structural))
            assert np.array_equal(K, np.diag(k + [0.0] * nv))
        assert np.array_equal(kinematic_compliance(screws), np.diag([1 / v for v in k] + [0.0] * nv))


@pytest.mark.parametrize("model", ["mechanism_II.urdf", "three_rps.urdf", "rrr_1dof.urdf"])
def test_structural_compliance_in_series(model):
    """Chains with elements (constrained directions): K_qe^-1 - K_qe,k^-1 is the chain's structural
    compliance at the reference point mapped to elastic joint space, J_e^-1 C_s J_e^-T (Eq. 2.39), and
    K_qe is symmetric positive definite; without structure, the virtual joints carry nothing."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    for pose in list(mech.poses)[:3]:
        cfg = pm2e_pin.assemble(mech, pose)
        for chain in mech.chains:
            screws = chain_screws(mech, cfg, chain)
            nv = len(screws.rows) - screws.connectivity
            assert nv > 0
            K = elastic_joint_stiffness(mech, cfg, screws)
            assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
            assert np.linalg.eigvalsh((K + K.T) / 2).min() > 0
            Je = screws.elastic_inverse_jacobian
            rows = list(screws.rows)
            Cs = chain_compliance(mech.model, cfg.data, mech.elements_of(chain), screws.reference)[np.ix_(rows, rows)]
            series = np.linalg.inv(K) - kinematic_compliance(screws)
            mapped = Je @ Cs @ Je.T
            assert np.abs(series - mapped).max() < 1e-13 * np.abs(mapped).max()  # measured: 4e-15 relative
            rigid = elastic_joint_stiffness(mech, cfg, screws, AnalysisOptions(structural=False))
            assert not rigid[:, -nv:].any() and not rigid[-nv:].any()


def test_constrained_directions_without_elements_are_refused_by_name():
    """The MJCF 3-RPS has a constrained direction per leg and no structural elements: the structural
    K_qe would be infinite, so it is refused naming the file and the chain."""
    path = MODELS / "three_rps.mjcf.xml"
    mech = pm2e_pin.load_mechanism(path)
    cfg = pm2e_pin.assemble(mech, next(iter(mech.poses)))
    chain = mech.chains[0]
    screws = chain_screws(mech, cfg, chain)
    with pytest.raises(StiffnessError) as exc:
        elastic_joint_stiffness(mech, cfg, screws)
    assert str(exc.value).startswith(f"{path}: chain '{chain.name}': has 1 constrained direction(s) but no "
                                     "structural compliance")
