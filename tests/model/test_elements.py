"""model/elements.py: the element compliances of Eqs. 3.10, 3.12, 3.13 for the beams and cross
flexures of Mechanisms II and IV (read from the files): a beam's tip compliance against an independent
integration of Euler-Bernoulli sections along it, the scaling laws, the Saint-Venant torsion constant
against Roark's approximation, the flexure's stiffness and compliance in closed form, and the order in
which elements sit on a chain."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import MODELS
from lxml import etree

import pm2e_pin
from pm2e_pin.model.elements import (beam_compliance, chain_items, flexure_compliance, flexure_stiffness,
                                     torsion_constant)
from pm2e_pin.model.extension import NS


@pytest.fixture(scope="module", params=["mechanism_II.urdf", "mechanism_IV.urdf"])
def model(request):
    path = MODELS / request.param
    return path, pm2e_pin.load_mechanism(path)


def beams(mech):
    return [e for e in mech.elements if e.kind == "beam"]


def integrated_cantilever(L, E, G, b, h, J, n=8):
    """Tip compliance of a cantilever (x along it, b along y, h along z; twist [dphi; dp] per wrench
    [m; f] at the tip) as the sum of its sections' compliances: a section at s bends and twists under the
    tip wrench carried to it, m_s = m + (L - s) e_x x f, and its rotation moves the tip by
    dphi x (L - s) e_x; axial force stretches it. Gauss-Legendre (exact for these polynomials)."""
    section = np.diag([1 / (G * J), 1 / (E * b * h ** 3 / 12), 1 / (E * b ** 3 * h / 12)])
    s_nodes, weights = np.polynomial.legendre.leggauss(n)
    C = np.zeros((6, 6))
    for u, w in zip(s_nodes, weights):
        s, ds = (u + 1) * L / 2, w * L / 2
        arm = np.array([L - s, 0.0, 0.0])
        X = np.hstack((np.eye(3), np.array([[0, -arm[2], arm[1]], [arm[2], 0, -arm[0]], [-arm[1], arm[0], 0]])))
        # X: the tip wrench [m; f] -> the section's moment m + arm x f; X^T: the section's rotation -> the
        # tip's twist [dphi; dphi x arm]
        C += ds * X.T @ section @ X
    C[3, 3] += L / (E * b * h)
    return C


def test_beam_compliance_is_the_integrated_cantilever(model):
    _, mech = model
    assert beams(mech)
    for el in beams(mech):
        spec = el.spec
        for rule in ("polar", "saint-venant"):
            J = torsion_constant(spec.b, spec.h, rule)
            C = beam_compliance(spec, rule)
            ref = integrated_cantilever(spec.length, spec.E, spec.G, spec.b, spec.h, J)
            assert np.abs(C - ref).max() < 1e-14 * np.abs(ref).max()  # measured: 1.3e-16 relative
            assert np.abs(C - C.T).max() < 1e-15 * np.abs(C).max()
        assert np.array_equal(el.compliance(), beam_compliance(spec))  # the file's torsion rule


def test_beam_scaling_laws(model):
    """Bending C ~ L^3 / (E b h^3) (deflection along z under f_z), ~ L^3 / (E b^3 h) along y; axial
    ~ L / (E b h); torsion ~ L / G."""
    _, mech = model
    spec = beams(mech)[0].spec
    C0 = beam_compliance(spec)
    for change, ratios in [
        ({"length": 2 * spec.length}, {5: 8.0, 4: 8.0, 3: 2.0, 0: 2.0}),
        ({"h": 2 * spec.h}, {5: 1 / 8, 4: 1 / 2, 3: 1 / 2}),
        ({"b": 2 * spec.b}, {5: 1 / 2, 4: 1 / 8, 3: 1 / 2}),
        ({"E": 3 * spec.E}, {5: 1 / 3, 4: 1 / 3, 3: 1 / 3, 1: 1 / 3, 0: 1.0}),
        ({"G": 3 * spec.G}, {0: 1 / 3, 5: 1.0}),
    ]:
        C = beam_compliance(dataclasses.replace(spec, **change))
        for i, ratio in ratios.items():
            assert C[i, i] / C0[i, i] == pytest.approx(ratio, rel=1e-12), (change, i)


def test_saint_venant_torsion_constant():
    """Against Roark's J = a^3 c [1/3 - 0.21 (a/c)(1 - (a/c)^4 / 12)] (an approximation: measured within
    0.18 %, the square the worst), the square's 0.1406 a^4, and the thesis's 3 x 16 mm links: 8.35x below
    the polar moment."""
    for a, c in [(0.003, 0.016), (0.002, 0.009), (0.01, 0.01), (0.001, 0.05)]:
        roark = a ** 3 * c * (1 / 3 - 0.21 * (a / c) * (1 - (a / c) ** 4 / 12))
        assert torsion_constant(a, c, "saint-venant") == pytest.approx(roark, rel=5e-3)
        assert torsion_constant(c, a, "saint-venant") == torsion_constant(a, c, "saint-venant")
    assert torsion_constant(0.01, 0.01, "saint-venant") == pytest.approx(0.1406e-8, rel=1e-3)
    ratio = torsion_constant(0.003, 0.016, "polar") / torsion_constant(0.003, 0.016, "saint-venant")
    assert round(ratio, 2) == 8.35
    with pytest.raises(ValueError, match="torsion rule 'warped'"):
        torsion_constant(0.003, 0.016, "warped")


def test_flexures_are_the_files_with_eqs_3_10_and_3_13(model):
    """Every <pm2e:cross_flexure> of the file: its joint's stiffness is Eq. 3.10 of the file's numbers,
    (w/t - 0.373) 4 G t^4 / (3 L); its compliance the reciprocals of 8EI/L, 24EI/L^3, 2AE/L, zero about
    the joint axis (y)."""
    path, mech = model
    declared = etree.parse(str(path)).getroot().findall(f"{{{NS}}}cross_flexure")
    assert declared
    by_name = {e.name: e for e in mech.elements if e.kind == "cross_flexure"}
    assert sorted(by_name) == sorted(el.get("name") for el in declared)
    for el in declared:
        w, t, L, E, G = (float(el.get(k)) for k in ("w", "t", "L", "E", "G"))
        k = (w / t - 0.373) * 4 * G * t ** 4 / (3 * L)
        spec = by_name[el.get("name")].spec
        assert flexure_stiffness(spec) == pytest.approx(k, rel=1e-14)
        assert mech.joint(el.get("joint")).role.stiffness == pytest.approx(k, rel=1e-14)
        I_ = (w * t ** 3 + t * w ** 3 - t ** 4) / 12
        A = 2 * w * t - t ** 2
        expected = np.diag([L / (8 * E * I_), 0.0, L / (8 * E * I_), L ** 3 / (24 * E * I_), L / (2 * A * E),
                            L ** 3 / (24 * E * I_)])
        assert np.abs(flexure_compliance(spec) - expected).max() <= 1e-14 * expected.max()


def test_elements_sit_on_their_chains_in_order(model):
    """Each leg of Mechanisms II and IV, from its base: joint r1, the first link's beam, the flexure
    (on r2's parent side), r2, the second link's beam, the joints after it; each element on the chain the file's link
    or joint belongs to."""
    _, mech = model
    for chain in mech.chains:
        if not chain.name.startswith("leg"):
            continue
        items = chain_items(mech.model, chain, mech.elements_of(chain))
        names = [f"j{item}" if kind == "joint" else item.name for kind, item in items]
        leg = chain.name
        rest = [f"j{k}" for k in range(2, len(chain.joints))]  # r3 (and Mechanism IV leg2's r4)
        assert names == ["j0", f"{leg}_link1_beam", f"{leg}_flexure", "j1", f"{leg}_link2_beam", *rest]
        assert all(e.chain == leg for e in mech.elements_of(chain))
