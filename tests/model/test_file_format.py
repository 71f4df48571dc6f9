"""The model format: bundled files load everywhere, and bad files give one clear line."""
from __future__ import annotations

import subprocess
import sys

import pinocchio as pin
import pytest
import yourdfpy
from conftest import MODELS, ROOT
from lxml import etree
from support import MINI

import pm2e_pin
from pm2e_pin.model.extension import NS

URDFS = sorted(MODELS.glob("*.urdf"))
def test_bundled_models_are_generated_from_their_parameters():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_models.py"), "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_generator_check_forgives_round_off_only():
    sys.path.insert(0, str(ROOT / "scripts"))
    from generate_models import same_by_value
    text = '<joint name="leg1_motor" rest="0.47608069548516574" seed="0.48" xyz="0 -1e-6 2"/>'
    assert same_by_value(text, text.replace("0.47608069548516574", "0.4760806954851655"))  # the last digit
    assert same_by_value(text, text.replace('"0 ', '"1e-17 '))  # a value that cancels to about zero
    assert not same_by_value(text, text.replace("0.47608069548516574", "0.4760806954"))  # a real change
    assert not same_by_value(text, text.replace("-1e-6", "-2e-6"))
    assert not same_by_value(text, text.replace("leg1_motor", "leg2_motor"))  # a name
    assert not same_by_value(text, text.replace("rest=", "free="))  # the structure
    assert not same_by_value(text, text.replace(" 2\"", " 2 3\""))  # one number more


@pytest.mark.parametrize("path", URDFS, ids=lambda p: p.name)
def test_bundled_model_loads_in_plain_pinocchio_and_yourdfpy(path):
    model = pin.buildModelFromUrdf(str(path))
    assert model.njoints > 1
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    assert len(robot.robot.joints) == len(etree.parse(str(path)).getroot().findall("joint"))
    mech = pm2e_pin.load_mechanism(path)
    assert mech.chains and mech.poses


def test_bundled_models_are_at_least_three():
    assert {p.name for p in URDFS} >= {"mechanism_I.urdf", "griffis_duffy_3rpr.urdf", "griffis_duffy_6ups.urdf"}


def test_named_poses_of_the_bundled_models(mech_I, gd_3rpr, gd_6ups):
    assert list(mech_I.poses) == ["I-a", "I-b", "I-c", "I-d", "I-e", "I-f", "I-g", "I-h"]
    assert list(gd_3rpr.poses) == ["GD"] and list(gd_6ups.poses) == ["GD"]


def test_extension_is_read(tmp_path):
    f = tmp_path / "mini.urdf"
    f.write_text(MINI)
    mech = pm2e_pin.load_mechanism(f)
    assert mech.planar
    (chain,) = mech.chains
    assert [j.name for j in chain.joints] == ["j1", "j2"]
    assert chain.joints[1].role.stiffness == 100 and chain.joints[1].role.rest == 0.05
    assert chain.start == "base" and chain.end == "ee"


def _write(path, text):
    path.write_text(text)
    return path


def _broken(tmp_path, old, new, name="broken.urdf"):
    assert old in MINI
    f = tmp_path / name
    f.write_text(MINI.replace(old, new))
    return f


BAD = [
    ("not xml", lambda t: _write(t / "x.urdf", "<robot><link name='a'></robot>"),
     r"x\.urdf: line \d+: not well-formed XML"),
    ("loop to a missing link", lambda t: _broken(t, 'to="ee_a"', 'to="nowhere"'),
     r"broken\.urdf: line \d+: <pm2e:loop name=\"leg\">: to 'nowhere' is not a link"),
    ("two parent joints", lambda t: _broken(t, '<pm2e:mechanism', '<joint name="extra" type="fixed"><parent '
                                            'link="ee"/><child link="tip"/></joint>\n  <pm2e:mechanism'),
     r"broken\.urdf: <link name=\"tip\">: has two parent joints"),
    ("joint with no role", lambda t: _broken(t, '<pm2e:joint name="j1" role="zero_stiffness"/>', ""),
     r"<joint name=\"j1\">: has no role: add <pm2e:joint"),
    ("role attribute missing", lambda t: _broken(t, 'name="j1" role="zero_stiffness"', 'name="j1"'),
     r"<pm2e:joint name=\"j1\">: joint has no role"),
    ("negative stiffness", lambda t: _broken(t, 'stiffness="100"', 'stiffness="-3"'),
     r"<pm2e:joint name=\"j2\">: negative stiffness -3"),
    ("missing stiffness", lambda t: _broken(t, 'stiffness="100" ', ''),
     r"<pm2e:joint name=\"j2\">: passive_compliant joint needs a stiffness"),
    ("unknown role", lambda t: _broken(t, 'role="zero_stiffness"', 'role="floppy"'),
     r"role 'floppy' is not one of"),
    ("unknown element", lambda t: _broken(t, '<pm2e:mechanism planar="true"/>', '<pm2e:mechanisms/>'),
     r"unknown element <pm2e:mechanisms>"),
    ("role for a missing joint", lambda t: _broken(t, 'name="j1" role', 'name="j9" role'),
     r"joint 'j9' is not a joint of the URDF"),
    ("wrong namespace", lambda t: _broken(t, NS, "http://example.com/other"),
     r"the pm2e prefix is bound to 'http://example.com/other'"),
    ("missing file", lambda t: t / "absent.urdf", r"absent\.urdf: file not found"),
]


