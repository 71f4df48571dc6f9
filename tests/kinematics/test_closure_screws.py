"""Ball and point closures in the screws and in assembly; poses by joint values (forward kinematics)."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.errors import PoseError
from pm2e_pin.kinematics.jacobians import chain_screws, mobility, spatial_twists


@pytest.fixture(scope="module")
def rps():
    return pm2e_pin.load_mechanism(MODELS / "three_rps.urdf")


def test_a_ball_closure_adds_the_rotations_about_its_point(rps):
    cfg = pm2e_pin.assemble(rps, "home")
    for c in rps.chains:
        S = spatial_twists(rps, cfg, c)
        p = cfg.data.oMf[c.tip_frame].translation
        pair = S[:, -3:]
        assert np.allclose(pair[:3], np.eye(3))
        assert np.allclose(pair[3:], np.cross(p, np.eye(3)).T)  # [w; p x w]: rotations about p
        s = chain_screws(rps, cfg, c)
        wrench = s.inverse_jacobian[1]  # the spring's wrench of actuation passes through the ball centre
        moment_at_p = wrench[:3] + np.cross(s.reference - p, wrench[3:])  # m_p = m_r + (r - p) x f
        assert np.abs(moment_at_p).max() < 1e-12


def test_the_3rps_has_three_freedoms_and_one_restriction_per_leg(rps):
    cfg = pm2e_pin.assemble(rps, "home")
    m = mobility(rps, cfg)
    assert m.dof == 3 and m.constraints == 3 and not m.overconstrained
    assert all(chain_screws(rps, cfg, c).restriction.shape[1] == 1 for c in rps.chains)


def test_poses_by_joint_values_are_forward_kinematics(rps):
    cfg = pm2e_pin.assemble(rps, "tilted")
    for c, length in zip(rps.chains, (0.27, 0.25, 0.255)):
        assert cfg.joint_value(rps, c.joints[1].name) == pytest.approx(length, abs=1e-12)
    assert cfg.residual < 1e-12
    again = pm2e_pin.assemble(rps, pm2e_pin.Pose(cfg.ee, "again"))  # the same pose by its placement
    assert np.allclose(again.q, cfg.q, atol=1e-9)


def test_a_parallel_mechanism_posed_by_its_motors_on_the_command_line():
    from support import run
    import json
    motors = "leg1_motor=0.40,leg2_motor=2.80"
    data = json.loads(run("stiffness", MODELS / "five_bar.urdf", "--joints", motors, "--json").stdout)
    assert data["joints"]["leg1_motor"] == pytest.approx(0.40) and data["axes"] == ["x", "y"]
    other = json.loads(run("stiffness", MODELS / "five_bar.urdf", "--pose", "left", "--joints", motors,
                           "--json").stdout)
    assert np.allclose(other["K"], data["K"], rtol=1e-9)  # the same branch from the home pose and from 'left'
    assert np.allclose(other["pose"]["ee"]["x"], data["pose"]["ee"]["x"])


def test_a_two_joint_leg_on_a_planar_loop_says_rz_is_open(tmp_path):
    """A chain with too few joints for its closure: the message names the coordinate that stays open."""
    path = tmp_path / "m.urdf"  # the 5-bar's legs closed by planar loops instead of point closures
    path.write_text((MODELS / "five_bar.urdf").read_text().replace('type="point"', 'type="planar"')
                    .replace(' directions="x y"', ""))
    mech = pm2e_pin.load_mechanism(path)
    message = r"rz .* rad; a planar closure .* the chain has 2 joints for those 3 coordinates.*type=\"point\""
    with pytest.raises(PoseError, match=message):
        pm2e_pin.assemble(mech, "home")
