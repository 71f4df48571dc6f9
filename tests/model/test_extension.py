"""model/extension.py: the pm2e elements as data: a coupling's polynomial and its derivatives (against
central differences), a tendon's length, the pairs closures leave free, which roles are elastic, and the
structural elements of Mechanism II's file."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from lxml import etree

import pm2e_pin
from pm2e_pin.model.extension import LOOP_TYPES, NS, ROLES, Coupling, JointRole, Loop, TendonSpring


def test_coupling_value_and_derivatives():
    """q = sum_k c_k (q_to - to_ref)^k + joint_ref, MuJoCo's joint equality; derivatives by central
    differences over random values (h = 1e-5)."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        coef = tuple(rng.uniform(-2, 2, rng.integers(1, 6)))
        c = Coupling("c", "a", "b", coef, joint_ref=rng.uniform(-1, 1), to_ref=rng.uniform(-1, 1))
        x = rng.uniform(-1, 1, 7)
        d = x - c.to_ref
        direct = sum(ck * d ** k for k, ck in enumerate(coef)) + c.joint_ref
        assert np.abs(c.value(x) - direct).max() < 1e-13  # measured: 1.8e-15
        h = 1e-5
        for order in (1, 2):
            fd = (c.value(x + h, order - 1) - c.value(x - h, order - 1)) / (2 * h)
            assert np.abs(c.value(x, order) - fd).max() < 2e-8  # measured: 1.1e-9
        assert isinstance(c.value(0.2), float)


def test_a_coupling_without_a_partner_holds_its_joint():
    c = Coupling("hold", "a", None, (0.25,), joint_ref=0.5)
    assert c.value(3.0) == pytest.approx(0.75) and c.value(np.zeros(3), 1).tolist() == [0.0, 0.0, 0.0]


def test_tendon_length():
    t = TendonSpring("t", (("a", 2.0), ("b", -0.5)), 10.0)
    assert t.length({"a": 0.1, "b": 0.4, "c": 9.0}) == pytest.approx(2 * 0.1 - 0.5 * 0.4, rel=1e-15)


def test_closure_pairs_and_elastic_roles():
    assert {k: Loop("l", k, "a", "b").pair_dofs for k in LOOP_TYPES} == {"weld": 0, "planar": 0, "ball": 3,
                                                                          "point": 1}
    assert {r: JointRole("j", r).elastic for r in ROLES} == {"actuated": True, "passive_compliant": True,
                                                              "zero_stiffness": False, "locked": False}


def test_mechanism_II_structural_elements_are_its_files():
    path = MODELS / "mechanism_II.urdf"
    mech = pm2e_pin.load_mechanism(path)
    ext = mech.source.extension
    raw = etree.parse(str(path)).getroot()
    names = [el.get("name") for tag in ("beam", "cross_flexure", "compliance") for el in raw.iter(f"{{{NS}}}{tag}")]
    assert [e.name for e in ext.structural_elements] == names
    for beam, el in zip(ext.beams, raw.iter(f"{{{NS}}}beam")):
        assert (beam.link, beam.length, beam.b, beam.h, beam.E, beam.G, beam.torsion) == (
            el.get("link"), *(float(el.get(k)) for k in ("length", "b", "h", "E", "G")), el.get("torsion"))
        assert beam.xyz == tuple(float(v) for v in el.find(f"{{{NS}}}origin").get("xyz").split())
