"""Structural compliance: element models, the series sum per leg, and an independent frame model."""
from __future__ import annotations

import math

import frame_model as fm
import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.model.elements import beam_compliance, flexure_compliance, flexure_stiffness, torsion_constant
from pm2e_pin.model.extension import Beam, CrossFlexure
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.structural import chain_compliance
from pm2e_pin.studies.published import TABLE_3_2

LINK = Beam("l", "link", (0, 0, 0), (0, 0, 0), 0.135, 0.003, 0.016, 1.95e9, 740e6, "polar")
FLEXURE = CrossFlexure("f", "j", 0.009, 0.002, 0.040, 1.95e9, 740e6)


def test_eq_3_10_cross_flexure_stiffness():
    assert math.isclose(flexure_stiffness(FLEXURE), (9 / 2 - 0.373) * 4 * 740e6 * 0.002 ** 4 / (3 * 0.040))
    assert round(flexure_stiffness(FLEXURE), 3) == 1.629


def test_eq_3_12_beam_compliance_entries():
    C = beam_compliance(LINK)
    L, E, G, b, h = 0.135, 1.95e9, 740e6, 0.003, 0.016
    Iy, Iz, Ix = b * h ** 3 / 12, b ** 3 * h / 12, b * h * (h ** 2 + b ** 2) / 12
    assert math.isclose(C[0, 0], L / (G * Ix))
    assert math.isclose(C[1, 5], -L ** 2 / (2 * E * Iy)) and math.isclose(C[2, 4], L ** 2 / (2 * E * Iz))
    assert math.isclose(C[3, 3], L / (b * h * E))
    assert math.isclose(C[4, 4], L ** 3 / (3 * E * Iz)) and math.isclose(C[5, 5], L ** 3 / (3 * E * Iy))
    assert np.allclose(C, C.T) and np.linalg.eigvalsh(C).min() > 0


def test_eq_3_13_is_read_as_stiffnesses():
    """THESIS-NOTES: the printed entries are stiffnesses; the compliance is their reciprocal."""
    C = flexure_compliance(FLEXURE)
    E, L = 1.95e9, 0.040
    I_f = (0.009 * 0.002 ** 3 + 0.002 * 0.009 ** 3 - 0.002 ** 4) / 12
    A = 2 * 0.009 * 0.002 - 0.002 ** 2
    assert np.allclose(np.diag(C), [L / (8 * E * I_f), 0, L / (8 * E * I_f), L ** 3 / (24 * E * I_f), L / (2 * A * E),
                                    L ** 3 / (24 * E * I_f)])


def test_torsion_constant_polar_against_saint_venant():
    """THESIS-NOTES: for 3 x 16 mm, I_x = 1.06e-9 m^4 and the Saint-Venant constant 1.27e-10 (8.35x)."""
    polar, sv = torsion_constant(0.003, 0.016, "polar"), torsion_constant(0.003, 0.016, "saint-venant")
    assert round(polar, 11) == 1.06e-9 and round(sv, 12) == 1.27e-10
    assert round(polar / sv, 2) == 8.35
    # a square section: J = 0.1406 a^4 (Timoshenko)
    assert round(torsion_constant(1.0, 1.0, "saint-venant"), 4) == 0.1406


@pytest.mark.parametrize("pose", ["II-a", "II-d"])
def test_one_leg_locked_equals_virtual_work_frame_model(mech_II, pose):
    """Eq. 2.37 (adjoint sum) against the complementary energy of the same beams, to 1e-6."""
    cfg = pm2e_pin.assemble(mech_II, pose)
    r = cfg.reference_point("ee")
    for i, chain in enumerate(mech_II.chains, start=1):
        C_pkg = chain_compliance(mech_II.model, cfg.data, mech_II.elements_of(chain), r)
        C_fm = fm.leg_locked_compliance(i, TABLE_3_2[pose], r, fm.polar_moment(0.003, 0.016))
        assert np.abs(C_pkg - C_fm).max() <= 1e-6 * np.abs(C_fm).max(), chain.name


@pytest.mark.parametrize("pose", sorted(TABLE_3_2))
def test_unloaded_K_with_structural_compliance_equals_frame_model(mech_II, pose):
    """The whole mechanism, hinges released by the force method, within 1 % (THESIS-NOTES: 1e-12)."""
    cfg = pm2e_pin.assemble(mech_II, pose)
    r = cfg.reference_point("ee")
    K_pkg = stiffness(mech_II, cfg, "none", structural=True).K.values
    K_fm = sum(fm.leg_stiffness_with_hinges(i, TABLE_3_2[pose], r, fm.polar_moment(0.003, 0.016))
               for i in (1, 2, 3))
    assert np.abs(K_pkg - K_fm).max() <= 0.01 * np.abs(K_fm).max()
    assert np.abs(K_pkg - K_fm).max() <= 1e-8 * np.abs(K_fm).max()  # in fact to round-off


def test_saint_venant_torsion_softens_mechanism_II(mech_II):
    """THESIS-NOTES: K(y,y) with structural compliance at II-a drops by about 32 % (to about 218 N/m)."""
    cfg = pm2e_pin.assemble(mech_II, "II-a")
    polar = stiffness(mech_II, cfg, "thesis", structural=True).K
    sv = stiffness(mech_II, cfg, "thesis", structural=True, torsion="saint-venant").K
    assert round(polar["y", "y"]) == 319 and round(sv["y", "y"]) == 218
    assert round(1 - sv["y", "y"] / polar["y", "y"], 2) == 0.32


def test_structural_compliance_needs_elements_in_constrained_directions(tmp_path):
    src = (pm2e_pin_models() / "mechanism_II.urdf").read_text()
    import re
    stripped = re.sub(r"<pm2e:(beam|cross_flexure)[^>]*?(/>|>.*?</pm2e:beam>)", "", src, flags=re.S)
    stripped = stripped.replace('role="passive_compliant" rest=', 'role="passive_compliant" stiffness="1.6" rest=')
    f = tmp_path / "bare.urdf"
    f.write_text(stripped)
    mech = pm2e_pin.load_mechanism(f)
    cfg = pm2e_pin.assemble(mech, "II-a")
    with pytest.raises(pm2e_pin.StiffnessError, match=r"chain 'leg1'.*3 constrained direction\(s\)"):
        stiffness(mech, cfg, structural=True)
    assert stiffness(mech, cfg, structural=False).K.values.shape == (6, 6)


def pm2e_pin_models():
    from conftest import MODELS
    return MODELS
