"""Editing a URDF tree into the pm2e form (pm2e_pin.formats.tree): joints and frames written and read
back, the rigid body that carries a link through fixed frames, and cut_body, which gives an
end-effector body hung at a leg's end its own floating joint and welds the leg to it: the same links
plus the tip, the same joints plus the floating one, and at random joint values the same placements as
the original tree's forward kinematics (the floating body placed where the leg put it)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.tree import (add_frame, add_joint, add_link, check_coincide, cut_body, joints_by_child,
                                   link_placement, origin_of, placements_at_zero, rigid_body_of)
from pm2e_pin.model.extension import Extension, Loop
from pm2e_pin.model.mechanism import build_model

TOL = 1e-12  # measured: 2e-16
PATH = "t.urdf"


def two_legs() -> etree._Element:
    """A base, leg A (revolute, prismatic) carrying the platform through a revolute, leg B (two
    revolutes) ending at a frame fixed where the platform's frame 'pb' is: a closure B -> pb."""
    root = etree.Element("robot", name="t")
    for link in ("base", "a1", "a2", "platform", "b1", "b2"):
        add_link(root, link)
    rng = np.random.default_rng(3)

    def M():
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.1)
    add_joint(root, "ja1", "revolute", "base", "a1", M(), [0, 0, 1], (-3, 3))
    add_joint(root, "ja2", "prismatic", "a1", "a2", M(), [1, 0, 0], (-1, 1))
    add_joint(root, "jp", "revolute", "a2", "platform", M(), [0, 1, 0], (-3, 3))
    add_joint(root, "jb1", "revolute", "base", "b1", M(), [0, 0, 1], (-3, 3))
    add_joint(root, "jb2", "continuous", "b1", "b2", M(), [1, 0, 0])
    add_frame(root, "platform", "pb", M())
    add_frame(root, "pb", "pb_tip", M())
    add_frame(root, "b2", "b_end", M())
    return root


def model_of(root) -> tuple[pin.Model, pin.Data]:
    model = build_model(etree.tostring(root, encoding="unicode"), PATH)
    return model, model.createData()


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_a_joint_origin_is_written_and_read_back(rotation, translation):
    M = pin.SE3(pin.exp3(np.array(rotation)), np.array(translation))
    root = etree.Element("robot")
    add_link(root, "a")
    add_link(root, "b")
    add_joint(root, "j", "fixed", "a", "b", M)
    assert np.abs(origin_of(root.find("joint")).homogeneous - M.homogeneous).max() < 1e-12  # measured: 4e-16


def test_joints_by_child_and_the_rigid_body_of_a_link_through_fixed_frames():
    root = two_legs()
    by_child = joints_by_child(root)
    assert {c: j.get("name") for c, j in by_child.items()}["platform"] == "jp" and "base" not in by_child
    body, M = rigid_body_of(root, "pb_tip", PATH)
    assert body == "platform"
    model, data = placements_at_zero(root, PATH)
    want = link_placement(model, data, "platform").inverse() * link_placement(model, data, "pb_tip")
    assert np.abs(M.homogeneous - want.homogeneous).max() < TOL
    assert rigid_body_of(root, "base", PATH) == ("base", pin.SE3.Identity())


def test_add_frame_refuses_a_name_the_tree_has():
    root = two_legs()
    with pytest.raises(ModelError, match=r'<link name="pb">: exists already'):
        add_frame(root, "base", "pb", pin.SE3.Identity())


def test_placements_at_zero_put_the_named_joints_at_their_values():
    root = two_legs()
    model, data = placements_at_zero(root, PATH, {"ja1": 0.4, "ja2": 0.1, "nope": 1.0})
    q = pin.neutral(model)
    q[model.idx_qs[model.getJointId("ja1")]], q[model.idx_qs[model.getJointId("ja2")]] = 0.4, 0.1
    d = model.createData()
    pin.framesForwardKinematics(model, d, q)
    assert np.abs(link_placement(model, data, "platform").homogeneous -
                  link_placement(model, d, "platform").homogeneous).max() < TOL


