"""Closure types and declared directions in the file format; continuous joints."""
from __future__ import annotations

import pytest
from conftest import MODELS
from support import MINI, run

import pm2e_pin
from pm2e_pin.errors import ModelError


def _mini(tmp_path, old, new, name="m.urdf"):
    path = tmp_path / name
    path.write_text(MINI.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, problem", [
    ('type="planar" link="tip"', 'type="hinge" link="tip"', "loop type 'hinge' is not one of"),
    ('type="planar" link="tip"', 'type="ball" link="tip"', "a ball closure in a planar model: use type=\"point\""),
    ('<pm2e:end_effector name="ee" link="ee"/>', '<pm2e:end_effector name="ee" link="ee" directions="x w"/>',
     "direction 'w' is not one of"),
])
def test_bad_closures_and_directions_are_one_line(tmp_path, old, new, problem):
    path = _mini(tmp_path, old, new)
    out = run("info", path, check=False)
    assert out.returncode == 2 and problem in out.stderr and "m.urdf" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_point_closure_needs_a_planar_model(tmp_path):
    path = _mini(tmp_path, 'type="planar" link="tip"', 'type="point" link="tip"')
    path.write_text(path.read_text().replace('planar="true"', 'planar="false"'))
    with pytest.raises(ModelError, match="a point closure needs a planar model"):
        pm2e_pin.load_mechanism(path)


def test_a_point_closure_adds_a_revolute_about_z_to_the_chain():
    mech = pm2e_pin.load_mechanism(MODELS / "five_bar.urdf")
    leg = mech.chain("leg1")
    assert leg.connectivity == 3 and leg.twist_names == ["leg1_motor", "leg1_elbow", "leg1.point_rz"]
    assert mech.directions == {"ee": ("x", "y")}


def test_continuous_joints_are_revolutes_with_one_coordinate(tmp_path):
    text = MINI.replace('<joint name="j1" type="revolute">', '<joint name="j1" type="continuous">')
    path = tmp_path / "c.urdf"
    path.write_text(text)
    mech = pm2e_pin.load_mechanism(path)
    j1 = mech.chains[0].joints[0]
    assert j1.kind == "revolute" and mech.model.nq == 7 + 2


def test_a_ball_closure_on_a_pm2e_internal_chain_is_refused(tmp_path):
    """Ch. 5's internal loop is of joints (M_t, compliance ratios): a pair there is refused by
    name, not left to fail later as a singular end-effector chain."""
    path = tmp_path / "iv.urdf"
    text = (MODELS / "mechanism_IV.urdf").read_text()
    path.write_text(text.replace('<pm2e:loop name="loop23" type="weld"', '<pm2e:loop name="loop23" type="ball"'))
    out = run("stiffness", path, "--pose", "IV-a", check=False)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "iv.urdf: line 217: <pm2e:loop name=\"loop23\">: a ball closure on internal chain 'loop23'" in out.stderr
