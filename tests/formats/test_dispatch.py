"""Which importer reads which file, and what every import shares (pm2e_pin.formats.dispatch): the
file's kind by what it is, the sidecar (its roles over the import's, its refusals), the end-effector
(--ee-link, a body cut off the leg it hung from) and the home pose as drawn, compared with MuJoCo's
qpos0 for an MJCF file and with the original tree's forward kinematics for a cut body."""
from __future__ import annotations

import shutil

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS, ROOT
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.dispatch import file_kind, read_any_source
from pm2e_pin.formats.tree import link_placement, placements_at_zero
from pm2e_pin.model.file_format import read_model_source

TOL = 1e-12  # measured: 0 (MJCF as drawn), 3e-17 (the cut body)
NS = 'xmlns:pm2e="https://pm2e-pin.github.io/ns/mechanism/1"'
DRAKE = """<robot name="pair" xmlns:drake="http://drake.mit.edu"><link name="base"/><link name="a"/>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <drake:ball_constraint><drake:ball_constraint_body_A name="a"/><drake:ball_constraint_body_B name="base"/>
    <drake:ball_constraint_p_AP value="0 0 0"/><drake:ball_constraint_p_BQ value="0 0 0"/></drake:ball_constraint>
</robot>"""


@pytest.mark.parametrize("path, kind", [
    (MODELS / "three_rps.mjcf.xml", "mjcf"), (MODELS / "three_rps.urdf", "native"),
    (ROOT / "tests/formats/onshape/fourbar.urdf", "onshape"),
    (ROOT / "tests/formats/gepetto/five_bar_plain.urdf", "native")])
def test_a_file_is_read_by_what_it_is(path, kind):
    assert file_kind(str(path)) == (kind, None)


def test_a_urdf_with_gepettos_yaml_beside_it_or_given_is_gepettos(tmp_path):
    folder = MODELS / "three_rps_gepetto"
    assert file_kind(str(folder / "robot.urdf")) == ("gepetto", str(folder / "robot.yaml"))
    plain = ROOT / "tests/formats/gepetto/five_bar_plain.urdf"
    yaml = ROOT / "tests/formats/gepetto/five_bar/robot.yaml"
    assert file_kind(str(plain), yaml) == ("gepetto", str(yaml))


