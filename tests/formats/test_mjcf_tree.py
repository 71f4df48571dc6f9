"""MuJoCo's kinematic tree as pm2e_pin.formats.mjcf_tree reads it (read_tree: bodies, frames, joints,
sites, refs, ranges; MjTree: nq, qpos0, placements, subtrees, joint values) and the URDF tree it writes
(write_urdf), compared with ``mujoco``'s compiled model and ``mj_kinematics`` on one small file: its
bodies' world placements, joint anchors and axes at qpos0, a ball at
    gimbal lock and 10 random qpos."""
from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.mjcf_compiler import Defaults, read_compiler
from pm2e_pin.formats.mjcf_tree import MjJoint, ball_angles, fixed_frame, read_tree, write_urdf
from pm2e_pin.model.urdf import pinocchio_urdf

TOL = 1e-12  # measured: 4e-16 (placements), 2e-16 (axes)
PATH = "t.xml"

#: degrees and a non-xyz euler sequence, a nested class, frames with childclass, hinges and slides with
#: ref, a ball after a hinge, several joints in a body (off its origin), an unnamed body, sites
TREE = """<mujoco model="t">
  <compiler angle="degree" eulerseq="zxy"/>
  <default>
    <joint range="-60 60"/>
    <default class="leg"><joint axis="0 1 0" pos="0.01 0 0"/></default>
  </default>
  <worldbody>
    <site name="origin" pos="0 0 0.5"/>
    <body name="base" pos="0.1 0.2 0.3" euler="10 20 30">
      <geom size="0.02"/>
      <joint name="h1" axis="0 0 1" ref="15"/>
      <site name="s_base" pos="0 0.05 0" zaxis="1 1 0"/>
      <frame pos="0 0 0.1" axisangle="1 0 0 30" childclass="leg">
        <body name="thigh" pos="0.2 0 0" quat="0.9 0.1 0.3 0.2">
          <geom size="0.02"/>
          <joint name="h2" ref="-20"/>
          <joint name="s1" type="slide" axis="1 1 0" ref="0.03" range="-0.1 0.1"/>
          <body pos="0 0 -0.2" xyaxes="0 1 0 -1 0 0">
            <geom size="0.02"/>
            <joint name="h3" pos="0 0 0.05"/>
            <joint name="b1" type="ball" pos="0.02 0 0" range="0 90"/>
            <site name="foot" type="capsule" size="0.01" fromto="0 0 -0.1 0.1 0 -0.1"/>
          </body>
        </body>
      </frame>
      <body name="arm" pos="0 -0.1 0">
        <geom size="0.02"/>
        <joint name="free_range" limited="false" range="-10 10"/>
      </body>
    </body>
  </worldbody>
</mujoco>"""


class Tree:
    def __init__(self, text: str):
        self.doc = etree.fromstring(text)
        self.tree = read_tree(self.doc, read_compiler(self.doc, PATH), Defaults(self.doc), PATH)
        self.mj = mujoco.MjModel.from_xml_string(text)
        self.d = mujoco.MjData(self.mj)
        urdf = etree.tostring(write_urdf(self.tree, set(), "t", PATH), encoding="unicode")
        self.model = pin.buildModelFromXML(pinocchio_urdf(urdf))
        self.data = self.model.createData()

    def random_qpos(self, rng) -> np.ndarray:
        qpos = self.mj.qpos0.copy()
        for i in range(self.mj.njnt):
            a = self.mj.jnt_qposadr[i]
            if self.mj.jnt_type[i] == mujoco.mjtJoint.mjJNT_BALL:
                qpos[a:a + 4] = rng.normal(size=4)
                qpos[a:a + 4] /= np.linalg.norm(qpos[a:a + 4])
            else:
                qpos[a] = rng.uniform(*self.mj.jnt_range[i]) if self.mj.jnt_limited[i] else rng.uniform(-2, 2)
        return qpos

    def place(self, qpos) -> None:
        self.d.qpos[:] = qpos
        mujoco.mj_kinematics(self.mj, self.d)
        q = pin.neutral(self.model)
        for name, v in self.tree.joint_values(qpos).items():
            q[self.model.idx_qs[self.model.getJointId(name)]] = v
        pin.framesForwardKinematics(self.model, self.data, q)
        pin.computeJointJacobians(self.model, self.data, q)

    def frame(self, name: str) -> pin.SE3:
        return self.data.oMf[self.model.getFrameId(name, pin.BODY)]