@pytest.mark.parametrize("case, make, message", BAD, ids=[b[0] for b in BAD])
def test_bad_model_raises_a_model_error_naming_file_and_element(tmp_path, case, make, message):
    path = make(tmp_path)
    with pytest.raises(pm2e_pin.ModelError, match=message):
        pm2e_pin.load_mechanism(path)


def test_entities_are_not_resolved(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("SECRET")
    f = tmp_path / "xxe.urdf"
    f.write_text(f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file://{secret}">]>'
                 + MINI.split("?>", 1)[1].replace('name="mini"', 'name="&x;"'))
    try:
        mech = pm2e_pin.load_mechanism(f)
    except pm2e_pin.ModelError:
        return
    assert "SECRET" not in mech.name


# ----------------------------------------------------------------------------- structural elements

RRR = (MODELS / "rrr_1dof.urdf").read_text()
MECH_II = (MODELS / "mechanism_II.urdf").read_text()
BEAM = '<pm2e:beam name="leg1_link1_beam" link="leg1_link1" length="0.135" b="0.004"'
BEARING = ('values="0.005 0 0 0 0 0 0 1e-06 0 0 0 0 0 0 0.005 0 0 0 0 0 0 2e-06 0 0 0 0 0 0 2e-06 0 0 0 0 0 '
           '0 2e-06"')
FLEX = '<pm2e:cross_flexure name="leg1_flexure" joint="leg1_r2"'

BAD_STRUCTURAL = [
    ("beam with zero length", RRR, BEAM, BEAM.replace('length="0.135"', 'length="0"'),
     r'<pm2e:beam name="leg1_link1_beam">: length=0 must be positive'),
    ("beam with negative side", RRR, BEAM, BEAM.replace('b="0.004"', 'b="-0.004"'),
     r'<pm2e:beam name="leg1_link1_beam">: b=-0.004 must be positive'),
    ("beam with zero modulus", RRR, 'E="70000000000.0" nu="0.33" torsion="saint-venant">\n    <pm2e:origin xyz="0.135',
     'E="0" nu="0.33" torsion="saint-venant">\n    <pm2e:origin xyz="0.135', r"E=0 must be positive"),
    ("beam with G and nu", RRR, 'nu="0.33"', 'nu="0.33" G="1e9"', r"give exactly one of G= .* or nu="),
    ("unknown torsion rule", RRR, 'torsion="saint-venant"', 'torsion="warping"', r"torsion='warping' is not one of"),
    ("compliance not symmetric", RRR, BEARING, BEARING.replace('values="0.005 0 ', 'values="0.005 1e-4 '),
     r'<pm2e:compliance name="leg1_joint2_bearing">: the compliance matrix is not symmetric'),
    ("compliance not positive definite", RRR, BEARING, BEARING.replace('values="0.005 ', 'values="-0.005 '),
     r'<pm2e:compliance name="leg1_joint2_bearing">: the compliance matrix is not positive definite'),
    ("compliance with 35 numbers", RRR, BEARING, BEARING.replace(' 2e-06"', '"'), r"needs 36 numbers"),
    ("element on the end-effector", RRR, 'link="leg1_link1" values=', 'link="platform" values=',
     r"link 'platform' is not a link of a chain"),
    ("flexure on a joint with a stiffness", MECH_II, 'name="leg1_r2" role="passive_compliant" rest=',
     'name="leg1_r2" role="passive_compliant" stiffness="2" rest=', r"has stiffness=2 and a cross flexure"),
    ("flexure on a missing joint", MECH_II, FLEX, FLEX.replace('joint="leg1_r2"', 'joint="leg9_r2"'),
     r"joint 'leg9_r2' must have role passive_compliant"),
    ("unknown structural element", MECH_II, FLEX, FLEX.replace("cross_flexure", "cross_flexure_x"),
     r"unknown element <pm2e:cross_flexure_x>"),
]


@pytest.mark.parametrize("case, text, old, new, message", BAD_STRUCTURAL, ids=[b[0] for b in BAD_STRUCTURAL])
def test_bad_structural_element_names_the_element(tmp_path, case, text, old, new, message):
    assert old in text, old
    f = tmp_path / "bad.urdf"
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(pm2e_pin.ModelError, match=message):
        pm2e_pin.load_mechanism(f)


def test_compliant_joint_needs_a_stiffness_or_a_flexure(tmp_path):
    import re
    f = tmp_path / "noflex.urdf"
    f.write_text(re.sub(r'\s*<pm2e:cross_flexure name="leg1_flexure"[^>]*/>', "", MECH_II))
    with pytest.raises(pm2e_pin.ModelError, match=r'<pm2e:joint name="leg1_r2">: passive_compliant joint needs a '
                                                  r'stiffness .* or a <pm2e:cross_flexure>'):
        pm2e_pin.load_mechanism(f)
