"""MuJoCo's compiler rules as pm2e_pin.formats.mjcf_compiler applies them: the ``<compiler>`` settings,
the five orientations (in degrees or radians, any euler sequence) and the default classes (inherited,
overridden, ``childclass``), each compared with what ``mujoco`` compiles of the same small file."""
from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.mjcf_compiler import (Compiler, Defaults, axis_rotation, euler_rotation, pose,
                                            quaternion_rotation, read_compiler, rotation, xy_rotation, z_to)

TOL = 1e-12  # measured: 2e-16 (orientations), 0 (positions)
PATH = "m.xml"


def mujoco_rotation(quat) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def compiled(compiler: str, attrs: str):
    """(pm2e's rotation of a body's ``attrs``, MuJoCo's) under ``<compiler compiler>``."""
    text = f'<mujoco><compiler {compiler}/><worldbody><body name="b" {attrs}><geom size="0.1"/></body>' \
           '</worldbody></mujoco>'
    doc = etree.fromstring(text)
    mine = rotation(doc.find("worldbody/body"), read_compiler(doc, PATH), PATH)
    return mine, mujoco_rotation(mujoco.MjModel.from_xml_string(text).body_quat[1])


def fmt(values) -> str:
    return " ".join(f"{v:.17g}" for v in values)


angles = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)
vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1)
sequences = st.tuples(st.sampled_from("xyzXYZ"), st.sampled_from("xyzXYZ"), st.sampled_from("xyzXYZ")).map("".join)


@settings(max_examples=60, deadline=None)
@given(angles=angles, seq=sequences, radian=st.booleans())
def test_euler_angles_of_any_sequence_in_degrees_or_radians_are_mujocos(angles, seq, radian):
    values = np.array(angles) if radian else np.degrees(angles)
    mine, theirs = compiled(f'angle="{"radian" if radian else "degree"}" eulerseq="{seq}"', f'euler="{fmt(values)}"')
    assert np.abs(mine - theirs).max() < TOL


@settings(max_examples=40, deadline=None)
@given(axis=vectors, angle=st.floats(-3.0, 3.0), radian=st.booleans())
def test_axisangle_is_mujocos(axis, angle, radian):
    a = angle if radian else np.degrees(angle)
    mine, theirs = compiled(f'angle="{"radian" if radian else "degree"}"', f'axisangle="{fmt(axis)} {a:.17g}"')
    assert np.abs(mine - theirs).max() < TOL
    assert np.abs(mine - axis_rotation(axis, angle)).max() < TOL