@pytest.fixture(scope="module")
def t():
    return Tree(TREE)


def test_bodies_joints_and_sites_in_mujocos_order_and_numbers(t):
    mj = t.mj
    assert list(t.tree.bodies) == ["world"] + [mj.body(i).name or f"__body{i}" for i in range(1, mj.nbody)]
    assert list(t.tree.bodies)[3] == "__body3"
    assert list(t.tree.joints) == [mj.joint(i).name for i in range(mj.njnt)]
    assert sorted(t.tree.sites) == sorted(mj.site(i).name for i in range(mj.nsite))
    assert t.tree.nq == mj.nq == 9
    assert np.abs(t.tree.qpos0() - mj.qpos0).max() < TOL
    kinds = {"hinge": mujoco.mjtJoint.mjJNT_HINGE, "slide": mujoco.mjtJoint.mjJNT_SLIDE,
             "ball": mujoco.mjtJoint.mjJNT_BALL}
    for i, j in enumerate(t.tree.joints.values()):
        assert mj.jnt_type[i] == kinds[j.kind], j.name
        assert mj.body(mj.jnt_bodyid[i]).name == (j.body if not j.body.startswith("__") else ""), j.name
        assert np.abs(j.pos - mj.jnt_pos[i]).max() < TOL, j.name
        if j.kind != "ball":  # a ball has no axis (MuJoCo's is z; the importer uses its frame's three)
            assert np.abs(j.axis - mj.jnt_axis[i]).max() < TOL, j.name
        assert (j.limits is not None) == bool(mj.jnt_limited[i]), j.name
        if j.limits is not None and j.kind != "ball":
            assert np.abs(np.array(j.limits) - mj.jnt_range[i]).max() < TOL, j.name
    assert t.tree.joints["free_range"].limits is None  # limited="false" beats its range


def test_placements_at_qpos0_are_mujocos(t):
    """MjTree.placement (the bodies' world pose as written, through the frame and the classes) is MuJoCo's
    xpos/xmat at qpos0 (every hinge at its ref), and a site's its site_xpos/site_xmat."""
    t.place(t.mj.qpos0)
    for i in range(1, t.mj.nbody):
        M = t.tree.placement(list(t.tree.bodies)[i])
        assert np.abs(M.translation - t.d.xpos[i]).max() < TOL
        assert np.abs(M.rotation - t.d.xmat[i].reshape(3, 3)).max() < TOL
    for i in range(t.mj.nsite):
        M = t.tree.placement(t.mj.site(i).name)
        assert np.abs(M.translation - t.d.site_xpos[i]).max() < TOL, t.mj.site(i).name
        assert np.abs(M.rotation - t.d.site_xmat[i].reshape(3, 3)).max() < TOL, t.mj.site(i).name


