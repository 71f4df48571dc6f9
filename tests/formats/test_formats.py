"""Other formats give the same mechanism: MJCF, Gepetto's URDF + YAML, xacro, Drake's ball constraints,
and `pm2e export` writes it back in the pm2e form. Bad input: one line naming file, element, problem."""
from __future__ import annotations

import json
import shutil
import sys
import textwrap

import numpy as np
import pytest
from conftest import MODELS, ROOT
from support import run

import pm2e_pin
from pm2e_pin import formats
from pm2e_pin.errors import ModelError
from pm2e_pin.statics.cartesian import stiffness

sys.path.insert(0, str(ROOT / "scripts"))
import generate_models  # noqa: E402

FORMS = {"MJCF": "three_rps.mjcf.xml", "Gepetto": "three_rps_gepetto.pm2e.xml"}


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    """The bundled 3-RPS without its beams: the MJCF and Gepetto forms have none."""
    path = tmp_path_factory.mktemp("native") / "three_rps.urdf"
    generate_models.three_rps(beams=False).write(path)
    return pm2e_pin.load_mechanism(path)


def _K(mech, loading, pose="home"):
    return stiffness(mech, pm2e_pin.assemble(mech, pose), loading, structural=False).K.values


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("loading", ["none", "thesis", "exact"])
def test_the_same_mechanism_in_three_formats_gives_the_same_K(native, form, loading):
    mech = formats.load_mechanism(MODELS / FORMS[form])
    K0, K = _K(native, loading), _K(mech, loading)
    assert np.abs(K - K0).max() <= 1e-12 * np.abs(K0).max()


@pytest.mark.parametrize("form", FORMS)
def test_the_imports_say_what_was_imported(form):
    mech = formats.load_mechanism(MODELS / FORMS[form])
    assert mech.source.imported and ("as MuJoCo defines it" if form == "MJCF" else "Gepetto") in mech.source.imported[0]
    assert [c.loop.kind for c in mech.chains].count("ball") >= 2
    assert mech.home_pose == "home"


@pytest.mark.parametrize("form", FORMS)
def test_export_round_trips(tmp_path, form):
    out = tmp_path / "exported.urdf"
    run("export", MODELS / FORMS[form], "-o", out)
    mech, again = formats.load_mechanism(MODELS / FORMS[form]), pm2e_pin.load_mechanism(out)
    assert not again.source.imported  # a native pm2e file now
    for loading in ("none", "thesis", "exact"):
        assert np.array_equal(_K(mech, loading), _K(again, loading))
    run("export", out, "-o", tmp_path / "twice.urdf")

    def elements(path):
        return [line for line in path.read_text().splitlines() if "<!--" not in line]
    assert elements(tmp_path / "twice.urdf") == elements(out)  # exporting a native file changes nothing


def test_export_keeps_declared_directions_and_poses(tmp_path):
    out = tmp_path / "delta.urdf"
    run("export", MODELS / "delta.urdf", "-o", out)
    again = pm2e_pin.load_mechanism(out)
    assert again.directions == {"platform": ("x", "y", "z")} and list(again.poses) == ["home", "offset", "low"]
    orig = pm2e_pin.load_mechanism(MODELS / "delta.urdf")
    assert np.array_equal(_K(orig, "thesis", "offset"), _K(again, "thesis", "offset"))


def test_gepetto_closures_given_on_the_command_line(tmp_path):
    folder = tmp_path / "robot"
    shutil.copytree(MODELS / "three_rps_gepetto", folder)
    (folder / "loops.yaml").write_text((folder / "robot.yaml").read_text())
    (folder / "robot.yaml").unlink()
    out = run("stiffness", folder / "robot.urdf", "--closures", folder / "loops.yaml",
              "--joint-stiffness", "leg1_p=5000,leg2_p=5000,leg3_p=5000", "--no-structural", "--json")
    printed = json.loads(out.stdout)
    # the closures of the command line are those robot.yaml gives beside the bundled URDF
    from pm2e_pin.model.extension import JointRole
    roles = {n: JointRole(n, "actuated", 5000.0) for n in ("leg1_p", "leg2_p", "leg3_p")}
    bundled = pm2e_pin.load_mechanism(MODELS / "three_rps_gepetto" / "robot.urdf", joint_stiffness=roles)
    K = _K(bundled, printed["loading"])
    assert printed["axes"] == list(bundled.axes) and np.shape(printed["K"]) == K.shape
    assert np.abs(np.array(printed["K"]) - K).max() <= 1e-9 * np.abs(K).max()


