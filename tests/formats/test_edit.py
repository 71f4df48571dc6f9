"""A design written in its model's own format (formats/edit.py, formats/mjcf_edit.py): the changed values
only, read back equal, the same stiffness; what a format cannot carry refused, nothing written."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import MODELS
from lxml import etree

import pm2e_pin
from pm2e_pin.formats import load_design
from pm2e_pin.formats.edit import write_design

SITES = Path(__file__).parent / "mjcf" / "three_rps_sites.mjcf.xml"
ORIGIN = ("x", "y", "z", "roll", "pitch", "yaw")


def _home_K(mech) -> np.ndarray:
    return pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, mech.home_pose), structural=False).K.values


def _same_design(design, values, written, **options):
    """Every parameter of the written model is the design's, and its K at home is the design's K."""
    back = load_design(written, **options)
    got = back.parameters()
    for name, p in design.parameters().items():
        want = values.get(name, p.value)
        if want is None:
            assert got[name].value is None, name
        elif ".origin." in name and name.rsplit(".", 1)[1] in ORIGIN[3:]:
            import pinocchio as pin
            joint = name.rsplit(".", 2)[0]
            R = [pin.rpy.rpyToMatrix(*[src(f"{joint}.origin.{a}") for a in ORIGIN[3:]])
                 for src in (lambda n: values.get(n, design.parameters()[n].value), lambda n: got[n].value)]
            assert np.abs(R[0] - R[1]).max() < 1e-12, name
        else:
            assert got[name].value == pytest.approx(want, rel=1e-12, abs=1e-12), name
    K0, K1 = _home_K(design.mechanism(values)), _home_K(back.mechanism())
    assert np.abs(K1 - K0).max() <= 1e-9 * np.abs(K0).max()


def test_an_mjcf_design_changes_the_attributes_it_maps_to_and_nothing_else(tmp_path):
    import pinocchio as pin
    d = load_design(SITES)
    params = d.parameters()
    # leg 2's base turned about its hinge's axis (z of its frame): the three angles change, the legs still close
    R = pin.rpy.rpyToMatrix(*[params[f"leg2_r.origin.{a}"].value for a in ORIGIN[3:]]) @ pin.rpy.rpyToMatrix(0, 0, 0.05)
    values = {"leg1_r.origin.x": 0.152, "leg1_r.origin.pitch": -1.29, "leg2_p.origin.x": 0.27, "leg1_p.rest": 0.001,
              "leg3_p.stiffness": 4000.0} | {f"leg2_r.origin.{a}": float(v) for a, v in zip(ORIGIN[3:],
                                                                                             pin.rpy.matrixToRpy(R))}
    out = tmp_path / "best.xml"
    written, notes = write_design(d, values, str(SITES), str(out))
    assert written == [str(out)] and notes == ()
    _same_design(d, values, out)
    text, before = out.read_text(), SITES.read_text()
    assert text.startswith(before[:before.index("<mujoco")])  # the declaration and the comments above, as they were
    assert "<!-- leg 1 on the platform -->" in text
    root, old = etree.fromstring(text.encode()), etree.fromstring(before.encode())
    body = {b.get("name"): b for b in root.iter("body")}
    assert body["leg1_cylinder"].get("euler") is not None and body["leg1_cylinder"].get("quat") is None
    assert body["leg2_cylinder"].get("quat") is not None and body["leg2_rod"].get("pos") == "0.27 0 0"
    joint = {j.get("name"): j for j in root.iter("joint")}
    # the spring of the default class, written on the joint itself
    assert joint["leg3_p"].get("stiffness") == "4000.0" and joint["leg1_p"].get("springref") == "0.001"
    assert joint["leg2_p"].get("stiffness") is None
    changed = {(e.tag, e.get("name")) for e, o in zip(root.iter(), old.iter())
               if isinstance(e.tag, str) and dict(e.attrib) != dict(o.attrib)}
    assert changed == {("body", "leg1_cylinder"), ("body", "leg2_cylinder"), ("body", "leg2_rod"),
                       ("joint", "leg1_p"), ("joint", "leg3_p")}


def test_an_mjcf_body_whose_move_would_move_a_point_mujoco_derives_is_refused(tmp_path):
    """models/three_rps.mjcf.xml's connects give the point on the platform as where the leg is drawn:
    moving a leg's base would move it too. Refused by name, nothing written."""
    path = MODELS / "three_rps.mjcf.xml"
    out = tmp_path / "best.xml"
    with pytest.raises(pm2e_pin.Pm2eError, match=r"--out: the design cannot be written in this format: "
                       r"leg1__b_fixed\.origin\.\w+ would read back as .* its importer derives it"):
        write_design(load_design(path), {"leg1_r.origin.x": 0.16}, str(path), str(out))
    assert not out.exists()


