"""What pm2e_pin.formats.mjcf_schema reads, ignores with a note and refuses by name (file, element and
line, problem), on small documents: check_mjcf's sections and elements, check_numbers' and
orientation_problem's numbers (each refusal one MuJoCo makes too), and resolve_includes (in place,
nested, under the model's folder only, where() naming the included file)."""
from __future__ import annotations

import os

import mujoco
import pytest
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.mjcf_schema import (IGNORED, MAX_INCLUDES, REFUSED, check_mjcf, check_numbers,
                                          orientation_problem, resolve_includes, where)
from pm2e_pin.model.urdf import read_xml

PATH = "m.xml"
BODY = '<worldbody><body name="b"><joint name="j"/><geom size="0.1"/></body></worldbody>'


def doc(text: str) -> etree._Element:
    return etree.fromstring(f"<mujoco>\n{text}\n</mujoco>")


def refusal(text: str) -> str:
    with pytest.raises(ModelError) as err:
        check_mjcf(doc(text), PATH)
    return str(err.value)


def test_the_mechanisms_sections_are_read_without_a_note():
    text = '<compiler angle="radian"/><default><joint stiffness="1"/></default>' + BODY + \
           '<equality/><tendon><fixed name="t"><joint joint="j" coef="1"/></fixed></tendon>' \
           '<actuator><position joint="j" kp="3"/></actuator><keyframe><key qpos="0.1"/></keyframe>'
    mujoco.MjModel.from_xml_string(f"<mujoco>{text}</mujoco>")  # a model MuJoCo compiles
    assert check_mjcf(doc(text), PATH) == []


def test_the_sections_that_cannot_change_the_mechanism_are_ignored_with_one_note_naming_them():
    sections = "".join(f"<{tag}/>" for tag in IGNORED) + "<asset/>"
    (note,) = check_mjcf(doc(BODY + sections), PATH)
    assert note.startswith("MJCF sections not part of the analysis, ignored: ")
    named = note.split("ignored: ")[1]
    assert named == ", ".join(f"<{tag}> ({why})" for tag, why in IGNORED.items())  # each once, in order


@pytest.mark.parametrize("tag", sorted(REFUSED))
def test_what_changes_the_mechanism_and_cannot_be_represented_is_refused_by_name(tag):
    assert refusal(BODY + f"\n<{tag}/>") == f"m.xml: line 3: <{tag}>: not supported: {REFUSED[tag]}"


@pytest.mark.parametrize("tag", ["composite", "flexcomp", "replicate", "attach"])
def test_a_refused_element_inside_a_body_or_frame_is_refused_by_name(tag):
    message = refusal(f'<worldbody><body name="b"><frame>\n<{tag}/></frame></body></worldbody>')
    assert message == f"m.xml: line 3: <{tag}>: not supported: {REFUSED[tag]}"


@pytest.mark.parametrize("text, problem", [
    ("<nonsense/>", "line 2: <nonsense>: unknown MJCF element (MuJoCo refuses it too)"),
    ('<worldbody><body name="b">\n<nonsense/></body></worldbody>',
     "line 3: <nonsense>: unknown MJCF element in a body (MuJoCo refuses it too)"),
    ('<default>\n<body/></default>', "line 3: <body>: unknown MJCF element in a <default> (MuJoCo refuses it too)"),
    ('<tendon>\n<joint/></tendon>', "line 3: <joint>: unknown MJCF element in a <tendon> (MuJoCo refuses it too)"),
    ('<keyframe>\n<body/></keyframe>', "line 3: <body>: unknown MJCF element in a <keyframe> (MuJoCo refuses it too)"),
    ('<worldbody><body name="b" childclass="nope"/></worldbody>',
     "line 2: <body name=\"b\">: childclass='nope' is not a <default> class of the model"),
    ('<default><default class="a"/></default><worldbody><body name="b">\n<joint name="j" class="b"/></body>'
     '</worldbody>', "line 3: <joint name=\"j\">: class='b' is not a <default> class of the model")])
def test_an_element_mujoco_does_not_know_is_refused_naming_it_and_its_line(text, problem):
    assert refusal(text) == f"m.xml: {problem}"
    with pytest.raises(ValueError):
        mujoco.MjModel.from_xml_string(f"<mujoco>\n{text}\n</mujoco>")


@pytest.mark.parametrize("attrs, problem", [
    ('pos="0 0"', "attribute pos='0 0' needs 3 numbers"),
    ('pos="0 0 x"', "attribute pos='0 0 x' is not numeric"),
    ('quat="1 0 0 0" euler="0 0 1"', "two orientations (quat and euler): MuJoCo takes one"),
    ('quat="0 0 0 0"', "quat='0 0 0 0': a zero quaternion is no rotation"),
    ('axisangle="0 0 0 1"', "axisangle: its axis has no direction (zero length)"),
    ('zaxis="0 0 0"', "zaxis has no direction (zero length)"),
    ('xyaxes="1 0 0 2 0 0"', "xyaxes: the two axes do not span a plane"),
    ('xyaxes="0 0 0 0 1 0"', "xyaxes: the two axes do not span a plane")])