GEPETTO_BAD = [("closed_loop: [['closedloop2_A', 'nowhere']]\ntype: ['3d']\nname_mot: ['leg1_p']\n",
                "closed_loop[0]: frame 'nowhere' is neither a link nor a joint of robot.urdf"),
               ("closed_loop: [['closedloop2_A', 'closedloop2_B']]\ntype: ['4d']\nname_mot: []\n",
                "type[0]: '4d' is not '6d' or '3d'"),
               ("closed_loop: [['closedloop2_A', 'closedloop2_B']]\ntype: ['3d']\nname_mot: []\nflavour: 1\n",
                "flavour: unknown key")]


@pytest.mark.parametrize("yaml_text, problem", GEPETTO_BAD)
def test_bad_gepetto_yaml_is_one_line(tmp_path, yaml_text, problem):
    folder = tmp_path / "robot"
    shutil.copytree(MODELS / "three_rps_gepetto", folder)
    (folder / "robot.yaml").write_text(yaml_text)
    out = run("info", folder / "robot.urdf", check=False)
    assert out.returncode == 2 and problem in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert "robot.yaml" in out.stderr


MJCF_BAD = [("<tendon tendon1=\"t\"/>", "an MJCF tendon equality cannot be represented"),
            ("<flex flex=\"f\"/>", "an MJCF flex equality cannot be represented")]


@pytest.mark.parametrize("element, problem", MJCF_BAD)
def test_an_mjcf_equality_the_package_cannot_represent_is_one_line(tmp_path, element, problem):
    text = (MODELS / "three_rps.mjcf.xml").read_text().replace("  </equality>", f"    {element}\n  </equality>")
    path = tmp_path / "m.xml"
    path.write_text(text)
    out = run("info", path, check=False)
    assert out.returncode == 2 and problem in out.stderr and "m.xml: line" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_mjcf_end_effector_site_from_the_command_line():
    mech = formats.load_mechanism(MODELS / "three_rps.mjcf.xml", end_effector_link="platform_a1")
    cfg = pm2e_pin.assemble(mech, "home")
    assert np.allclose(cfg.reference_point("platform_a1"), [0.08, 0.0, 0.25])


XACRO = """<?xml version="1.0"?>
<robot name="x_arm" xmlns:xacro="http://www.ros.org/wiki/xacro" xmlns:pm2e="https://pm2e-pin.github.io/ns/mechanism/1">
  <xacro:property name="L" value="0.3"/>
  <xacro:macro name="hinge" params="name parent child x">
    <link name="${child}"/>
    <joint name="${name}" type="continuous"><parent link="${parent}"/><child link="${child}"/>
      <origin xyz="${x} 0 0"/><axis xyz="0 0 1"/></joint>
    <pm2e:joint name="${name}" role="actuated" stiffness="100" rest="0"/>
  </xacro:macro>
  <link name="base"/>
  <xacro:hinge name="j1" parent="base" child="l1" x="0"/>
  <xacro:hinge name="j2" parent="l1" child="l2" x="${L}"/>
  <link name="tip"/>
  <joint name="tip_fixed" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="${L} 0 0"/></joint>
  <pm2e:mechanism planar="true"/>
  <pm2e:end_effector name="tip" link="tip"/>
  INCLUDE
</robot>
"""


ARM = """<?xml version="1.0"?>
<robot name="x_arm" xmlns:pm2e="https://pm2e-pin.github.io/ns/mechanism/1">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1e6" upper="1e6" effort="0" velocity="0"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1e6" upper="1e6" effort="0" velocity="0"/></joint>
  <joint name="tip_fixed" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
  <pm2e:joint name="j1" role="actuated" stiffness="100" rest="0"/>
  <pm2e:joint name="j2" role="actuated" stiffness="100" rest="0"/>
  <pm2e:mechanism planar="true"/>
  <pm2e:end_effector name="tip" link="tip"/>
</robot>
"""