def test_the_urdf_tree_moves_as_mujocos_at_random_qpos(t):
    """write_urdf's joints take MuJoCo's qpos as their values (refs, the ball's three revolutes): the
    bodies, sites, joint anchors and axes of Pinocchio's model are MuJoCo's at qpos0, a ball at
    gimbal lock and 10 random qpos."""
    rng = np.random.default_rng(7)
    locked = t.mj.qpos0.copy()  # the ball at its revolutes' gimbal lock (b = 90 deg): Rx(a) Ry(b) Rz(c) still
    locked[t.mj.jnt_qposadr[t.mj.joint("b1").id]:][:4] = 0.5
    for qpos in [t.mj.qpos0, locked] + [t.random_qpos(rng) for _ in range(10)]:
        t.place(qpos)
        for i in range(1, t.mj.nbody):
            M = t.frame(list(t.tree.bodies)[i])
            assert np.abs(M.translation - t.d.xpos[i]).max() < TOL
            assert np.abs(M.rotation - t.d.xmat[i].reshape(3, 3)).max() < TOL
        for i in range(t.mj.nsite):
            M = t.frame(t.mj.site(i).name)
            assert np.abs(M.translation - t.d.site_xpos[i]).max() < TOL
            assert np.abs(M.rotation - t.d.site_xmat[i].reshape(3, 3)).max() < TOL
        for i, j in enumerate(t.tree.joints.values()):
            jid = t.model.getJointId(j.urdf_joints[0])
            anchor = t.data.oMi[jid].translation
            if j.kind in ("hinge", "slide"):
                J = pin.getJointJacobian(t.model, t.data, jid, pin.WORLD)[:, t.model.joints[jid].idx_v]
                axis = J[3:] if j.kind == "hinge" else J[:3]
                assert np.abs(axis - t.d.xaxis[i]).max() < TOL, j.name
            if j.kind == "slide":  # MuJoCo's anchor is where the slide starts from (q = ref)
                anchor = anchor - (qpos[t.mj.jnt_qposadr[i]] - j.ref) * axis
            assert np.abs(anchor - t.d.xanchor[i]).max() < TOL, j.name


def test_a_ball_is_three_revolutes_and_a_hinge_with_ref_is_written_at_its_ref(t):
    root = write_urdf(t.tree, set(), "t", PATH)
    joints = {el.get("name"): el.get("type") for el in root.findall("joint")}
    assert [joints[n] for n in ("b1_x", "b1_y", "b1")] == ["continuous"] * 3
    assert t.tree.joints["b1"].urdf_joints == ("b1_x", "b1_y", "b1")
    assert joints["h1"] == "revolute" and joints["s1"] == "prismatic" and joints["free_range"] == "continuous"
    assert {el.get("name") for el in root.findall("link")} >= {"world", "base", "thigh", "__body3", "foot",
                                                                "h3__link", "origin"}
    assert t.tree.joints["h1"].ref == pytest.approx(np.radians(15), rel=1e-12)
    assert t.tree.joints["s1"].ref == 0.03  # a slide's ref is a length, never scaled


def test_subtree_is_a_body_and_the_bodies_below_it(t):
    assert t.tree.subtree("thigh") == {"thigh", "__body3"}
    assert t.tree.subtree("base") == {"base", "thigh", "__body3", "arm"}
    assert t.tree.subtree("arm") == {"arm"}
    for name in t.tree.bodies:  # MuJoCo's body_parentid: every body of a subtree descends from its root
        below = t.tree.subtree(name)
        for b in below:
            i = list(t.tree.bodies).index(b)
            while i and list(t.tree.bodies)[i] != name:
                i = t.mj.body_parentid[i]
            assert list(t.tree.bodies)[i] == name or name == "world"


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_ball_angles_are_the_three_revolutes_of_any_rotation(quat):
    w, x, y, z = np.array(quat) / np.linalg.norm(quat)
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    a, b, c = ball_angles(R)
    Rx, Ry, Rz = (pin.exp3(e * v) for e, v in zip(np.eye(3), (a, b, c)))
    assert np.abs(Rx @ Ry @ Rz - R).max() < 1e-13  # measured: 1e-15 (at b = +-90 deg too)


def refused(body: str, compiler: str = "") -> str:
    text = f'<mujoco><compiler {compiler}/><worldbody>\n{body}</worldbody></mujoco>'
    doc = etree.fromstring(text)
    with pytest.raises(ModelError) as err:
        read_tree(doc, read_compiler(doc, PATH), Defaults(doc), PATH)
    with pytest.raises(ValueError):  # MuJoCo refuses the same files (but those MuJoCo names in the test)
        mujoco.MjModel.from_xml_string(text)
    return str(err.value)