def test_an_mjcf_origin_that_is_no_body_pose_is_refused_by_name(tmp_path):
    """A site's frame (the URDF joint leg1_end_fixed) is no body's pose: no attribute holds its origin alone."""
    out = tmp_path / "best.xml"
    with pytest.raises(pm2e_pin.Pm2eError, match=r"three_rps_sites.mjcf.xml: --out: the origin of 'leg1_end_fixed' "
                       "is not the pose of an MJCF body"):
        write_design(load_design(SITES), {"leg1_end_fixed.origin.x": 0.01}, str(SITES), str(out))
    assert not out.exists()


def test_a_sidecar_design_writes_the_sidecar_and_the_urdf_it_now_extends(tmp_path):
    """models/ur10.pm2e.xml extends a package:// URDF: a changed origin writes BASE.urdf beside the sidecar,
    which then names it; a changed stiffness only the sidecar."""
    path = MODELS / "ur10.pm2e.xml"
    d = load_design(path)
    out = tmp_path / "best.pm2e.xml"
    values = {"elbow_joint.stiffness": 4.0e4, "wrist_1_joint.origin.y": 0.02}
    written, _ = write_design(d, values, str(path), str(out))
    assert written == [str(out), str(tmp_path / "best.urdf")]
    assert etree.parse(str(out)).getroot().get("urdf") == "best.urdf"
    _same_design(d, values, out)
    only = tmp_path / "stiffer.pm2e.xml"
    written, _ = write_design(d, {"elbow_joint.stiffness": 4.0e4}, str(path), str(only))
    assert written == [str(only)] and etree.parse(str(only)).getroot().get("urdf").startswith("package://")
    assert only.read_text().startswith(path.read_text()[:path.read_text().index("<pm2e:extension")])
    _same_design(d, {"elbow_joint.stiffness": 4.0e4}, only)


def test_a_gepetto_design_keeps_its_yaml_beside_the_urdf(tmp_path):
    path = MODELS / "three_rps_gepetto.pm2e.xml"
    d = load_design(path)
    values = {"leg1_p.stiffness": 4000.0, "leg1_r.origin.z": 0.005}
    out = tmp_path / "best.pm2e.xml"
    written, _ = write_design(d, values, str(path), str(out))
    assert written == [str(out), str(tmp_path / "best.urdf"), str(tmp_path / "best.yaml")]
    _same_design(d, values, out)
    urdf = MODELS / "three_rps_gepetto" / "robot.urdf"  # the URDF itself, with --extension
    d2 = load_design(urdf, extension=path)
    out2 = tmp_path / "robot2.urdf"
    written, _ = write_design(d2, values, str(urdf), str(out2), extension=str(path))
    assert written == [str(out2), str(tmp_path / "robot2.pm2e.xml"), str(tmp_path / "robot2.yaml")]
    _same_design(d2, values, out2, extension=tmp_path / "robot2.pm2e.xml")


def test_a_role_from_the_command_line_is_refused_by_name(tmp_path):
    from pm2e_pin.model.extension import JointRole
    path = MODELS / "three_rps_gepetto" / "robot.urdf"
    roles = {n: JointRole(n, "actuated", 5000.0, 0.0) for n in ("leg1_p", "leg2_p", "leg3_p")}
    d = load_design(path, joint_stiffness=roles)
    with pytest.raises(pm2e_pin.Pm2eError, match=r"--joint-stiffness: --out: 'leg1_p.stiffness' comes from "
                       "--joint-stiffness"):
        write_design(d, {"leg1_p.stiffness": 4000.0}, str(path), str(tmp_path / "best.urdf"))
    assert not (tmp_path / "best.urdf").exists()