def test_a_bodys_numbers_and_orientation_are_checked_as_mujoco_checks_them(attrs, problem):
    text = f'<worldbody>\n<body name="b" {attrs}><geom size="0.1"/></body></worldbody>'
    message = refusal(text)
    assert message.startswith('m.xml: line 3: <body name="b">: ') and problem in message
    with pytest.raises(ValueError):
        mujoco.MjModel.from_xml_string(f"<mujoco>{text}</mujoco>")


def test_a_number_that_is_not_finite_is_refused_where_mujoco_only_warns():
    text = '<worldbody>\n<body name="b" pos="0 0 nan"><geom size="0.1"/></body></worldbody>'
    assert refusal(text) == "m.xml: line 3: <body name=\"b\">: attribute pos='0 0 nan' is not finite"


def test_a_joint_axis_of_zero_length_is_refused_and_a_good_element_passes():
    with pytest.raises(ModelError, match=r"<joint name=\"j\">: axis='0 0 0' has no direction"):
        check_numbers(etree.fromstring('<joint name="j" axis="0 0 0"/>'), PATH)
    check_numbers(etree.fromstring('<joint name="j" axis="0 0 2" range="-1 1" stiffness="3"/>'), PATH)
    assert orientation_problem({"quat": (0.0, 0.0, 0.0, 1e-30)}) is None  # any length but zero
    assert orientation_problem({"xyaxes": (1.0, 0, 0, 1.0, 1e-3, 0)}) is None


def write(path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_includes_are_replaced_by_the_included_children_nested_and_where_names_the_file(tmp_path):
    write(tmp_path / "parts" / "arm.xml", '<mujoco><worldbody><body name="arm"><geom size="0.1"/>\n'
          '<joint name="a"/></body></worldbody><include file="parts/acts.xml"/></mujoco>')
    write(tmp_path / "parts" / "acts.xml", '<mujoco><actuator><motor joint="a"/></actuator></mujoco>')
    write(tmp_path / "m.xml", '<mujoco><compiler angle="radian"/><include file="parts/arm.xml"/></mujoco>')
    root = resolve_includes(read_xml(str(tmp_path / "m.xml")).getroot(), str(tmp_path / "m.xml"))
    assert [el.tag for el in root] == ["compiler", "worldbody", "actuator"]
    assert not list(root.iter("include"))
    assert where(root.find("worldbody/body/joint")) == 'parts/arm.xml: line 2: <joint name="a">'
    assert where(root.find("actuator/motor")) == "parts/acts.xml: line 1: <motor>"
    assert where(root.find("compiler")) == "line 1: <compiler>"
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml"))  # MuJoCo's names relative to the main file too
    assert (mj.nbody, mj.njnt, mj.nu) == (2, 1, 1)


def include_refusal(tmp_path, name: str) -> str:
    write(tmp_path / "model" / "m.xml", f'<mujoco>\n<include file="{name}"/></mujoco>')
    path = str(tmp_path / "model" / "m.xml")
    with pytest.raises(ModelError) as err:
        resolve_includes(read_xml(path).getroot(), path)
    return str(err.value)


def test_an_include_outside_the_models_folder_is_refused(tmp_path):
    write(tmp_path / "other.xml", "<mujoco/>")
    for name in ("../other.xml", str(tmp_path / "other.xml")):
        message = include_refusal(tmp_path, name)
        assert f"line 2: <include>: includes '{name}', outside the model's folder" in message
    os.symlink(tmp_path / "other.xml", tmp_path / "model" / "link.xml")
    assert "includes 'link.xml', outside the model's folder" in include_refusal(tmp_path, "link.xml")


def test_a_missing_repeated_or_foreign_include_is_refused(tmp_path):
    assert "the included file 'nope.xml' does not exist" in include_refusal(tmp_path, "nope.xml")
    assert "'m.xml' is already included (MuJoCo includes a file once)" in include_refusal(tmp_path, "m.xml")
    write(tmp_path / "model" / "r.xml", "<robot/>")
    assert include_refusal(tmp_path, "r.xml").endswith("r.xml: line 1: <robot>: an included MJCF file's root must "
                                                       "be <mujoco>")
    write(tmp_path / "model" / "n.xml", "<mujoco/>")
    write(tmp_path / "model" / "e.xml", "<mujoco><include/></mujoco>")
    assert "an <include> needs file=" in include_refusal(tmp_path, "e.xml")


def test_more_than_max_includes_is_refused(tmp_path):
    for k in range(MAX_INCLUDES + 1):
        write(tmp_path / "model" / f"p{k}.xml", f'<mujoco><include file="p{k + 1}.xml"/></mujoco>')
    write(tmp_path / "model" / f"p{MAX_INCLUDES + 1}.xml", "<mujoco/>")
    assert f"more than {MAX_INCLUDES} included files" in include_refusal(tmp_path, "p0.xml")
    # one fewer in the chain is read
    write(tmp_path / "model" / f"p{MAX_INCLUDES - 1}.xml", "<mujoco/>")
    path = str(tmp_path / "model" / "m.xml")
    assert len(resolve_includes(read_xml(path).getroot(), path)) == 0
