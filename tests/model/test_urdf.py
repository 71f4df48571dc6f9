"""model/urdf.py: safe XML, the numbers of URDF attributes and the checked tree, on small URDFs written
in tmp_path and on Mechanism I; every refusal one line naming the file, the element (with its line) and
the problem."""
from __future__ import annotations

import pytest
from conftest import MODELS
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.model.urdf import CONTINUOUS_LIMIT, pinocchio_urdf, read_numbers, read_urdf_tree, read_xml

SMALL = """<?xml version="1.0"?>
<robot name="small">
  <link name="base"/>
  <link name="a"/>
  <link name="b"/>
  <joint name="ja" type="revolute">
    <parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="jb" type="prismatic">
    <parent link="a"/><child link="b"/><origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def tree_of(tmp_path, text):
    path = tmp_path / "r.urdf"
    path.write_text(text)
    return path, read_urdf_tree(read_xml(path).getroot(), str(path))


def test_a_small_tree(tmp_path):
    _, tree = tree_of(tmp_path, SMALL)
    assert tree.name == "small" and tree.links == ("base", "a", "b") and tree.root == "base"
    assert tree.parent_joint == {"a": "ja", "b": "jb"}
    ja, jb = tree.joints["ja"], tree.joints["jb"]
    assert (ja.type, ja.parent, ja.child, ja.lower, ja.upper, ja.axis) == ("revolute", "base", "a", -1.0, 2.0,
                                                                          (0.0, 0.0, 1.0))
    assert (jb.type, jb.lower, jb.upper, jb.axis) == ("prismatic", 0.0, 0.5, (1.0, 0.0, 0.0))
    assert ja.where == 'line 6: <joint name="ja">'


def test_mechanism_I_tree_is_its_files():
    path = MODELS / "mechanism_I.urdf"
    root = etree.parse(str(path)).getroot()
    tree = read_urdf_tree(read_xml(path).getroot(), str(path))
    assert tree.links == tuple(el.get("name") for el in root.findall("link"))
    assert list(tree.joints) == [el.get("name") for el in root.findall("joint")]
    for el in root.findall("joint"):
        j = tree.joints[el.get("name")]
        assert (j.type, j.parent, j.child) == (el.get("type"), el.find("parent").get("link"),
                                               el.find("child").get("link"))
        limit = el.find("limit")
        if limit is not None:
            assert (j.lower, j.upper) == (float(limit.get("lower")), float(limit.get("upper")))


JB, IN_JB = 'line 10: <joint name="jb">', ' in <joint name="jb">'
BAD = [
    ('<joint name="jb" type="prismatic">', '<joint name="jb" type="slider">', JB,
     "unknown joint type 'slider'"),
    ('<parent link="a"/>', '<parent link="ghost"/>', JB, "parent link 'ghost' does not exist"),
    ('lower="0" upper="0.5"', 'lower="0.6" upper="0.5"', JB, "<limit> lower=0.6 is above upper=0.5"),
    ('<axis xyz="1 0 0"/>', '<axis xyz="0 0 0"/>', JB, '<axis xyz="0 0 0"> has zero length'),
    ('<axis xyz="1 0 0"/>', '<axis xyz="1 0"/>', "line 11: <axis>" + IN_JB, "attribute xyz='1 0' needs 3 numbers"),
    ('xyz="0.1 0 0"', 'xyz="0.1 nan 0"', "line 11: <origin>" + IN_JB, "attribute xyz='0.1 nan 0' is not finite"),
    ('xyz="0.1 0 0"', 'xyz="1_0 0 0"', "line 11: <origin>" + IN_JB, "attribute xyz='1_0 0 0' is not numeric"),
    ('<link name="b"/>', '<link name="a"/>', 'line 5: <link name="a">', "link 'a' is defined twice"),
    ('<parent link="a"/><child link="b"/>', '<parent link="base"/><child link="a"/>', '<link name="a">',
     "has two parent joints, 'ja' and 'jb' (write a closed loop as a <pm2e:loop>"),
    ('<limit lower="0" upper="0.5" effort="1" velocity="1"/>', "", JB,
     "a prismatic joint needs a <limit"),
]


@pytest.mark.parametrize("old, new, element, problem", BAD, ids=[b[3][:30] for b in BAD])
def test_refusals_name_file_element_problem(tmp_path, old, new, element, problem):
    path = tmp_path / "r.urdf"
    assert old in SMALL
    path.write_text(SMALL.replace(old, new, 1))
    with pytest.raises(ModelError) as exc:
        read_urdf_tree(read_xml(path).getroot(), str(path))
    msg = str(exc.value)
    assert msg.startswith(f"{path}: {element}: ") and problem in msg and "\n" not in msg, msg


def test_malformed_xml_names_the_line(tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(SMALL.replace("</robot>", "</robt>"))
    with pytest.raises(ModelError, match=r"r\.urdf: line 14: not well-formed XML"):
        read_xml(path)


def test_entities_are_not_expanded(tmp_path):
    """No external entity is read (a URDF cannot pull in /etc/passwd): refused by the line that uses it."""
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET")
    path = tmp_path / "r.urdf"
    path.write_text(SMALL.replace('<?xml version="1.0"?>\n', f'<?xml version="1.0"?>\n<!DOCTYPE robot '
                                  f'[<!ENTITY s SYSTEM "file://{secret}">]>\n').replace('name="small"', 'name="&s;"'))
    with pytest.raises(ModelError) as exc:
        read_xml(path)
    assert str(exc.value).startswith(f"{path}: line 3: not well-formed XML (Attribute references external entity")
    assert "TOPSECRET" not in str(exc.value)


@pytest.mark.parametrize("text, n, problem", [
    (None, 3, "missing attribute 'xyz'"), ("1 2", (3, 4), "needs 3 to 4 numbers"), ("1 2 inf", 3, "is not finite")])
def test_read_numbers(text, n, problem):
    with pytest.raises(ModelError, match=problem):
        read_numbers(text, n, "f.urdf", "<origin>", "xyz")
    assert read_numbers("1 -2.5e-3 3", 3, "f.urdf", "<origin>", "xyz") == (1.0, -2.5e-3, 3.0)


def test_continuous_joints_become_revolutes_with_wide_limits():
    xml = SMALL.replace('type="revolute"', 'type="continuous"')
    out = etree.fromstring(pinocchio_urdf(xml).encode())
    (ja,) = out.findall("joint[@name='ja']")
    assert ja.get("type") == "revolute"
    assert float(ja.find("limit").get("lower")) == -CONTINUOUS_LIMIT
    assert float(ja.find("limit").get("upper")) == CONTINUOUS_LIMIT
    assert pinocchio_urdf(SMALL) is SMALL
