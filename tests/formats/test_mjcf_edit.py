"""formats/mjcf_edit.py: a design's joint springs and body poses written into an MJCF file, read back by
MuJoCo itself equal to the design's values; every other attribute as it was; what no attribute holds
refused by name."""
from __future__ import annotations

import os

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

from pm2e_pin.errors import Pm2eError
from pm2e_pin.formats import load_design
from pm2e_pin.formats.mjcf_edit import ORIGIN, edit_mjcf

#: a two-link arm: the springs from a <default> class (one overridden on the joint), the angles in degrees,
#: the upper arm turned by euler angles and its hinge off the body's origin, the forearm by a quaternion
ARM = """<?xml version="1.0"?>
<!-- a two-link arm -->
<mujoco model="arm">
  <compiler angle="degree" eulerseq="xyz"/>
  <default>
    <joint armature="0.01"/>
    <default class="spring">
      <joint stiffness="250" springref="5"/>
    </default>
  </default>
  <asset>
    <mesh name="shell" file="meshes/shell.stl"/>
  </asset>
  <worldbody>
    <body name="upper" pos="0 0 0.1" euler="0 10 20">
      <joint name="shoulder" class="spring" type="hinge" axis="0 0 1" pos="0.01 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="fore" pos="0.3 0 0" quat="0.9659258262890683 0 0.25881904510252074 0">
        <joint name="elbow" class="spring" type="slide" axis="1 0 0" stiffness="800" springref="0.02"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.015"/>
        <body name="hand" pos="0.25 0 0">
          <joint name="twist" type="hinge" axis="1 0 0"/>
          <joint name="wrist" type="ball"/>
          <geom type="sphere" size="0.05" mass="1"/>
          <site name="effector" pos="0.05 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("arm")
    path = folder / "arm.xml"
    path.write_text(ARM)
    return path, load_design(path)


def _origins(design, joints, values):
    """The six origin values of each URDF joint, as imported, with ``values`` (as write_design gives them)."""
    p = design.parameters()
    return {j: {a: values.get(f"{j}.origin.{a}", p[f"{j}.origin.{a}"].value) for a in ORIGIN} for j in joints}


def _edit(path, design, values: dict, out):
    """edit_mjcf of ``values`` (parameter name -> value) as formats/edit.py calls it; the new document."""
    doc = etree.parse(str(path))
    p = design.parameters()
    changes = [(n, p[n].kind, *n.rsplit(".", 1), v) for n, v in values.items()]
    moved = {n.rsplit(".", 2)[0] for n in values if ".origin." in n}
    edit_mjcf(str(path), doc, changes, _origins(design, moved, values), str(out))
    return doc


def _mujoco(doc) -> mujoco.MjModel:
    root = etree.fromstring(etree.tostring(doc))
    for mesh in root.iter("mesh"):  # the test has no mesh file: MuJoCo would refuse to compile without it
        mesh.getparent().remove(mesh)
    return mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))


def _body_origin(m: mujoco.MjModel, body: str, joint: str) -> pin.SE3:
    """The URDF origin O = P C MuJoCo's compiled model gives (C = T(the joint's pos): no ref here)."""
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
    w, x, y, z = m.body_quat[b]
    P = pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), m.body_pos[b].copy())
    return P * pin.SE3(np.eye(3), m.jnt_pos[j].copy())


def _wanted(origin: dict) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*[origin[a] for a in ORIGIN[3:]]), np.array([origin[a] for a in ORIGIN[:3]]))


def _attributes(root) -> dict:
    return {(el.tag, el.get("name"), k): v for el in root.iter() if isinstance(el.tag, str)
            for k, v in el.attrib.items()}


def test_the_imported_values_are_mujocos_own(arm):
    """The premise of the tests below: pm2e's import of the arm and MuJoCo's compiled model agree."""
    path, d = arm
    m = _mujoco(etree.parse(str(path)))
    p = d.parameters()
    for body, joint in (("upper", "shoulder"), ("fore", "elbow")):
        got = _body_origin(m, body, joint)
        want = _wanted(_origins(d, [joint], {})[joint])
        assert np.abs(got.translation - want.translation).max() < 1e-15  # measured 0
        assert np.abs(got.rotation - want.rotation).max() < 1e-15  # measured 2.8e-17
    assert m.jnt_stiffness[0] == pytest.approx(p["shoulder.stiffness"].value, rel=1e-14)
    assert m.qpos_spring[0] == pytest.approx(p["shoulder.rest"].value, rel=1e-14)  # 5 deg, in rad


def test_springs_and_body_poses_read_back_by_mujoco_equal_the_design(arm, tmp_path):
    path, d = arm
    values = {"shoulder.stiffness": 412.5, "shoulder.rest": 0.2, "elbow.rest": 0.031,
              "shoulder.origin.x": 0.02, "shoulder.origin.z": 0.12, "shoulder.origin.yaw": 0.5,
              "elbow.origin.y": 0.015, "elbow.origin.pitch": 0.4, "elbow.origin.roll": -0.1}
    doc = _edit(path, d, values, tmp_path / "best.xml")
    m = _mujoco(doc)
    jid = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("shoulder", "elbow")}
    assert m.jnt_stiffness[jid["shoulder"]] == pytest.approx(412.5, rel=1e-14)
    assert m.qpos_spring[m.jnt_qposadr[jid["shoulder"]]] == pytest.approx(0.2, rel=1e-14)  # written in degrees
    assert m.qpos_spring[m.jnt_qposadr[jid["elbow"]]] == pytest.approx(0.031, rel=1e-14)
    assert m.jnt_stiffness[jid["elbow"]] == pytest.approx(800.0, rel=1e-14)  # not changed
    origins = _origins(d, ["shoulder", "elbow"], values)
    for body, joint in (("upper", "shoulder"), ("fore", "elbow")):
        got, want = _body_origin(m, body, joint), _wanted(origins[joint])
        assert np.abs(got.translation - want.translation).max() < 1e-15, body  # measured 2.8e-17
        assert np.abs(got.rotation - want.rotation).max() < 1e-14, body  # measured 1.1e-16
    el = {e.get("name"): e for e in doc.getroot().iter("body", "joint")}
    # each body keeps its kind of orientation; the spring is written on the joint, over its class
    assert el["upper"].get("euler") is not None and el["upper"].get("quat") is None
    assert el["fore"].get("quat") is not None and el["fore"].get("euler") is None
    assert el["shoulder"].get("class") == "spring" and el["shoulder"].get("stiffness") is not None


def test_every_attribute_not_changed_is_byte_identical(arm):
    path, d = arm
    before = _attributes(etree.parse(str(path)).getroot())
    doc = _edit(path, d, {"shoulder.stiffness": 300.0, "elbow.origin.x": 0.31, "shoulder.origin.pitch": 0.2},
                path.parent / "best.xml")  # the same folder: no file name rebased
    after = _attributes(doc.getroot())
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    # a moved position writes pos only, a turned body its orientation only
    assert changed == {("joint", "shoulder", "stiffness"), ("body", "fore", "pos"), ("body", "upper", "euler")}
    text = etree.tostring(doc, encoding="unicode")
    assert "<!-- a two-link arm -->" in text


def test_relative_file_names_are_rebased_for_the_new_folder(arm, tmp_path):
    path, d = arm
    out = tmp_path / "elsewhere" / "best.xml"
    doc = _edit(path, d, {"elbow.stiffness": 900.0}, out)
    new = next(doc.getroot().iter("mesh")).get("file")
    assert new != "meshes/shell.stl"
    assert os.path.realpath(os.path.join(out.parent, new)) == os.path.realpath(path.parent / "meshes" / "shell.stl")


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3), st.floats(-np.pi, np.pi), st.floats(-1.2, 1.2),
       st.floats(-np.pi, np.pi))
def test_any_new_origin_of_the_turned_body_reads_back_by_mujoco(arm, tmp_path_factory, xyz, roll, pitch, yaw):
    """P' = F^-1 O' C^-1 (module docstring) over origins: MuJoCo's P' C is the design's O'."""
    path, d = arm
    origin = {a: float(v) for a, v in zip(ORIGIN, [*xyz, roll, pitch, yaw])}
    doc = _edit(path, d, {f"shoulder.origin.{a}": v for a, v in origin.items()}, path)
    got, want = _body_origin(_mujoco(doc), "upper", "shoulder"), _wanted(origin)
    assert np.abs(got.translation - want.translation).max() < 2e-15  # measured <= 5.6e-17 over 300 random origins
    assert np.abs(got.rotation - want.rotation).max() < 2e-14  # measured <= 1.3e-15


def _refused(path, d, values, tmp_path, match):
    with pytest.raises(Pm2eError, match=match):
        _edit(path, d, values, tmp_path / "best.xml")


@pytest.mark.parametrize("joint, problem", [
    ("wrist", r"arm\.xml: --out: 'wrist\.stiffness' is not the spring of an MJCF hinge or slide"),
    ("twist", r"arm\.xml: line 22: <joint name=\"twist\">: --out: 'twist\.stiffness': the joint has no stiffness "
              "attribute")])
def test_a_spring_the_file_cannot_hold_is_refused_by_name(arm, tmp_path, joint, problem):
    """A ball joint's spring (no hinge or slide attribute), a hinge without a stiffness attribute."""
    path, d = arm
    doc = etree.parse(str(path))
    with pytest.raises(Pm2eError, match=problem):
        edit_mjcf(str(path), doc, [(f"{joint}.stiffness", "stiffness", joint, "stiffness", 10.0)], {},
                  str(tmp_path / "best.xml"))


@pytest.mark.parametrize("joint", ["effector_fixed", "upper__fixed"])
def test_an_origin_that_is_no_body_pose_is_refused_by_name(arm, tmp_path, joint):
    """A site's frame, and the offset of the shoulder's hinge in its body: no attribute holds them alone."""
    path, d = arm
    _refused(path, d, {f"{joint}.origin.x": 0.01}, tmp_path,
             rf"arm\.xml: --out: the origin of '{joint}' is not the pose of an MJCF body")


def test_a_document_with_an_include_is_refused_by_name(tmp_path, arm):
    _, d = arm
    path = tmp_path / "with_include.xml"
    path.write_text(ARM.replace("<worldbody>", '<include file="more.xml"/>\n  <worldbody>'))
    doc = etree.parse(str(path))
    with pytest.raises(Pm2eError, match=r"with_include\.xml: line \d+: <include>: --out: an MJCF file with "
                       "<include> cannot be written back"):
        edit_mjcf(str(path), doc, [("shoulder.stiffness", "stiffness", "shoulder", "stiffness", 1.0)], {},
                  str(tmp_path / "best.xml"))
