"""Drake's ``<drake:ball_constraint>`` (pm2e_pin.formats.drake): each constraint a ball closure
between fixed frames at P on body A and Q on body B, which coincide as the tree is drawn; refusals
name the file, the element and the problem."""
from __future__ import annotations

import numpy as np
import pytest
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.drake import read_drake
from pm2e_pin.formats.tree import link_placement, placements_at_zero

CONSTRAINT = """  <drake:ball_constraint>
    <drake:ball_constraint_body_A name="{a}"/><drake:ball_constraint_body_B name="b"/>
    <drake:ball_constraint_p_AP value="{p}"/><drake:ball_constraint_p_BQ value="-0.2 0.1 0"/>
  </drake:ball_constraint>"""


def tree(constraint: str = CONSTRAINT.format(a="a", p="0.3 0.1 0")) -> str:
    """Two links hinged on a base 0.5 m apart: P = (0.3, 0.1, 0) on a is Q = (-0.2, 0.1, 0) on b."""
    return f"""<?xml version="1.0"?>
<robot name="pair" xmlns:drake="http://drake.mit.edu">
  <link name="base"/><link name="a"/><link name="b"/>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="base"/><child link="b"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
{constraint}
</robot>"""


def read(tmp_path, text):
    path = tmp_path / "pair.urdf"
    path.write_text(text)
    return read_drake(etree.fromstring(text.encode()), str(path)), str(path)


def test_a_ball_constraint_is_a_ball_closure_between_frames_that_coincide(tmp_path):
    (root, ext, notes), _ = read(tmp_path, tree())
    (loop,) = ext.loops
    assert (loop.name, loop.kind, loop.link, loop.to) == ("drake_ball1", "ball", "drake_ball1__a", "drake_ball1__b")
    model, data = placements_at_zero(root, "pair.urdf")
    pa, pb = (link_placement(model, data, n).translation for n in (loop.link, loop.to))
    assert np.allclose(pa, [0.3, 0.1, 0.0], rtol=0, atol=1e-15) and np.allclose(pb, pa, rtol=0, atol=1e-15)
    assert notes == ["Drake's URDF: 1 <drake:ball_constraint> as ball closures"]


def test_two_constraints_are_two_closures(tmp_path):
    two = CONSTRAINT.format(a="a", p="0.3 0.1 0") + "\n" + CONSTRAINT.format(a="a", p="0.3 0.1 0")
    (_, ext, notes), _ = read(tmp_path, tree(two))
    assert [lp.name for lp in ext.loops] == ["drake_ball1", "drake_ball2"] and "2 <drake:ball_constraint>" in notes[0]


@pytest.mark.parametrize("constraint, problem", [
    (CONSTRAINT.format(a="a", p="0.3 0.12 0"),
     "do not coincide at the home pose \\(all joints at zero\\): 0.02 m apart"),
    (CONSTRAINT.format(a="nowhere", p="0.3 0.1 0"), "body 'nowhere' is not a link of the URDF"),
    (CONSTRAINT.format(a="a", p="0.3 zero 0"), "value='0.3 zero 0' is not numeric"),
    (CONSTRAINT.format(a="a", p="0.3 0.1"), "value='0.3 0.1' needs 3 finite numbers"),
    (CONSTRAINT.format(a="a", p="0.3 0.1 inf"), "needs 3 finite numbers"),
    (CONSTRAINT.format(a="a", p="0.3 0.1 0").replace('<drake:ball_constraint_p_BQ value="-0.2 0.1 0"/>', ""),
     "misses <drake:ball_constraint_p_BQ>"),
    (CONSTRAINT.format(a="a", p="0.3 0.1 0").replace("</drake:ball_constraint>",
                                                     "<drake:gap/></drake:ball_constraint>"),
     "unknown element in <drake:ball_constraint>"),
])
def test_refusals_name_the_file_the_element_and_the_problem(tmp_path, constraint, problem):
    with pytest.raises(ModelError, match=problem) as exc:
        read(tmp_path, tree(constraint))
    e = exc.value
    assert e.file.endswith("pair.urdf") and e.element and "\n" not in str(e)
