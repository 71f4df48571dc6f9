"""onshape-to-robot's exports (formats/onshape.py): its URDF's closing frames become closures, its MJCF's
equalities are read as MuJoCo's; the two exports of one four-bar give one compliance."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin import formats
from pm2e_pin.errors import ModelError
from pm2e_pin.model.extension import JointRole
from pm2e_pin.model.poses import Pose
from pm2e_pin.statics.compliance import compliance
from pm2e_pin.statics.options import AnalysisOptions

HERE = Path(__file__).parent
URDF = HERE / "onshape" / "fourbar.urdf"
MJCF = HERE / "mjcf" / "onshape_fourbar.xml"
#: what the MJCF export's actuator and joint spring say, given to the URDF export on the command line
ROLES = {"crank": JointRole("crank", "actuated", 5.0), "rocker": JointRole("rocker", "actuated", 2.0, -0.3)}


def test_the_urdf_closing_frames_close_the_loop_the_mjcf_export_closes():
    """The URDF export (a ball closure per pair of closing frames, with a note) and the MJCF export (two
    connects for the revolute mate) of the same four-bar, posed by the crank at three angles: the same
    compliance of the tip (measured: 1.5e-14 of max |C|), with exact and none."""
    urdf = formats.load_mechanism(URDF, joint_stiffness=ROLES, end_effector_link="tip")
    mjcf = formats.load_mechanism(MJCF, end_effector_link="tip")
    assert [(lp.name, lp.kind, lp.link, lp.to) for lp in urdf.loops if lp.name.startswith("closing")] == [
        ("closing_branch", "ball", "closing_branch_1", "closing_branch_2")]
    assert any("closing frames closed as ball closures" in n for n in urdf.source.imported)
    for crank in (-0.2, 0.0, 0.3):
        pose = Pose({}, None, {"crank": crank})
        for loading in ("exact", "none"):
            a = compliance(urdf, pm2e_pin.assemble(urdf, pose), AnalysisOptions(loading=loading)).C.values
            b = compliance(mjcf, pm2e_pin.assemble(mjcf, pose), AnalysisOptions(loading=loading)).C.values
            assert np.abs(a - b).max() < 1e-12 * np.abs(b).max(), (crank, loading)


def test_a_closing_frame_without_its_pair_is_one_line(tmp_path):
    text = URDF.read_text().replace('<link name="closing_branch_2"/>', '<link name="closing_other_2"/>').replace(
        '<child link="closing_branch_2"/>', '<child link="closing_other_2"/>')
    path = tmp_path / "f.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=r"f\.urdf: <link name=\"closing_branch_1\">: an onshape-to-robot closing "
                       r"frame without its pair \(closing_branch_1 and closing_branch_2 close a loop together\)$"):
        formats.load_mechanism(path, joint_stiffness=ROLES, end_effector_link="tip")
