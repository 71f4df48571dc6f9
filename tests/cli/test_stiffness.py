"""``pm2e stiffness --compliance``: the pose line says where C is taken."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from support import pm2e

from pm2e_pin.formats import load_mechanism
from pm2e_pin.kinematics.assembly import Pose, assemble, home_configuration
from pm2e_pin.model.extension import JointRole
from pm2e_pin.statics.compliance import compliance
from pm2e_pin.statics.options import AnalysisOptions

TESTS = Path(__file__).resolve().parents[1]
GRIPPER = TESTS / "formats" / "mjcf" / "gripper_2f85.xml"
GRIP_ARGS = ["--ee-link", "right_pad,left_pad", "--lock", "right_coupler_joint,left_coupler_joint",
             "--joints", "right_driver_joint=0.3,left_driver_joint=0.3", "--loading", "none", "--compliance"]
FIVE = TESTS / "formats" / "gepetto" / "five_bar" / "robot.urdf"
FIVE_ARGS = ["--joint-stiffness", "mot1=100,mot2=250", "--loading", "none", "--compliance"]


def test_a_compliance_posed_by_joints_prints_the_settled_pose_and_says_so(capfd):
    """The 2F-85 copy posed by its drivers settles with its pads free (the tendon servo and the springs):
    the pose line and the JSON ``pose`` give the pads where C is taken, the line names it the settled
    equilibrium and how far it moved, the JSON says so under ``settled``; the posed placements differ."""
    code, out, err = pm2e(capfd, "stiffness", GRIPPER, *GRIP_ARGS, "--json")
    assert code == 0, err
    data = json.loads("\n".join(out))
    mech = load_mechanism(GRIPPER, end_effector_link="right_pad,left_pad",
                          joint_stiffness={n: JointRole(n, "locked") for n in ("right_coupler_joint",
                                                                             "left_coupler_joint")})
    posed = assemble(mech, Pose({}, None, {"right_driver_joint": 0.3, "left_driver_joint": 0.3}),
                     start=home_configuration(mech))
    result = compliance(mech, posed, AnalysisOptions(loading="none"))
    assert 1e-5 < data["settled"] == result.settled
    for name, M in result.configuration.ee.items():
        shown = np.array([data["pose"][name][a] for a in ("x", "y", "z")])
        assert np.allclose(shown, M.translation, rtol=0, atol=1e-12)
        assert np.linalg.norm(shown - posed.ee[name].translation) > 1e-5  # not the posed placement
    code, out, err = pm2e(capfd, "stiffness", GRIPPER, *GRIP_ARGS)
    assert code == 0, err
    assert f"settled equilibrium ({data['settled']:.3g} m from pose): right_pad: x=" in out[0]
    assert "(the posed assembly's loop residual " in out[0]


def test_a_compliance_at_its_pose_prints_the_pose(capfd):
    """Where nothing settles (the five-bar at home, held by its motors), the line is the pose's."""
    code, out, err = pm2e(capfd, "stiffness", FIVE, *FIVE_ARGS)
    assert code == 0, err
    assert "  pose 'home': effector: x=" in out[0] and "settled" not in out[0]
    code, out, err = pm2e(capfd, "stiffness", FIVE, *FIVE_ARGS, "--json")
    assert json.loads("\n".join(out))["settled"] == 0.0