def test_cut_body_gives_the_body_a_floating_joint_and_welds_the_leg_to_it():
    original = two_legs()
    root = two_legs()
    ext = Extension(loops=(Loop("b", "ball", "b_end", "pb", ""),))
    out = cut_body(root, ext, "platform", False, PATH)
    cut = out.loops[0]
    assert (cut.name, cut.kind, cut.link, cut.to) == ("platform__pm2e_cut", "weld", "platform__pm2e_tip", "platform")
    assert out.loops[1:] == ext.loops
    assert "the joint 'jp' that carried 'platform'" in cut.where
    assert cut_body(two_legs(), ext, "platform", True, PATH).loops[0].kind == "planar"
    assert len(root.findall("joint")) == len(original.findall("joint")) + 1
    assert len(root.findall("link")) == len(original.findall("link")) + 1
    free = root.find("joint[@name='platform__pm2e_free']")
    assert (free.get("type"), free.find("parent").get("link"), free.find("child").get("link")) == \
        ("floating", "base", "platform")
    assert root.find("joint[@name='jp']/child").get("link") == "platform__pm2e_tip"
    # a body already floating, or the root, is left as it is
    assert cut_body(root, out, "platform", False, PATH) is out
    assert cut_body(root, out, "base", False, PATH) is out


def test_the_cut_tree_moves_as_the_original_at_random_joint_values():
    """Every link of the original tree is where the original's forward kinematics puts it, the tip where
    it puts the body (the weld holds), with the floating body placed there too: 10 random q."""
    original, root = two_legs(), two_legs()
    cut_body(root, Extension(), "platform", False, PATH)
    m0, d0 = model_of(original)
    m1, d1 = model_of(root)
    assert m1.nq == m0.nq + 7 and m1.njoints == m0.njoints + 1
    for _ in range(10):
        q0 = pin.randomConfiguration(m0)
        pin.framesForwardKinematics(m0, d0, q0)
        q1 = pin.neutral(m1)
        for j in range(1, m0.njoints):
            name = m0.names[j]
            q1[m1.idx_qs[m1.getJointId(name)]] = q0[m0.idx_qs[j]]
        body = link_placement(m0, d0, "platform")
        i = m1.idx_qs[m1.getJointId("platform__pm2e_free")]
        q1[i:i + 7] = pin.SE3ToXYZQUAT(body)
        pin.framesForwardKinematics(m1, d1, q1)
        for link in ("a1", "a2", "platform", "pb", "pb_tip", "b1", "b2", "b_end"):
            assert np.abs(link_placement(m1, d1, link).homogeneous -
                          link_placement(m0, d0, link).homogeneous).max() < TOL, link
        assert np.abs(link_placement(m1, d1, "platform__pm2e_tip").homogeneous - body.homogeneous).max() < TOL


def test_check_coincide_says_how_far_apart_the_frames_are_as_drawn():
    root = two_legs()
    model, data = placements_at_zero(root, PATH)
    check_coincide(model, data, "pb", "pb", "weld", PATH, "line 1")
    gap = np.linalg.norm(link_placement(model, data, "pb").translation -
                         link_placement(model, data, "b_end").translation)
    with pytest.raises(ModelError) as err:
        check_coincide(model, data, "pb", "b_end", "ball", PATH, "line 9: <loop>")
    assert str(err.value) == (f"t.urdf: line 9: <loop>: the frames 'pb' and 'b_end' of this ball closure do not "
                              f"coincide at the home pose (all joints at zero): {gap:.3g} m apart")
    add_frame(root, "pb", "pb_turned", pin.SE3(pin.exp3(np.array([0, 0, 0.2])), np.zeros(3)))
    model, data = placements_at_zero(root, PATH)
    check_coincide(model, data, "pb", "pb_turned", "ball", PATH, "x")  # a ball: the origins only
    with pytest.raises(ModelError, match=r"weld closure do not coincide .*: 0 m apart, turned by 0\.2 rad"):
        check_coincide(model, data, "pb", "pb_turned", "weld", PATH, "x")
