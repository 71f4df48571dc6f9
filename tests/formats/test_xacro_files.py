"""xacro expansion (pm2e_pin.formats.xacro_files): macros and properties expanded into the URDF tree,
no line numbers of the expanded document, and the bounds (elements evaluated, text length) and xacro's
own errors as one line naming the file."""
from __future__ import annotations

import pytest

from pm2e_pin.errors import ModelError
from pm2e_pin.formats import xacro_files
from pm2e_pin.formats.xacro_files import MAX_EXPANSIONS, expand

HEAD = '<?xml version="1.0"?>\n<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'

CHAIN = HEAD + """  <xacro:property name="L" value="0.25"/>
  <xacro:macro name="hinge" params="i parent">
    <link name="l${i}"/>
    <joint name="j${i}" type="revolute"><parent link="${parent}"/><child link="l${i}"/>
      <origin xyz="${L * i} 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  </xacro:macro>
  <link name="base"/>
  <xacro:hinge i="1" parent="base"/>
  <xacro:hinge i="2" parent="l1"/>
  <xacro:hinge i="3" parent="l2"/>
</robot>
"""


def write(tmp_path, text, name="m.urdf.xacro"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_macros_and_properties_are_expanded(tmp_path):
    root = expand(write(tmp_path, CHAIN))
    assert [el.get("name") for el in root.findall("link")] == ["base", "l1", "l2", "l3"]
    joints = root.findall("joint")
    assert [j.find("parent").get("link") for j in joints] == ["base", "l1", "l2"]
    assert [float(j.find("origin").get("xyz").split()[0]) for j in joints] == pytest.approx([0.25, 0.5, 0.75],
                                                                                            rel=1e-15)
    assert all(el.sourceline in (0, None) for el in root.iter())  # not the file's lines


def test_a_macro_that_doubles_itself_stops_at_the_element_bound(tmp_path, monkeypatch):
    monkeypatch.setattr(xacro_files, "MAX_EXPANSIONS", 200)
    text = HEAD + """  <xacro:macro name="twice" params="n">
    <xacro:if value="${n > 0}"><xacro:twice n="${n - 1}"/><xacro:twice n="${n - 1}"/></xacro:if>
  </xacro:macro>
  <link name="base"/><xacro:twice n="30"/>
</robot>
"""
    with pytest.raises(ModelError, match="the expansion evaluates more than 200 elements") as exc:
        expand(write(tmp_path, text))
    assert exc.value.element == "xacro" and exc.value.file.endswith("m.urdf.xacro")
    assert MAX_EXPANSIONS == 20_000  # the bound itself is not the test's


def test_a_property_that_doubles_itself_stops_at_the_text_bound(tmp_path, monkeypatch):
    monkeypatch.setattr(xacro_files, "MAX_TEXT", 1000)
    props = "".join(f'  <xacro:property name="p{k + 1}" value="${{p{k}}}${{p{k}}}"/>\n' for k in range(12))
    text = HEAD + '  <xacro:property name="p0" value="ab"/>\n' + props + '  <link name="${p12}"/>\n</robot>\n'
    with pytest.raises(ModelError, match="an evaluated text is longer than 1,000 characters"):
        expand(write(tmp_path, text))


@pytest.mark.parametrize("body, problem", [
    ('<xacro:include filename="missing.xacro"/>', "No such file or directory: .*missing.xacro"),
    ('<link name="${undefined_name}"/>', "undefined_name"),
    ('<xacro:nosuchmacro/>', "nosuchmacro"),
])
def test_xacros_errors_are_one_line_naming_the_file(tmp_path, body, problem):
    with pytest.raises(ModelError, match=problem) as exc:
        expand(write(tmp_path, HEAD + f"  <link name='base'/>{body}\n</robot>\n"))
    assert exc.value.element == "xacro" and "\n" not in str(exc.value)
