"""Model parameters by name (pm2e_pin.model.overrides): each change is the model file edited by hand."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import model_path
from lxml import etree

import pm2e_pin
from pm2e_pin.formats import load_design
from pm2e_pin.model.extension import NS
from pm2e_pin.model.overrides import ParameterError, parse_set
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map


def K(mech, pose, loading="thesis"):
    return pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, pose), loading).K.values


def edited(tmp_path, name, edit):
    doc = etree.parse(str(model_path(name)))
    edit(doc.getroot())
    path = tmp_path / name
    doc.write(str(path))
    return pm2e_pin.load_mechanism(path)


def set_and_edited(tmp_path, joint, attribute, value):
    """Mechanism I with ``<pm2e:joint name=joint attribute=value>``: by --set, and as an edited file."""
    design = load_design(model_path("mechanism_I.urdf"))
    changed = design.mechanism(design.resolve([(f"{joint}.{attribute}", value)]))

    def edit(root):
        root.find(f"{{{NS}}}joint[@name='{joint}']").set(attribute, repr(value))
    return changed, edited(tmp_path, "mechanism_I.urdf", edit)


def test_a_changed_joint_stiffness_is_the_file_with_that_stiffness(tmp_path):
    mech, ref = set_and_edited(tmp_path, "leg2_p", "stiffness", 350.0)
    assert np.array_equal(K(mech, "I-a"), K(ref, "I-a"))


def test_doubling_every_spring_doubles_the_unloaded_stiffness():
    """K = J_e^-T K_q J_e^-1 (Eq. 2.59) is linear in the joint stiffnesses: a physics check of --set."""
    design = load_design(model_path("mechanism_I.urdf"))
    k = design.parameters()["leg1_p.stiffness"].value
    mech = design.mechanism(design.resolve([("leg*_p.stiffness", 2 * k)]))
    base = design.mechanism()
    assert np.allclose(K(mech, "I-d", "none"), 2 * K(base, "I-d", "none"), rtol=1e-13, atol=0)


def test_a_joint_origin_is_the_urdf_origin(tmp_path):
    design = load_design(model_path("mechanism_I.urdf"))
    params = design.parameters()
    x = params["leg1_r1.origin.x"].value
    mech = design.mechanism(design.resolve([("leg1_r1.origin.x", x - 0.002)]))

    def edit(root):
        o = root.find("joint[@name='leg1_r1']/origin")
        xyz = o.get("xyz").split()
        xyz[0] = repr(float(xyz[0]) - 0.002)
        o.set("xyz", " ".join(xyz))
    ref = edited(tmp_path, "mechanism_I.urdf", edit)
    assert np.array_equal(K(mech, "I-a"), K(ref, "I-a"))
    assert not np.allclose(K(mech, "I-a"), K(design.mechanism(), "I-a"))


def test_a_flexure_section_changes_its_joints_stiffness_by_eq_3_10():
    design = load_design(model_path("mechanism_IV.urdf"))
    t = design.parameters()["leg1_flexure.t"].value
    mech = design.mechanism(design.resolve([("leg1_flexure.t", 1.2 * t)]))
    base = design.mechanism()
    k = {m: next(j for c in m.chains for j in c.joints if j.name == "leg1_r2").role.stiffness for m in (mech, base)}
    fl = next(f for f in base.source.extension.flexures if f.name == "leg1_flexure")
    w, L, G = fl.w, fl.L, fl.G
    eq_3_10 = (w / (1.2 * t) - 0.373) * 4 * G * (1.2 * t) ** 4 / (3 * L)
    assert k[mech] == pytest.approx(eq_3_10, rel=1e-14) and k[mech] != k[base]


def test_a_beam_section_changes_the_structural_stiffness():
    design = load_design(model_path("mechanism_II.urdf"))
    names = [n for n in design.parameters() if n.endswith("_beam.h")]
    assert names
    mech = design.mechanism(design.resolve([("*_beam.h", 2 * design.parameters()[names[0]].value)]))
    assert not np.allclose(K(mech, "II-a"), K(design.mechanism(), "II-a"))


def test_roles_of_a_sidecar_and_of_the_command_line_are_parameters():
    assert "shoulder_pan_joint.stiffness" in load_design(model_path("ur10.pm2e.xml")).parameters()
    from pm2e_pin.cli.common import parse_joint_stiffness
    from pm2e_pin.model.file_format import example_robot_data_dir
    urdf = f"{example_robot_data_dir()}/ur_description/urdf/ur10_robot.urdf"
    design = load_design(urdf, joint_stiffness=parse_joint_stiffness("*=5e4@0"), end_effector_link="tool0")
    mech = design.mechanism(design.resolve([("elbow_joint.stiffness", 1e5)]))
    k = {j.name: j.role.stiffness for c in mech.chains for j in c.joints}
    assert k["elbow_joint"] == 1e5 and k["shoulder_pan_joint"] == 5e4


@pytest.mark.parametrize("name, value, problem", [
    ("leg1_p.stifness", 1.0, "unknown parameter 'leg1_p.stifness' (close matches: leg1_p.stiffness"),
    ("leg1_r1.stiffness", 1.0, "joint 'leg1_r1' has role zero_stiffness"),
    ("leg9_*.stiffness", 1.0, "unknown parameter 'leg9_*.stiffness'"),
    ("leg1_p.stiffness", -5.0, "'leg1_p.stiffness' = -5: must be positive (N/m)"),
    ("leg1_p.rest", float("inf"), "is not finite"),
])
def test_bad_parameters_say_what_is_wrong(name, value, problem):
    design = load_design(model_path("mechanism_I.urdf"))
    with pytest.raises(ParameterError) as exc:
        design.resolve([(name, value)])
    assert problem in str(exc.value)


def test_a_flexure_joints_stiffness_points_to_the_flexure():
    design = load_design(model_path("mechanism_IV.urdf"))
    with pytest.raises(ParameterError, match="takes its stiffness from cross flexure 'leg1_flexure'"):
        design.resolve([("leg1_r2.stiffness", 3.0)])
    with pytest.raises(ParameterError, match="w/t = 0.2 gives no positive stiffness"):
        design.mechanism(design.resolve([("leg1_flexure.w", 0.0004)]))


def test_parse_set():
    assert parse_set("a.stiffness=3, b*.rest=-0.5") == [("a.stiffness", 3.0), ("b*.rest", -0.5)]
    with pytest.raises(ParameterError, match="'x' is not NAME=VALUE"):
        parse_set("x")


def test_a_design_maps_like_its_model_file(tmp_path):
    mech, ref = set_and_edited(tmp_path, "leg3_p", "rest", 0.13)
    a = stiffness_map(mech, make_grid(mech, "x=0.17:0.19:3,y=0.14:0.15:2", "rz=0"), progress=False)
    b = stiffness_map(ref, make_grid(ref, "x=0.17:0.19:3,y=0.14:0.15:2", "rz=0"), progress=False)
    assert np.array_equal(a.K, b.K)