@pytest.mark.parametrize("body, problem", [
    ('<body name="a"><geom size="1"/></body><body name="a"><geom size="1"/></body>', "a second body named 'a'"),
    ('<body name="a"><geom size="1"/><joint name="j"/><joint name="j"/></body>', "a second joint named 'j'"),
    ('<body name="a"><geom size="1"/><site name="s"/><site name="s"/></body>', "a second site named 's'"),
    ('<joint name="j"/>', "a joint of the world body"),
    ('<body name="a"><geom size="1"/><body name="b"><geom size="1"/><freejoint/></body></body>',
     "a free joint in a body that is not a child of <worldbody>"),
    ('<body name="a"><geom size="1"/><joint name="j" type="ball"/><joint name="k"/></body>',
     "a rotation after a ball joint in one body"),
    ('<body name="a"><geom size="1"/>' + "".join(f'<joint name="j{i}"/>' for i in range(7)) + '</body>',
     "more than 6 freedoms in one body"),
    ('<body name="a"><geom size="1"/><joint name="j" type="ball" range="10 90"/></body>',
     "a ball joint's range starts at 0"),
    ('<body name="a"><geom size="1"/><joint name="j" limited="true" range="1 -1"/></body>',
     "the lower limit must be below the upper"),
    ('<body name="a"><geom size="1"/><joint name="j" type="screw"/></body>',
     "type='screw' is not a MuJoCo joint type")])
def test_what_mujoco_refuses_is_refused_by_name(body, problem):
    message = refused(body)
    assert message.startswith("t.xml: line ") and problem in message


def test_a_range_without_limited_under_autolimits_false_is_refused_as_mujoco_does():
    message = refused('<body name="a"><geom size="1"/><joint name="j" range="-1 1"/></body>', 'autolimits="false"')
    assert "a range without limited= while autolimits is false" in message


def test_what_pm2e_cannot_name_is_refused_by_name():
    """Two refusals of pm2e's own (MuJoCo accepts both): an unnamed joint (a role names it), and a site
    named as a body (one URDF link each)."""
    for body, problem in [('<body name="a"><geom size="1"/><joint/></body>', "give every joint a name"),
                          ('<body name="a"><geom size="1"/><site name="a"/></body>', "a site named as a body ('a')")]:
        text = f'<mujoco><worldbody>{body}</worldbody></mujoco>'
        mujoco.MjModel.from_xml_string(text)
        doc = etree.fromstring(text)
        with pytest.raises(ModelError, match="t.xml: .*" + problem.replace("(", r"\(").replace(")", r"\)")):
            read_tree(doc, read_compiler(doc, PATH), Defaults(doc), PATH)


def test_a_free_joint_is_floating_only_if_asked_and_fixed_otherwise():
    text = '<mujoco><worldbody><body name="p" pos="0 0 1" euler="0 0 90"><freejoint name="pf"/>' \
           '<geom size="0.1"/></body></worldbody></mujoco>'
    doc = etree.fromstring(text)
    tree = read_tree(doc, read_compiler(doc, PATH), Defaults(doc), PATH)
    mj = mujoco.MjModel.from_xml_string(text)
    assert tree.nq == mj.nq == 7 and np.abs(tree.qpos0() - mj.qpos0).max() < TOL
    assert tree.joints["pf"].urdf_joints == () and tree.joint_values(mj.qpos0) == {}
    for floating, kind in ((set(), "fixed"), ({"pf"}, "floating")):
        joint = write_urdf(tree, floating, "p", PATH).find("joint[@name='pf']")
        assert joint.get("type") == kind


def test_fixed_frame_refuses_a_link_name_the_tree_has():
    root = etree.Element("robot")
    etree.SubElement(root, "link", name="a")
    assert fixed_frame(root, "a", "b", pin.SE3.Identity(), PATH, root) == "b"
    with pytest.raises(ModelError, match="the URDF link 'b' the importer makes for it exists already"):
        fixed_frame(root, "a", "b", pin.SE3.Identity(), PATH, root)


def test_an_mjjoint_names_its_urdf_joints():
    j = MjJoint("h", "hinge", "b", np.zeros(3), np.array([0, 0, 1.0]), 0.0, None, etree.Element("joint"))
    assert j.urdf_joints == ("h",)
