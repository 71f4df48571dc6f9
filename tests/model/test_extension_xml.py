"""model/extension_xml.py: reading the pm2e elements of a small URDF written in tmp_path and of
Mechanism III (against the file read with lxml), the declared directions, a sidecar merged, couplings and
tendons written back and read again; refusals naming the file, the element and the problem."""
from __future__ import annotations

import pytest
from conftest import MODELS
from lxml import etree
from support import MINI

from pm2e_pin.errors import ModelError
from pm2e_pin.model.extension import NS, Coupling, Extension, TendonSpring
from pm2e_pin.model.extension_xml import (merge_extensions, read_extension, resolve_directions,
                                          write_couplings_and_tendons)
from pm2e_pin.model.urdf import read_xml


def extension_of(tmp_path, text, name="m.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path, read_extension(read_xml(path).getroot(), str(path))


def test_the_small_models_extension(tmp_path):
    _, ext = extension_of(tmp_path, MINI)
    assert ext.planar is True
    assert [(e.name, e.link, e.reference) for e in ext.end_effectors] == [("ee", "ee", (0.0, 0.0, 0.0))]
    assert [(lp.name, lp.kind, lp.link, lp.to, lp.pair_dofs) for lp in ext.loops] == [("leg", "planar", "tip",
                                                                                      "ee_a", 0)]
    j1, j2 = ext.joints["j1"], ext.joints["j2"]
    assert (j1.role, j1.stiffness, j1.elastic) == ("zero_stiffness", None, False)
    assert (j2.role, j2.stiffness, j2.rest, j2.elastic) == ("passive_compliant", 100.0, 0.05, True)
    assert j2.where == 'line 18: <pm2e:joint name="j2">'


def test_mechanism_III_is_its_file():
    path = MODELS / "mechanism_III.urdf"
    root = read_xml(path).getroot()
    ext = read_extension(root, str(path))
    raw = etree.parse(str(path)).getroot()
    assert [(lp.name, lp.kind, lp.link, lp.to) for lp in ext.loops] == [
        (el.get("name"), el.get("type"), el.get("link"), el.get("to")) for el in raw.iter(f"{{{NS}}}loop")]
    roles = {el.get("name"): (el.get("role"), el.get("stiffness"), el.get("rest")) for el in raw.iter(f"{{{NS}}}joint")
             if el.getparent() is raw}
    assert {n: (r.role, r.stiffness, r.rest) for n, r in ext.joints.items()} == {
        n: (role, k and float(k), rest and float(rest)) for n, (role, k, rest) in roles.items()}
    assert list(ext.poses) == [el.get("name") for el in raw.iter(f"{{{NS}}}pose")]
    assert ext.home == "III-a" and ext.planar


@pytest.mark.parametrize("text, planar, axes", [
    ("translations", False, ("x", "y", "z")), ("rotations", False, ("rx", "ry", "rz")),
    ("y x", True, ("x", "y")), ("rz, translations", True, ("rz", "x", "y")), ("z rx", False, ("rx", "z"))])
def test_directions_in_the_analysis_order(text, planar, axes):
    assert resolve_directions(text, planar, "f", "e") == axes


@pytest.mark.parametrize("text, planar, problem", [
    ("", True, "directions='' names no direction"),
    ("x w", True, "direction 'w' is not one of translations, rotations, rz, x, y (the planar analysis space"),
    ("z", True, "direction 'z' is not one of"),
    ("x translations", False, "direction 'x' is given twice in directions='x translations'"),
])
def test_bad_directions(text, planar, problem):
    with pytest.raises(ModelError) as exc:
        resolve_directions(text, planar, "f.urdf", "<pm2e:end_effector>")
    assert str(exc.value).startswith("f.urdf: <pm2e:end_effector>: ") and problem in str(exc.value)


BAD = [
    ('<pm2e:joint name="j1" role="zero_stiffness"/>', '<pm2e:joint name="j1" role="springy"/>',
     'line 17: <pm2e:joint name="j1">',
     "role 'springy' is not one of actuated, passive_compliant, zero_stiffness, locked"),
    ('<pm2e:joint name="j1" role="zero_stiffness"/>', '<pm2e:joint name="j2" role="zero_stiffness"/>',
     'line 18: <pm2e:joint name="j2">', "joint 'j2' has two <pm2e:joint> entries"),
    ('<pm2e:end_effector name="ee" link="ee"/>', '<pm2e:end_effector name="ee" link="ee" size="3"/>',
     'line 15: <pm2e:end_effector name="ee">', "unknown attribute 'size'"),
    ('<link name="tip"/>', '<link name="tip"><pm2e:loop name="x" type="weld" link="tip" to="ee"/></link>',
     'line 7: <pm2e:loop name="x">',
     'a pm2e element inside line 7: <link name="tip"> is ignored: put it directly in line 2: <robot name="mini">'),
    ('<pm2e:mechanism planar="true"/>', '<pm2e:mechanism planar="true"><pm2e:joint name="j1"/></pm2e:mechanism>',
     'line 14: <pm2e:joint name="j1">', "inside line 14: <pm2e:mechanism>, which takes no child elements"),
    ('<pm2e:loop name="leg" type="planar" link="tip" to="ee_a"/>', '<pm2e:loop name="leg" type="planar" to="ee_a"/>',
     'line 16: <pm2e:loop name="leg">', "missing attribute 'link'"),
]


@pytest.mark.parametrize("old, new, element, problem", BAD, ids=[b[3][:24] for b in BAD])
def test_refusals_name_file_element_problem(tmp_path, old, new, element, problem):
    assert old in MINI
    path = tmp_path / "m.urdf"
    path.write_text(MINI.replace(old, new, 1))
    with pytest.raises(ModelError) as exc:
        read_extension(read_xml(path).getroot(), str(path))
    msg = str(exc.value)
    assert msg.startswith(f"{path}: {element}: ") and problem in msg and "\n" not in msg, msg


SIDECAR = f"""<?xml version="1.0"?>
<pm2e:extension xmlns:pm2e="{NS}" urdf="m.urdf">
  <pm2e:pose name="p"><pm2e:ee name="ee" xyz="0.1 0 0"/></pm2e:pose>
  <pm2e:joint name="JOINT" role="zero_stiffness"/>
</pm2e:extension>
"""


def test_a_sidecar_merges_and_names_what_it_repeats(tmp_path):
    base_path, base = extension_of(tmp_path, MINI.replace('<pm2e:joint name="j1" role="zero_stiffness"/>', ""))
    side_path, extra = extension_of(tmp_path, SIDECAR.replace("JOINT", "j1"), "m.pm2e.xml")
    merged = merge_extensions(base, extra, str(side_path))
    assert merged.joints["j1"].role == "zero_stiffness" and list(merged.poses) == ["p"]
    assert merged.loops == base.loops and merged.end_effectors == base.end_effectors
    _, again = extension_of(tmp_path, SIDECAR.replace("JOINT", "j2"), "m2.pm2e.xml")
    with pytest.raises(ModelError) as exc:
        merge_extensions(base, again, str(tmp_path / "m2.pm2e.xml"))
    assert str(exc.value) == (f'{tmp_path / "m2.pm2e.xml"}: line 4: <pm2e:joint name="j2">: joint \'j2\' already '
                              "has a role in the URDF")


def test_a_sidecar_holds_only_pm2e_elements(tmp_path):
    path = tmp_path / "s.pm2e.xml"
    path.write_text(SIDECAR.replace("  <pm2e:pose", '  <link name="x"/>\n  <pm2e:pose'))
    with pytest.raises(ModelError, match=r's\.pm2e\.xml: line 3: <link name="x">: only pm2e elements belong'):
        read_extension(read_xml(path).getroot(), str(path))


def test_couplings_and_tendons_written_back_read_the_same(tmp_path):
    ext = Extension(couplings=(Coupling("c1", "j1", "j2", (0.1, -2.0, 0.5), joint_ref=0.3, to_ref=0.05),
                               Coupling("hold", "j2", None, (0.25,))),
                    tendons=(TendonSpring("t", (("j1", 1.0), ("j2", -0.5)), 40.0, 0.02),
                             TendonSpring("servo", (("j2", 2.0),), 7.5)))
    root = etree.fromstring(MINI.encode())
    write_couplings_and_tendons(root, ext)
    path = tmp_path / "w.urdf"
    path.write_bytes(etree.tostring(root))
    back = read_extension(read_xml(path).getroot(), str(path))
    strip = lambda items: [type(i)(**{**i.__dict__, "where": ""}) for i in items]  # noqa: E731
    assert strip(back.couplings) == list(ext.couplings)
    assert strip(back.tendons) == list(ext.tendons)