def test_drake_and_xacro_files_are_recognised_by_their_elements_or_name(tmp_path):
    (tmp_path / "d.urdf").write_text(DRAKE)
    assert file_kind(str(tmp_path / "d.urdf")) == ("drake", None)
    (tmp_path / "x.urdf").write_text('<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                                     '<xacro:property name="L" value="1"/><link name="a"/></robot>')
    (tmp_path / "y.xacro").write_text('<robot name="r"><link name="a"/></robot>')
    assert file_kind(str(tmp_path / "x.urdf")) == ("xacro", None) == file_kind(str(tmp_path / "y.xacro"))
    (tmp_path / "s.xml").write_text("<sdf/>")
    with pytest.raises(ModelError, match=r"s\.xml: line 1: <sdf>: is not a URDF \(<robot>\), an MJCF file"):
        file_kind(str(tmp_path / "s.xml"))


def test_a_native_file_is_read_exactly_as_the_native_loader_reads_it():
    for name in ("three_rps.urdf", "ur10.pm2e.xml"):
        assert read_any_source(MODELS / name) == read_model_source(MODELS / name)
    # --closures makes any URDF Gepetto's: YAML that does not fit it is refused naming the YAML and the frame
    with pytest.raises(ModelError, match=r"robot\.yaml: closed_loop\[0\]: frame 'closedloop2_A' is neither a link"):
        read_any_source(MODELS / "three_rps.urdf", closures=MODELS / "three_rps_gepetto/robot.yaml")


def test_a_sidecar_names_its_model_and_its_roles_win():
    """The Gepetto 3-RPS's sidecar: the files in order (URDF, YAML, sidecar); the motors' stiffness and
    rest are the sidecar's (Gepetto's format has none: the plain import's are None)."""
    plain = read_any_source(MODELS / "three_rps_gepetto/robot.urdf")
    source = read_any_source(MODELS / "three_rps_gepetto.pm2e.xml")
    assert [f.split("/")[-1] for f in source.files] == ["robot.urdf", "robot.yaml", "three_rps_gepetto.pm2e.xml"]
    sidecar = etree.parse(str(MODELS / "three_rps_gepetto.pm2e.xml")).getroot()
    for el in sidecar:
        role = source.extension.joints[el.get("name")]
        assert (role.role, role.stiffness, role.rest) == ("actuated", float(el.get("stiffness")),
                                                          float(el.get("rest")))
        assert plain.extension.joints[el.get("name")].stiffness is None
    assert source.extension.loops == plain.extension.loops


@pytest.mark.parametrize("root, problem", [
    ('<pm2e:extension {ns} urdf="three_rps_gepetto/robot.urdf" colour="red"/>', "unknown attribute 'colour'"),
    ('<pm2e:extension {ns}/>', "give the model file with urdf= (or model=), once"),
    ('<pm2e:extension {ns} urdf="a.urdf" model="b.urdf"/>', "give the model file with urdf= (or model=), once")])
def test_a_sidecar_that_does_not_name_one_model_is_refused(tmp_path, root, problem):
    shutil.copytree(MODELS / "three_rps_gepetto", tmp_path / "three_rps_gepetto")
    (tmp_path / "s.xml").write_text(root.format(ns=NS))
    with pytest.raises(ModelError) as err:
        read_any_source(tmp_path / "s.xml")
    assert str(err.value) == f"{tmp_path / 's.xml'}: line 1: <pm2e:extension>: {problem}"


def test_an_extension_file_that_is_not_one_and_a_second_end_effector_are_refused(tmp_path):
    (tmp_path / "e.xml").write_text('<robot name="r"/>')
    with pytest.raises(ModelError, match=r"e\.xml: line 1: <robot name=\"r\">: an extension file's root must be"):
        read_any_source(MODELS / "three_rps.mjcf.xml", extension=tmp_path / "e.xml")
    (tmp_path / "e.xml").write_text(f'<pm2e:extension {NS}>\n<pm2e:end_effector name="p" link="platform"/>'
                                    '</pm2e:extension>')
    with pytest.raises(ModelError, match=r"e\.xml: line 2: .*the sidecar already declares the end-effector"):
        read_any_source(MODELS / "three_rps.mjcf.xml", extension=tmp_path / "e.xml", end_effector_link="platform_a1")
    (tmp_path / "e.xml").write_text(f'<pm2e:extension {NS}>\n<pm2e:pose name="home"><pm2e:ee name="effector" '
                                    'xyz="0 0 0.25" rpy="0 0 0"/></pm2e:pose></pm2e:extension>')
    with pytest.raises(ModelError, match=r"e\.xml: .*pose 'home' is already defined by the model"):
        read_any_source(MODELS / "three_rps_gepetto/robot.urdf", extension=tmp_path / "e.xml")


@pytest.mark.parametrize("site", [None, "platform_a1", "platform_a3"])
def test_the_mjcf_home_is_the_model_as_drawn_at_mujocos_qpos0(site):
    """Without named poses the home pose is the end-effector's placement as drawn: the default site
    'effector' or the --ee-link site, where MuJoCo's mj_kinematics puts it at qpos0."""
    source = read_any_source(MODELS / "three_rps.mjcf.xml", end_effector_link=site)
    mj = mujoco.MjModel.from_xml_path(str(MODELS / "three_rps.mjcf.xml"))
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    (ee,) = source.extension.end_effectors
    i = mj.site(site or "effector").id
    xyz, rpy = source.extension.poses["home"].ee[ee.name]
    assert source.extension.home == "home" and "pose 'home': the model as drawn (all joints zero)" in source.imported
    assert ee.link == "platform" and mj.body(mj.site_bodyid[i]).name == "platform"
    # the EE body (the floating platform) is where MuJoCo puts the site's body, its reference point on it
    # is the site
    M = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))
    assert np.abs(M.translation - d.xpos[mj.site_bodyid[i]]).max() < TOL
    assert np.abs(M.rotation - d.xmat[mj.site_bodyid[i]].reshape(3, 3)).max() < TOL
    assert np.abs(M.act(np.array(ee.reference)) - d.site_xpos[i]).max() < TOL


def test_an_end_effector_hung_at_a_legs_end_is_cut_off_as_its_own_body():
    """The Gepetto 3-RPS's effector hangs at leg 1's end (body leg1_sph3): it gets a floating joint, leg 1
    a weld at its old place (the tip), with a note; the joints and links of the original tree plus the
    tip, the floating joint; the tip where the original tree's forward kinematics put the body, the
    reference point where it put the effector link (all joints zero)."""
    urdf = MODELS / "three_rps_gepetto/robot.urdf"
    original = etree.parse(str(urdf)).getroot()
    source = read_any_source(urdf)
    cut = etree.fromstring(source.urdf_xml.encode())
    assert any("end-effector 'effector': body 'leg1_sph3' given its own floating joint, the leg it hung from "
               "welded to it (loop 'leg1_sph3__pm2e_cut')" in n for n in source.imported)
    loop = source.extension.loops[0]
    assert (loop.name, loop.kind, loop.link, loop.to) == ("leg1_sph3__pm2e_cut", "weld", "leg1_sph3__pm2e_tip",
                                                          "leg1_sph3")
    names = {el.get("name") for el in original.findall("joint")}
    assert {el.get("name") for el in cut.findall("joint")} == names | {"leg1_sph3__pm2e_free"}
    assert {el.get("name") for el in cut.findall("link")} == {el.get("name") for el in original.findall("link")} | \
        {"leg1_sph3__pm2e_tip"}
    free = cut.find("joint[@name='leg1_sph3__pm2e_free']")
    assert free.get("type") == "floating" and free.find("origin") is None
    m0, d0 = placements_at_zero(original, str(urdf))
    m1, d1 = placements_at_zero(cut, str(urdf))
    tip, body = link_placement(m1, d1, "leg1_sph3__pm2e_tip"), link_placement(m0, d0, "leg1_sph3")
    assert np.abs(tip.homogeneous - body.homogeneous).max() < TOL
    (ee,) = source.extension.end_effectors
    assert ee.link == "leg1_sph3"
    effector = link_placement(m0, d0, "effector").translation
    assert np.abs(body.act(np.array(ee.reference)) - effector).max() < TOL