def test_a_xacro_file_is_expanded_and_continuous_joints_are_revolutes(tmp_path):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO.replace("INCLUDE", ""))
    mech = formats.load_mechanism(path)
    assert [j.kind for j in mech.chains[0].joints] == ["revolute", "revolute"]
    assert "xacro" in mech.source.imported[0]
    expanded = tmp_path / "arm.urdf"  # the same arm written out by hand, with revolute joints
    expanded.write_text(ARM)
    plain = pm2e_pin.load_mechanism(expanded)
    pose = pm2e_pin.Pose({}, joints={"j1": 0.3, "j2": 0.5})
    for loading in ("none", "exact"):
        K = stiffness(mech, pm2e_pin.assemble(mech, pose), loading, structural=False).K.values
        K0 = stiffness(plain, pm2e_pin.assemble(plain, pose), loading, structural=False).K.values
        assert np.abs(K - K0).max() <= 1e-12 * np.abs(K0).max()


def test_an_unresolved_xacro_include_is_one_line(tmp_path):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO.replace("INCLUDE", '<xacro:include filename="missing_macros.xacro"/>'))
    out = run("info", path, check=False)
    assert out.returncode == 2 and "arm.urdf.xacro: xacro:" in out.stderr and "missing_macros.xacro" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def _drake_text(gap=0.0):
    """The Gepetto tree of the 3-RPS with its two closures as Drake ball constraints instead of robot.yaml."""
    text = (MODELS / "three_rps_gepetto" / "robot.urdf").read_text()
    loops = "".join(f"""
  <drake:ball_constraint>
    <drake:ball_constraint_body_A name="leg{i}_rod"/><drake:ball_constraint_body_B name="platform"/>
    <drake:ball_constraint_p_AP value="0 0 {gap}"/>
    <drake:ball_constraint_p_BQ value="{' '.join(repr(float(v)) for v in generate_models.three_rps_geometry(i)[2])}"/>
  </drake:ball_constraint>""" for i in (2, 3))
    return text.replace('<robot name="three_rps_gepetto">', '<robot name="drake_3rps" xmlns:drake="http://drake.mit.edu">'
                        ).replace("</robot>", loops + "\n</robot>")


def _drake_roles():
    from pm2e_pin.model.extension import JointRole
    roles = {f"leg{i}_p": JointRole(f"leg{i}_p", "actuated", 5000.0, 0.26 - generate_models._three_rps_drawn(i)[2],
                                    None, "test") for i in (1, 2, 3)}
    return {**roles, "*": JointRole("*", "zero_stiffness", where="test")}


def test_drake_ball_constraints_give_the_same_3rps(tmp_path, native):
    path = tmp_path / "drake_3rps.urdf"
    path.write_text(_drake_text())
    mech = formats.load_mechanism(path, joint_stiffness=_drake_roles(), end_effector_link="effector")
    assert "Drake" in mech.source.imported[0]
    for loading in ("none", "thesis", "exact"):
        K0, K = _K(native, loading), _K(mech, loading)
        assert np.abs(K - K0).max() <= 1e-12 * np.abs(K0).max()


def test_drake_ball_frames_that_do_not_coincide_are_one_line(tmp_path):
    path = tmp_path / "drake_3rps.urdf"
    path.write_text(_drake_text(gap=0.02))
    with pytest.raises(ModelError, match=r"do not coincide at the home pose .*0.02 m apart"):
        formats.load_mechanism(path, joint_stiffness=_drake_roles(), end_effector_link="effector")


def test_the_top_level_loader_dispatches_by_file_type():
    assert pm2e_pin.load_mechanism(MODELS / "three_rps.mjcf.xml").source.imported


def test_native_files_read_exactly_as_before():
    from pm2e_pin.model.mechanism import load_native_mechanism as native
    for name in ("mechanism_I.urdf", "ur10.pm2e.xml", "mechanism_IV.urdf"):
        a, b = native(MODELS / name), formats.load_mechanism(MODELS / name)
        assert a.source == b.source


def test_unknown_root_is_one_line(tmp_path):
    path = tmp_path / "x.xml"
    path.write_text(textwrap.dedent("<sdf/>"))
    out = run("info", path, check=False)
    assert out.returncode == 2 and "is not a URDF" in out.stderr


def test_without_the_xacro_package_a_xacro_file_says_how_to_install_it(tmp_path, monkeypatch):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO.replace("INCLUDE", ""))
    monkeypatch.setitem(sys.modules, "xacro", None)  # import xacro now raises ImportError
    with pytest.raises(ModelError, match=r"arm.urdf.xacro: reading a xacro file needs the xacro package: pip install"):
        formats.load_mechanism(path)