@settings(max_examples=40, deadline=None)
@given(quat=st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_a_quaternion_is_normalised_and_never_in_degrees(quat):
    mine, theirs = compiled('angle="degree"', f'quat="{fmt(quat)}"')
    assert np.abs(mine - theirs).max() < TOL
    assert np.abs(quaternion_rotation(quat) - theirs).max() < TOL


@settings(max_examples=40, deadline=None)
@given(x=vectors, y=vectors)
def test_xyaxes_are_mujocos(x, y):
    if np.linalg.norm(np.cross(x / np.linalg.norm(x), y)) < 0.1:
        return  # near parallel: refused by mjcf_schema, tested there
    mine, theirs = compiled("", f'xyaxes="{fmt(x)} {fmt(y)}"')
    assert np.abs(mine - theirs).max() < TOL
    assert np.abs(xy_rotation(list(x) + list(y)) @ [1, 0, 0] - np.array(x) / np.linalg.norm(x)).max() < TOL


@settings(max_examples=40, deadline=None)
@given(z=vectors)
def test_zaxis_is_the_smallest_rotation_taking_z_to_it_as_mujocos(z):
    mine, theirs = compiled("", f'zaxis="{fmt(z)}"')
    assert np.abs(mine - theirs).max() < TOL
    # z taken to the direction (to MuJoCo's snapping of a direction within 1e-7 of +-z to +-z)
    assert np.abs(mine[:, 2] - np.array(z) / np.linalg.norm(z)).max() < 2e-7
    # the smallest rotation: its axis is perpendicular to both z and the target
    assert abs(pin.log3(mine) @ [0, 0, 1]) < TOL


@pytest.mark.parametrize("z", ["0 0 -1", "0 0 -3", "0 0 2", "1e-9 0 -1", "0 9e-8 -1", "3e-7 0 -1", "0 1e-9 1"])
def test_zaxis_along_z_and_minus_z_as_mujoco_decides_it(z):
    """MuJoCo takes a direction within a sine of 1e-7 of -z as -z (the half turn about x): so does
    z_to, not a half turn about the axis z x v (x and y flipped); beyond it the smallest rotation."""
    mine, theirs = compiled("", f'zaxis="{z}"')
    assert np.abs(mine - theirs).max() < TOL
    assert np.abs(z_to([0, 0, -1]) - np.diag([1.0, -1.0, -1.0])).max() < TOL


def test_no_orientation_is_the_identity():
    mine, theirs = compiled("", 'pos="1 2 3"')
    assert np.abs(mine - np.eye(3)).max() < TOL and np.abs(theirs - np.eye(3)).max() < TOL
    assert np.array_equal(rotation(None, Compiler(), PATH), np.eye(3))


def test_euler_rotation_composes_intrinsic_lower_case_and_extrinsic_upper_case():
    a = np.array([0.3, -0.7, 1.1])
    Rx, Ry, Rz = (axis_rotation(e, t) for e, t in zip(np.eye(3), a))
    assert np.abs(euler_rotation(a, "xyz") - Rx @ Ry @ Rz).max() < TOL
    assert np.abs(euler_rotation(a, "XYZ") - Rz @ Ry @ Rx).max() < TOL


def test_several_compiler_elements_add_up_the_last_attribute_counting():
    doc = etree.fromstring('<mujoco><compiler angle="radian" eulerseq="zyx"/><compiler angle="degree"/>'
                           '<compiler autolimits="false"/></mujoco>')
    c = read_compiler(doc, PATH)
    assert (c.degrees, c.eulerseq, c.autolimits) == (True, "zyx", False)
    assert c.angle == pytest.approx(np.pi / 180, rel=1e-15)
    assert read_compiler(etree.fromstring('<mujoco/>'), PATH) == Compiler(True, "xyz", True)
    assert read_compiler(etree.fromstring('<mujoco><compiler angle="radian"/></mujoco>'), PATH).angle == 1.0


@pytest.mark.parametrize("attrs, problem", [
    ('angle="grad"', "angle='grad' is not degree or radian"),
    ('autolimits="yes"', "autolimits='yes' is not true or false"),
    ('eulerseq="xyw"', "eulerseq='xyw' is not three of x y z X Y Z"),
    ('eulerseq="xy"', "eulerseq='xy' is not three of x y z X Y Z"),
    ('alignfree="true"', "alignfree='true' moves the frames of free bodies to their inertia: not supported")])
def test_a_compiler_setting_it_cannot_honour_is_refused_by_name(attrs, problem):
    doc = etree.fromstring(f'<mujoco>\n<compiler {attrs}/></mujoco>')
    with pytest.raises(ModelError) as err:
        read_compiler(doc, PATH)
    assert str(err.value).startswith("m.xml: line 2: <compiler") and problem in str(err.value)


CLASSES = """<mujoco>
  <compiler angle="radian"/>
  <default>
    <joint axis="1 0 0" pos="0 0 0.1" range="-1 1"/>
    <site pos="0.1 0 0" euler="0.3 0 0"/>
    <position kp="10"/>
    <default class="arm">
      <joint axis="0 1 0"/>
      <site zaxis="0 1 1"/>
      <default class="wrist">
        <joint pos="0 0.2 0"/>
        <position kp="30"/>
      </default>
    </default>
    <default class="other">
      <site quat="0 1 0 0" pos="0 0 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="b0">
      <geom size="0.01"/>
      <joint name="main_joint"/>
      <site name="s_main"/>
      <body name="b1" childclass="arm" pos="0 0 0.3">
        <geom size="0.01"/>
        <joint name="arm_joint"/>
        <joint name="own_axis" axis="0 0 1" type="slide"/>
        <site name="s_arm" pos="0 0.2 0"/>
        <frame childclass="wrist" pos="0.1 0 0">
          <body name="b2">
            <geom size="0.01"/>
            <joint name="wrist_joint"/>
            <joint name="other_joint" class="other"/>
            <site name="s_own" axisangle="0 0 1 0.5"/>
            <site name="s_other" class="other"/>
          </body>
        </frame>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="a_main" joint="main_joint"/>
    <position name="a_wrist" joint="wrist_joint" class="wrist"/>
  </actuator>
</mujoco>"""


@pytest.fixture(scope="module")
def classes():
    doc = etree.fromstring(CLASSES)
    return doc, Defaults(doc), read_compiler(doc, PATH), mujoco.MjModel.from_xml_string(CLASSES)


def element(doc, tag: str, name: str):
    return next(el for el in doc.iter(tag) if el.get("name") == name)


def test_class_of_is_the_own_class_else_the_nearest_childclass_else_main(classes):
    doc, defaults, _, _ = classes
    assert {n: Defaults.class_of(element(doc, "joint", n)) for n in
            ("main_joint", "arm_joint", "wrist_joint", "other_joint")} == \
        {"main_joint": "main", "arm_joint": "arm", "wrist_joint": "wrist", "other_joint": "other"}


def test_a_joints_attributes_are_its_own_else_its_classes_else_the_parents_as_mujocos(classes):
    """Each joint's axis and position from Defaults.get equal MuJoCo's jnt_axis and jnt_pos (the joints'
    bodies have no rotation and the frame only a translation, so the body frame is the element's)."""
    doc, defaults, _, mj = classes
    for i in range(mj.njnt):
        el = element(doc, "joint", mj.joint(i).name)
        axis = np.array([float(v) for v in defaults.get(el, "axis").split()])
        pos = np.array([float(v) for v in defaults.get(el, "pos").split()])
        assert np.abs(axis / np.linalg.norm(axis) - mj.jnt_axis[i]).max() < TOL, mj.joint(i).name
        assert np.abs(pos - mj.jnt_pos[i]).max() < TOL, mj.joint(i).name
    assert defaults.get(element(doc, "joint", "wrist_joint"), "range") == "-1 1"  # from main, two levels up
    assert defaults.get(element(doc, "joint", "own_axis"), "type") == "slide"
    assert defaults.get(element(doc, "joint", "main_joint"), "stiffness") is None


def test_a_sites_pose_takes_its_classes_orientation_as_one_attribute_as_mujocos(classes):
    """pose() with the defaults: the nearest class giving any orientation gives it (arm's zaxis over
    main's euler), the element's own overrides all (axisangle); MuJoCo's site_pos and site_quat."""
    doc, defaults, compiler, mj = classes
    for i in range(mj.nsite):
        el = element(doc, "site", mj.site(i).name)
        M = pose(el, compiler, PATH, defaults)
        assert np.abs(M.translation - mj.site_pos[i]).max() < TOL, mj.site(i).name
        assert np.abs(M.rotation - mujoco_rotation(mj.site_quat[i])).max() < TOL, mj.site(i).name
    assert defaults.orientation(element(doc, "site", "s_arm")).get("zaxis") == "0 1 1"
    assert defaults.orientation(element(doc, "site", "s_own")) is element(doc, "site", "s_own")
    assert defaults.orientation(element(doc, "joint", "main_joint")) is None


def test_without_defaults_a_pose_is_the_elements_own(classes):
    doc, _, compiler, _ = classes
    M = pose(element(doc, "site", "s_arm"), compiler, PATH)
    assert np.abs(M.translation - [0, 0.2, 0]).max() < TOL and np.abs(M.rotation - np.eye(3)).max() < TOL


def test_actuator_levels_are_the_classes_actuator_defaults_outermost_first(classes):
    """The wrist actuator's levels are main's position (kp 10), then wrist's (kp 30): MuJoCo applies
    the last, its gain kp 30 (MuJoCo's actuator_gainprm); the main one's just main's."""
    doc, defaults, _, mj = classes
    wrist = defaults.actuator_levels(element(doc, "position", "a_wrist"))
    assert [d.get("kp") for d in wrist] == ["10", "30"]
    assert mj.actuator_gainprm[mj.actuator("a_wrist").id][0] == pytest.approx(float(wrist[-1].get("kp")), rel=1e-12)
    main = defaults.actuator_levels(element(doc, "position", "a_main"))
    assert [d.get("kp") for d in main] == ["10"]
    assert mj.actuator_gainprm[mj.actuator("a_main").id][0] == pytest.approx(10.0, rel=1e-12)
