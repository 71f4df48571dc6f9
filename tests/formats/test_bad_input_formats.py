"""Bad input to the importers, per format: MJCF (its numbers, elements and includes, with MuJoCo's own
verdict as the reference), xacro (a zero axis, expansion bombs, urdfdom's messages), Gepetto's YAML
(binary, not UTF-8, nested, endless) and file names no terminal should see raw. Every case runs the
``pm2e`` command in-process with the file descriptors captured and asserts exit status 2 and the one
line ``pm2e: error: FILE: ELEMENT: PROBLEM``; the MJCF cases also that nothing else was printed (no
LAPACK ``On entry to DLASCL`` on either descriptor)."""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass

import pytest
from conftest import MODELS, ROOT
from support import COMMAND, Case, assert_one_line, pm2e
from test_formats import XACRO

MJCF = (MODELS / "three_rps.mjcf.xml").read_text()
LEG1 = '<body name="leg1_cylinder" pos="0.15 0 0"'
LEG1_QUAT = 'quat="-0.4273084583997927 0.4273084583997927 0.5633892804979455 0.5633892804979456"'
LEG1_P = 'stiffness="5000.0"'
SITE = '<site name="effector"/>'
MOTOR = '<motor name="leg1_motor" joint="leg1_p"/>'
COMPILER = '<compiler angle="radian"/>'
LEG1_R = '<joint name="leg1_r" type="hinge" axis="0 0 1"/>'
LEG1_ROD = '<body name="leg1_rod" pos="0.2596150997149434 0 0">'
CONNECT1 = '<connect name="leg1" body1="leg1_rod" body2="platform" anchor="0 0 0"/>'
EQUALITY_END = "  </equality>"
ACTUATOR = "  <actuator>"
END = "</mujoco>"


@dataclass(frozen=True)
class Edit:
    """One bad MJCF: ``old`` replaced by ``new`` in the bundled 3-RPS (``files``: other files beside
    it), the line pm2e prints, and whether MuJoCo refuses it too (False: pm2e is stricter, and why)."""

    id: str
    old: str
    new: str
    line: str
    mujoco: bool | str = True
    files: tuple = ()


def mjcf_file(folder, edit: Edit, text: str = MJCF):
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in edit.files:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(content)
    assert edit.old in text, edit.old
    path = folder / "m.xml"
    path.write_text(text.replace(edit.old, edit.new, 1))
    return path


INC = "<mujoco>{}</mujoco>"
MJCF_EDITS = [
    # ------------------------------------------------------------------ numbers
    Edit("NaN position", LEG1, '<body name="leg1_cylinder" pos="nan 0 0"',
         r'm\.xml: line 11: <body name="leg1_cylinder">: attribute pos=\'nan 0 0\' is not finite$',
         "MuJoCo warns and goes on with a NaN position"),
    Edit("inf position", LEG1, '<body name="leg1_cylinder" pos="0 inf 0"', r"attribute pos='0 inf 0' is not finite$",
         "MuJoCo reads inf"),
    Edit("a number too large for a double", LEG1, f'<body name="leg1_cylinder" pos="{"9" * 400} 0 0"',
         r"line 11: <body name=\"leg1_cylinder\">: attribute pos='9{60}\.\.\.' is not finite$"),
    Edit("1e400", LEG1, '<body name="leg1_cylinder" pos="1e400 0 0"', r"attribute pos='1e400 0 0' is not finite$"),
    Edit("pos not numeric", LEG1, '<body name="leg1_cylinder" pos="abc"', r"attribute pos='abc' is not numeric$"),
    Edit("1_000 is not a number of a file", LEG1, '<body name="leg1_cylinder" pos="1_000 0 0"',
         r"attribute pos='1_000 0 0' is not numeric$"),
    Edit("a short vector", LEG1, '<body name="leg1_cylinder" pos="0.15 0"',
         r"attribute pos='0\.15 0' needs 3 numbers$"),
    Edit("a long vector", LEG1, '<body name="leg1_cylinder" pos="0.15 0 0 1"',
         r"attribute pos='0\.15 0 0 1' needs 3 numbers$"),
    Edit("a huge attribute", LEG1, '<body name="leg1_cylinder" pos="' + " ".join(["0.15"] * 200000) + '"',
         r"line 11: <body name=\"leg1_cylinder\">: attribute pos='0\.15 0\.15 [0-9. ]*\.\.\.' needs 3 numbers$"),
    Edit("a zero quaternion", LEG1_QUAT, 'quat="0 0 0 0"',
         r"line 11: <body name=\"leg1_cylinder\">: quat='0 0 0 0': a zero quaternion is no rotation$"),
    Edit("a NaN quaternion", LEG1_QUAT, 'quat="nan 0 0 1"', r"attribute quat='nan 0 0 1' is not finite$",
         "MuJoCo warns and goes on"),
    Edit("two orientations", LEG1_QUAT, LEG1_QUAT + ' euler="0 0 1"',
         r"line 11: <body name=\"leg1_cylinder\">: two orientations \(quat and euler\): MuJoCo takes one$"),
    Edit("axisangle without an axis", LEG1_QUAT, 'axisangle="0 0 0 1"', r"axisangle: its axis has no direction"),
    Edit("zaxis of zero length", LEG1_QUAT, 'zaxis="0 0 0"', r"zaxis has no direction \(zero length\)$"),
    Edit("parallel xyaxes", LEG1_QUAT, 'xyaxes="1 0 0 2 0 0"', r"xyaxes: the two axes do not span a plane"),
    Edit("a joint axis of zero length", '<joint name="leg1_r" type="hinge" axis="0 0 1"/>',
         '<joint name="leg1_r" type="hinge" axis="0 0 0"/>',
         r'line 12: <joint name="leg1_r">: axis=\'0 0 0\' has no direction \(zero length\)$'),
    Edit("stiffness not numeric", LEG1_P, 'stiffness="stiff"',
         r'line 16: <joint name="leg1_p">: attribute stiffness=\'stiff\' is not numeric$'),
    Edit("a nonlinear spring", LEG1_P, 'stiffness="5000 10"', r"a nonlinear spring \(stiffness with polynomial terms\)",
         "MuJoCo 3.3+ takes polynomial springs; pm2e-pin's joint springs are linear"),
    Edit("a negative spring", LEG1_P, 'stiffness="-5000"', r"stiffness=-5000 is negative$",
         "MuJoCo takes a negative stiffness"),
    Edit("springdamper", LEG1_P, 'springdamper="0.1 1"', r"springdamper sets the stiffness from the bodies' masses",
         "MuJoCo computes the stiffness from the masses"),
    Edit("a NaN anchor", '<connect name="leg1" body1="leg1_rod" body2="platform" anchor="0 0 0"/>',
         '<connect name="leg1" body1="leg1_rod" body2="platform" anchor="0 nan 0"/>',
         r'line 49: <connect name="leg1">: attribute anchor=\'0 nan 0\' is not finite$', "MuJoCo warns and goes on"),
    Edit("a NaN stiffness in a default", COMPILER, COMPILER + '<default><joint stiffness="nan"/></default>',
         r"line 8: <joint>: attribute stiffness='nan' is not finite$", "MuJoCo warns and goes on"),
    Edit("an unknown default class", LEG1, LEG1 + ' childclass="springy"',
         r"line 11: <body name=\"leg1_cylinder\">: childclass='springy' is not a <default> class of the model$"),
    # ------------------------------------------------------------------ elements
    Edit("an actuator on an unknown joint", MOTOR, '<motor name="leg1_motor" joint="leg9_p"/>',
         r'line 54: <motor name="leg1_motor">: acts on joint \'leg9_p\', which the model does not have$'),
    Edit("an actuator on a site", MOTOR, '<motor name="leg1_motor" site="effector"/>',
         r"<motor name=\"leg1_motor\">: an actuator on a site: pm2e-pin reads actuators that act on a joint or a "
         r"fixed tendon$",
         "MuJoCo drives a site; pm2e-pin's actuators are joints"),
    Edit("an unknown actuator", MOTOR, '<servo name="s" joint="leg1_p"/>',
         r"line 54: <servo name=\"s\">: <servo> is not an MJCF actuator that pm2e-pin reads"),
    Edit("composite", SITE, SITE + '<composite type="grid" count="3 3 1" spacing="0.01"><geom size="0.001"/>'
         '</composite>', r"line 42: <composite>: not supported: it makes bodies, joints and tendons of its own$"),
    Edit("flexcomp", SITE, SITE + '<flexcomp name="fc" type="grid" count="3 3 1" spacing="0.01 0.01 0.01" dim="2">'
         '<edge equality="true"/></flexcomp>', r"line 42: <flexcomp name=\"fc\">: not supported: it makes a deformable "
         r"body$", "MuJoCo builds the flex; pm2e-pin has no deformable bodies"),
    Edit("replicate", SITE, SITE + '<replicate count="2" offset="0 0 0.01"><site name="r"/></replicate>',
         r"line 42: <replicate>: not supported: pm2e-pin does not expand a <replicate>$", "MuJoCo copies the sites"),
    Edit("an unknown element in a body", SITE, SITE + "<spring/>",
         r"line 42: <spring>: unknown MJCF element in a body \(MuJoCo refuses it too\)$"),
    Edit("an unknown section", COMPILER, COMPILER + "<springs/>",
         r"line 8: <springs>: unknown MJCF element \(MuJoCo refuses it too\)$"),
    Edit("an unknown element in a tendon", "  <actuator>", '  <tendon><fixed name="t"><joint joint="leg1_r" coef="1"/>'
         '<site site="effector"/></fixed></tendon>\n  <actuator>',
         r"line 53: <site>: unknown MJCF element in a <fixed> \(MuJoCo refuses it too\)$"),
    Edit("a plugin", COMPILER, COMPILER + '<extension><plugin plugin="mujoco.elasticity.cable"/></extension>',
         r"line 8: <extension>: not supported: a plugin may add forces and elements$"),
    # ------------------------------------------------------------------ MuJoCo's semantics
    Edit("a free joint below the top level", LEG1_ROD, LEG1_ROD + '<freejoint name="f"/>',
         r'line 14: <freejoint name="f">: a free joint in a body that is not a child of <worldbody> \(MuJoCo refuses '
         r"it: free joints are for top-level bodies\)$"),
    Edit("seven freedoms in one body", LEG1_R, LEG1_R + '<joint name="b" type="ball"/><joint name="h1"/>'
         '<joint name="h2"/><joint name="h3"/>',
         r'line 11: <body name="leg1_cylinder">: more than 6 freedoms in one body \(MuJoCo refuses it too\)$'),
    Edit("a joint of the world body", "<worldbody>", '<worldbody><joint name="w"/>',
         r"line 9: <joint name=\"w\">: a joint of the world body \(MuJoCo refuses it: joints belong to bodies\)$"),
    Edit("a joint without a name", LEG1_R, '<joint type="hinge" axis="0 0 1"/>',
         r"line 12: <joint>: give every joint a name \(the pm2e roles refer to it\)$", "MuJoCo takes unnamed joints"),
    Edit("two bodies of one name", LEG1_ROD, '<body name="leg1_cylinder">',
         r"line 14: <body name=\"leg1_cylinder\">: a second body named 'leg1_cylinder' \(MuJoCo refuses it too\)$"),
    Edit("a site named as a body", SITE, SITE + '<site name="base"/>',
         r"line 42: <site name=\"base\">: a site named as a body \('base'\): pm2e-pin names the URDF links after "
         r"both, so they must differ$", "MuJoCo names sites and bodies apart"),
    Edit("a site named as the importer's frame of an equality", SITE, SITE + '<site name="leg1__a"/>',
         r"line 49: <connect name=\"leg1\">: the URDF link 'leg1__a' the importer makes for it exists already",
         "MuJoCo names no frames"),
    Edit("an unknown joint type", LEG1_R, '<joint name="leg1_r" type="spiral" axis="0 0 1"/>',
         r"line 12: <joint name=\"leg1_r\">: type='spiral' is not a MuJoCo joint type \(hinge, slide, ball, free\)$"),
    Edit("limited not a keyword", LEG1_R, '<joint name="leg1_r" axis="0 0 1" limited="maybe" range="0 1"/>',
         r"<joint name=\"leg1_r\">: limited='maybe' is not true, false or auto$"),
    Edit("a range upside down", LEG1_R, '<joint name="leg1_r" axis="0 0 1" limited="true" range="1 0"/>',
         r"<joint name=\"leg1_r\">: range='1 0': the lower limit must be below the upper \(MuJoCo refuses it too\)$"),
    Edit("a range without limited, autolimits off", COMPILER,
         COMPILER + '<compiler autolimits="false"/><default><joint range="0 1"/></default>',
         r"line 12: <joint name=\"leg1_r\">: a range without limited= while autolimits is false"),
    Edit("an angle unit", COMPILER, '<compiler angle="grad"/>',
         r"line 8: <compiler>: angle='grad' is not degree or radian$"),
    Edit("an euler sequence", COMPILER, '<compiler angle="radian" eulerseq="xyw"/>',
         r"line 8: <compiler>: eulerseq='xyw' is not three of x y z X Y Z$",
         "MuJoCo reads eulerseq only where an euler angle uses it"),
    Edit("free bodies aligned with their inertia", COMPILER, '<compiler angle="radian" alignfree="true"/>',
         r"line 8: <compiler>: alignfree='true' moves the frames of free bodies to their inertia: not supported",
         "MuJoCo moves the free bodies' frames"),
    Edit("a connect to an unknown body", CONNECT1, CONNECT1.replace('body2="platform"', 'body2="plate"'),
         r"line 49: <connect name=\"leg1\">: body 'plate' is not a body of the model$"),
    Edit("a connect without its anchor", CONNECT1, CONNECT1.replace(' anchor="0 0 0"', ''),
         r"line 49: <connect name=\"leg1\">: a connect needs body1= and anchor= \(body2= is the world by default\), or "
         r"site1= and site2=$"),
    Edit("a connect of bodies and sites", CONNECT1, CONNECT1.replace('body2="platform"', 'site2="effector"'),
         r"<connect name=\"leg1\">: give body1= \(body2=, anchor=\) or site1= and site2=, not both"),
    Edit("a weld of an unknown site", CONNECT1, '<weld name="w" site1="effector" site2="nowhere"/>',
         r"line 49: <weld name=\"w\">: site 'nowhere' is not a named site of the model$"),
    Edit("active not a keyword", CONNECT1, CONNECT1.replace("<connect ", '<connect active="no" '),
         r"line 49: <connect name=\"leg1\">: active='no' is not true or false$"),
    Edit("a joint equality on the free joint", EQUALITY_END,
         '    <joint joint1="platform_free" joint2="leg1_r"/>\n' + EQUALITY_END,
         r"line 52: <joint>: joint1='platform_free' is a free joint: a joint equality couples hinge and slide joints"),
    Edit("a joint equality on an unknown joint", EQUALITY_END,
         '    <joint joint1="leg1_r" joint2="nope"/>\n' + EQUALITY_END,
         r"line 52: <joint>: joint2='nope' is not a joint of the model$"),
    Edit("a polycoef too long", EQUALITY_END, '    <joint joint1="leg1_r" joint2="leg2_r" polycoef="0 1 0 0 0 0"/>\n'
         + EQUALITY_END, r"line 52: <joint>: attribute polycoef='0 1 0 0 0 0' needs 1 to 5 numbers$"),
    Edit("a tendon equality", EQUALITY_END, '    <tendon tendon1="t"/>\n' + EQUALITY_END,
         r"line 52: <tendon>: an MJCF tendon equality cannot be represented: pm2e-pin reads connect, weld and joint "
         r"equalities$"),
    Edit("a fixed tendon on an unknown joint", ACTUATOR, '  <tendon><fixed name="t"><joint joint="nope" coef="1"/>'
         '</fixed></tendon>\n' + ACTUATOR,
         r"line 53: <joint>: joint='nope' is not a hinge or slide joint of the model"),
    Edit("a fixed tendon's joint without coef", ACTUATOR, '  <tendon><fixed name="t"><joint joint="leg1_r"/>'
         '</fixed></tendon>\n' + ACTUATOR, r"line 53: <joint>: missing attribute 'coef' \(MuJoCo requires it\)$"),
    Edit("a tendon spring with a dead band", ACTUATOR, '  <tendon><fixed name="t" stiffness="1" springlength="0 1">'
         '<joint joint="leg1_r" coef="1"/></fixed></tendon>\n' + ACTUATOR,
         r"line 53: <fixed name=\"t\">: springlength with two values \(a dead band\): cannot be represented$",
         "MuJoCo's tendon springs have dead bands"),
    Edit("a spatial tendon with stiffness", ACTUATOR, '  <tendon><spatial name="s" stiffness="10">'
         '<site site="effector"/><site site="platform_a1"/></spatial></tendon>\n' + ACTUATOR,
         r"line 53: <spatial name=\"s\">: a spatial tendon with stiffness: not supported", "MuJoCo pulls the sites"),
    Edit("an actuator on a spatial tendon", ACTUATOR, '  <tendon><spatial name="s"><site site="effector"/>'
         '<site site="platform_a1"/></spatial></tendon>\n' + ACTUATOR.replace("  <actuator>", '  <actuator><motor '
                                                                               'name="m" tendon="s"/>'),
         r"line 54: <motor name=\"m\">: acts on tendon 's', a spatial tendon: not supported$",
         "MuJoCo pulls the sites"),
    Edit("an actuator on an unknown tendon", MOTOR, '<motor name="leg1_motor" tendon="t"/>',
         r"line 54: <motor name=\"leg1_motor\">: acts on tendon 't', which the model does not have$"),
    Edit("a muscle", MOTOR, '<muscle name="m" joint="leg1_p" lengthrange="0 1"/>',
         r"line 54: <muscle name=\"m\">: a muscle actuator: not supported", "MuJoCo's muscles act on joints"),
    Edit("a gain that varies with the length", MOTOR, '<general name="g" joint="leg1_p" gaintype="affine" '
         'gainprm="1 2 0"/>', r"line 54: <general name=\"g\">: a gain that varies with the length",
         "MuJoCo takes any gain"),
    Edit("a servo of negative stiffness", MOTOR, '<general name="g" joint="leg1_p" biastype="affine" biasprm="0 5 0"/>',
         r"line 54: <general name=\"g\">: biasprm\[1\]=5 > 0: a negative stiffness$", "MuJoCo pushes the joint"),
    Edit("a keyframe too long", END, '<keyframe><key name="k" qpos="' + " ".join(["0"] * 14) + '"/></keyframe>'
         '</mujoco>',
         r"line 58: <key name=\"k\">: qpos has 14 numbers, the model 13 \(MuJoCo refuses it too\)$"),
    Edit("a keyframe not numeric", END, '<keyframe><key name="k" qpos="0 x"/></keyframe></mujoco>',
         r"line 58: <key name=\"k\">: attribute qpos='0 x' is not numeric$"),
    Edit("a zero quaternion in a keyframe", END, '<keyframe><key name="k" qpos="0 0 0 0 0 0 0 0 0.25 0 0 0 0"/>'
         '</keyframe></mujoco>', r"line 58: <key name=\"k\">: qpos: joint 'platform_free' has a zero quaternion$",
         "MuJoCo takes it"),
    # ------------------------------------------------------------------ includes
    Edit("a missing include", COMPILER, COMPILER + '<include file="nope.xml"/>',
         r"m\.xml: line 8: <include>: the included file 'nope\.xml' does not exist \(or is not a file\)$"),
    Edit("an include of a system file", COMPILER, COMPILER + '<include file="/etc/passwd"/>',
         r"line 8: <include>: includes '/etc/passwd', outside the model's folder .*: includes are resolved under "
         r"the model's folder only$"),
    Edit("an include out of the folder", COMPILER, COMPILER + '<include file="../other/acts.xml"/>',
         r"<include>: includes '\.\./other/acts\.xml', outside the model's folder", "MuJoCo reads any file",
         (("../other/acts.xml", INC.format("")),)),
    Edit("an include twice", COMPILER, COMPILER + '<include file="a.xml"/><include file="a.xml"/>',
         r"line 8: <include>: 'a\.xml' is already included \(MuJoCo includes a file once\)$", True,
         (("a.xml", INC.format("<size/>")),)),
    Edit("an include of itself", COMPILER, COMPILER + '<include file="m.xml"/>',
         r"line 8: <include>: 'm\.xml' is already included"),
    Edit("an included file that is not MJCF", COMPILER, COMPILER + '<include file="a.xml"/>',
         r"a\.xml: line 1: <robot>: an included MJCF file's root must be <mujoco>$", "MuJoCo takes any root",
         (("a.xml", "<robot/>"),)),
    Edit("a bad number in an included file", "  <actuator>", '  <include file="sub/acts.xml"/>\n  <actuator>',
         r"m\.xml: sub/acts\.xml: line 1: <position name=\"p\">: attribute kp='nan' is not finite$",
         "MuJoCo warns and goes on", (("sub/acts.xml", INC.format('<actuator><position name="p" joint="leg2_p" '
                                                                  'kp="nan"/></actuator>')),)),
    Edit("an included actuator on an unknown joint", "  <actuator>", '  <include file="a.xml"/>\n  <actuator>',
         r"m\.xml: a\.xml: line 1: <motor name=\"x\">: acts on joint 'nosuch', which the model does not have$", True,
         (("a.xml", INC.format('<actuator><motor name="x" joint="nosuch"/></actuator>')),)),
]


def _assert_mjcf(edit: Edit, tmp_path, capfd) -> None:
    code, out, err = pm2e(capfd, "stiffness", mjcf_file(tmp_path / "model", edit))
    assert (code, out) == (2, []), (code, out, err)
    assert len(err) == 1 and err[0].startswith("pm2e: error: "), err
    assert re.search(edit.line, err[0]), err[0]
    assert not any("On entry to" in line for line in out + err)  # LAPACK's complaint of a NaN


@pytest.mark.parametrize("edit", MJCF_EDITS, ids=lambda e: e.id)
def test_bad_mjcf_is_one_line(edit, tmp_path, capfd):
    _assert_mjcf(edit, tmp_path, capfd)


@pytest.mark.parametrize("edit", [e for e in MJCF_EDITS if e.mujoco is True], ids=lambda e: e.id)
def test_mujoco_refuses_the_same_mjcf(edit, tmp_path):
    """MuJoCo's own verdict on each case pm2e refuses as MuJoCo does (the includes in the same folder)."""
    import mujoco  # in the test extras: a missing one fails, not skips
    path = mjcf_file(tmp_path / "model", edit)
    mujoco.MjModel.from_xml_string(MJCF)  # the model itself is valid MuJoCo
    with pytest.raises(ValueError):
        mujoco.MjModel.from_xml_path(str(path))


def test_the_sections_that_cannot_change_the_mechanism_are_ignored_with_a_note(tmp_path, capfd):
    edit = Edit("harmless", COMPILER, COMPILER + '<visual><global offwidth="800"/></visual><sensor>'
                '<jointpos joint="leg1_p"/></sensor><option gravity="0 0 -9.81"/>', "")
    code, out, err = pm2e(capfd, "info", mjcf_file(tmp_path, edit))
    assert code == 0 and err == []
    assert any("MJCF sections not part of the analysis, ignored: <visual> (rendering), <sensor> (sensors), <option> "
               "(simulation settings" in line for line in out)


def test_an_included_part_is_read_as_if_written_in_place(tmp_path, capfd):
    """The actuators moved to an included file (in a subfolder): the same roles, the same K."""
    i, j = MJCF.index("  <actuator>"), MJCF.index("</mujoco>")
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "actuators.xml").write_text(f"<mujoco>\n{MJCF[i:j]}</mujoco>\n")
    (tmp_path / "m.xml").write_text(MJCF[:i] + '  <include file="parts/actuators.xml"/>\n</mujoco>\n')
    outs = []
    for model in (tmp_path / "m.xml", MODELS / "three_rps.mjcf.xml"):
        code, out, err = pm2e(capfd, "stiffness", model, "--json")
        assert code == 0 and err == [], err
        outs.append([line for line in out if '"model"' not in line])
    assert outs[0] == outs[1]


# ---------------------------------------------------------------------- the README's Gepetto example


def test_the_readme_gepetto_example_gives_k_on_the_freedoms(capfd):
    """The README's command, as written: the 3-RPS has no structural compliance, so its legs hold the
    constrained directions rigidly; K is given on the platform's freedoms (rx ry z), with a note."""
    text = (ROOT / "README.md").read_text()
    (line,) = [c for c in re.findall(r"^pm2e stiffness models/three_rps_gepetto/robot\.urdf .*$", text, re.M)]
    args = shlex.split(line.split("#")[0])[1:]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        code, out, err = pm2e(capfd, *args)
    finally:
        os.chdir(cwd)
    assert code == 0 and err == [], err
    assert "K = -dW/dx, twists [rx ry z]:" in out
    assert any(line.startswith("note: no structural compliance in the model, so its chains hold their constrained "
                               "directions rigidly") for line in out)


def test_k_on_the_freedoms_is_the_limit_of_stiffer_and_stiffer_links(capfd):
    """The 3-RPS in MJCF (rigid links) against the same mechanism with beams in its rods, the beams
    made 1e6 times stiffer: K on rx ry z is the block of the latter's K, to 1e-6."""
    import json

    import numpy as np
    code, out, _ = pm2e(capfd, "stiffness", MODELS / "three_rps.mjcf.xml", "--json")
    rigid = json.loads("\n".join(out))
    code2, out2, _ = pm2e(capfd, "stiffness", MODELS / "three_rps.urdf", "--pose", "home", "--json",
                          "--set", "*.E=2e17,*.G=8e16")
    stiff = json.loads("\n".join(out2))
    assert (code, code2) == (0, 0) and rigid["axes"] == ["rx", "ry", "z"] and rigid["structural"] is False
    idx = [stiff["axes"].index(a) for a in rigid["axes"]]
    K, block = np.array(rigid["K"]), np.array(stiff["K"])[np.ix_(idx, idx)]
    assert np.abs(K - block).max() <= 1e-6 * np.abs(block).max()


def test_k_on_the_freedoms_needs_freedoms_along_axes(tmp_path, capfd):
    """Away from the symmetric pose the 3-RPS's freedoms couple rotations and translations: no K on
    axes, an error that says what to do (and --no-structural still gives Eq. 3.18's K)."""
    pose = ["--joints", "leg1_p=0.02,leg2_p=0,leg3_p=0"]
    code, out, err = pm2e(capfd, "stiffness", MODELS / "three_rps.mjcf.xml", *pose)
    assert code == 2 and len(err) == 1, err
    assert re.search(r"no structural compliance in the model, so K is infinite along its constrained directions "
                     r"\(Sect\. 2\.4\.2\), and its 3 freedom\(s\) at this pose are not along axes", err[0])
    code, out, err = pm2e(capfd, "stiffness", MODELS / "three_rps.mjcf.xml", *pose, "--no-structural")
    assert code == 0


# ---------------------------------------------------------------------- xacro and Gepetto



def xacro_file(tmp_path, old="INCLUDE", new=""):
    """The xacro arm of test_formats.py, ``old`` replaced by ``new`` (by default: more elements)."""
    assert old in XACRO
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO.replace(old, new, 1).replace("INCLUDE", ""))
    return path


def doubling_macros(levels: int = 27) -> str:
    """2^levels links: each macro calls the one below twice."""
    macros = "".join(f'<xacro:macro name="m{k}"><xacro:m{k - 1}/><xacro:m{k - 1}/></xacro:macro>'
                     for k in range(1, levels + 1))
    return f'<xacro:macro name="m0"><link name="x"/></xacro:macro>{macros}<xacro:m{levels}/>'


def doubling_property(expression: str) -> str:
    """A property of 8 * 2^39 characters: each doubles the one before."""
    props = "".join(f'<xacro:property name="p{k}" value="{expression.format(p=f"p{k - 1}")}"/>' for k in range(1, 40))
    return f'<xacro:property name="p0" value="aaaaaaaa"/>{props}<link name="${{p39}}"/>'


GEPETTO = MODELS / "three_rps_gepetto"
STIFF = ["--joint-stiffness", "leg1_p=5000,leg2_p=5000,leg3_p=5000"]


def gepetto(tmp_path, yaml: bytes | None = None, urdf_old: str | None = None, urdf_new: str = ""):
    folder = tmp_path / "robot"
    shutil.copytree(GEPETTO, folder)
    if yaml is not None:
        (folder / "robot.yaml").write_bytes(yaml)
    if urdf_old is not None:
        text = (folder / "robot.urdf").read_text()
        assert urdf_old in text
        (folder / "robot.urdf").write_text(text.replace(urdf_old, urdf_new, 1))
    return ["stiffness", folder / "robot.urdf", *STIFF]


def alias_bomb() -> bytes:
    """Ten lines of YAML that are 9^10 strings if expanded (YAML's 'billion laughs')."""
    anchors = ["&a0 [x, x, x, x, x, x, x, x, x]"] + [f"&a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    return (f"joint_name: [{', '.join(anchors)}]\nclosed_loop: [[closedloop2_A, closedloop2_B]]\n"
            "type: [*a9]\nname_mot: []\n").encode()


LEG1_ORIGIN = '<origin xyz="0.15 0 0"'
BASE = '<link name="base"/>'
BAD_COLOUR = ('<link name="base"><visual><geometry><box size="1 1 1"/></geometry><material name="m">'
              '<color rgba="1 1 1 x"/></material></visual></link>')
CASES = [
    # ------------------------------------------------------------------ xacro
    Case("xacro", "a zero joint axis", lambda t: ["info", xacro_file(t, 'xyz="0 0 1"', 'xyz="0 0 0"')], 2,
         r'arm\.urdf\.xacro: <joint name="j1">: <axis xyz="0 0 0"> has zero length: a continuous joint needs a '
         r"direction$"),
    Case("xacro", "inf from a property (urdfdom would speak)", lambda t: ["info", xacro_file(
        t, '<xacro:property name="L" value="0.3"/>', '<xacro:property name="L" value="inf"/>')], 2,
         r"arm\.urdf\.xacro: <origin> in <joint name=\"j2\">: attribute xyz='inf 0 0' is not finite$"),
    Case("xacro", "a macro doubling 27 times (2^27 links)", lambda t: ["info", xacro_file(t, new=doubling_macros())],
         2, r"arm\.urdf\.xacro: xacro: the expansion evaluates more than 20,000 elements .*: pm2e stops there$"),
    Case("xacro", "a property doubling by text", lambda t: ["info", xacro_file(
        t, new=doubling_property("${{{p}}}${{{p}}}"))], 2,
         r"arm\.urdf\.xacro: xacro: an evaluated text is longer than 1,048,576 characters .*: pm2e stops there$"),
    Case("xacro", "a property doubling by expression", lambda t: ["info", xacro_file(
        t, new=doubling_property("${{{p}+{p}}}"))], 2, r"an evaluated text is longer than 1,048,576 characters"),
    Case("xacro", "a macro that calls itself", lambda t: ["info", xacro_file(
        t, new='<xacro:macro name="again"><xacro:again/></xacro:macro><xacro:again/>')], 2,
         r"arm\.urdf\.xacro: xacro: the expansion nests too deeply \(a macro that calls itself\?\)$"),
    # ------------------------------------------------------------------ Gepetto
    Case("Gepetto", "random bytes", lambda t: gepetto(t, bytes(range(256)) * 4), 2,
         r"robot\.yaml: line 2: not UTF-8 text \(byte 0x80\): not a YAML closures file$"),
    Case("Gepetto", "not UTF-8", lambda t: gepetto(t, b"closed_loop: []\nname_mot: [leg1_p\xe9]\n"), 2,
         r"robot\.yaml: line 2: not UTF-8 text \(byte 0xe9\)"),
    Case("Gepetto", "a NUL byte", lambda t: gepetto(t, b"closed_loop: []\x00\n"), 2,
         r"robot\.yaml: line 1: not valid YAML \("),
    Case("Gepetto", "/dev/urandom as --closures", lambda t: [*gepetto(t), "--closures", "/dev/urandom"], 2,
         r"^pm2e: error: /dev/urandom: larger than 1 MiB: not a closures file$"),
    Case("Gepetto", "/dev/zero as --closures", lambda t: [*gepetto(t), "--closures", "/dev/zero"], 2,
         r"/dev/zero: larger than 1 MiB: not a closures file$"),
    Case("Gepetto", "nested flow lists", lambda t: gepetto(t, b"closed_loop: " + b"[" * 50000 + b"]" * 50000), 2,
         r"robot\.yaml: the YAML is nested too deeply for a closures file$"),
    Case("Gepetto", "nested mappings", lambda t: gepetto(t, "".join(" " * i + "a:\n" for i in range(1200)).encode()),
         2, r"robot\.yaml: the YAML is nested too deeply for a closures file$"),
    Case("Gepetto", "a billion laughs", lambda t: gepetto(t, alias_bomb()), 2,
         r"robot\.yaml: type\[0\]: a list is not '6d' or '3d'$"),
    Case("Gepetto", "a Python object", lambda t: gepetto(t, b'!!python/object/apply:os.system ["echo hi"]\n'), 2,
         r"robot\.yaml: line 1: not valid YAML \(could not determine a constructor"),
    Case("Gepetto", "inf in the URDF (urdfdom would speak)", lambda t: gepetto(t, None, LEG1_ORIGIN,
                                                                              '<origin xyz="inf 0 0"'), 2,
         r"robot\.urdf: line \d+: <origin> in <joint name=\"leg1_r\">: attribute xyz='inf 0 0' is not finite$"),
    Case("Gepetto", "a colour urdfdom would refuse", lambda t: gepetto(t, None, BASE, BAD_COLOUR), 2,
         r"robot\.urdf: line \d+: <color> in <link name=\"base\">: attribute rgba='1 1 1 x' is not numeric$"),
    # ------------------------------------------------------------------ file names
    Case("names", "a byte that is not UTF-8, missing", lambda t: ["info", os.fsdecode(bytes(t) + b"/m\xff.urdf")], 2,
         r"/m\\xff\.urdf: file not found$"),
    Case("names", "a byte that is not UTF-8, a bad model", lambda t: ["info", _named(t, b"m\xff.urdf", "<robot/>")],
         2,
         r"/m\\xff\.urdf: line 1: <robot>: the URDF has no <link>$"),
    Case("names", "an ESC, missing", lambda t: ["info", t / "m\x1b[31mred.urdf"], 2,
         r"/m\\x1b\[31mred\.urdf: file not found$"),
    Case("names", "an ESC, a bad model", lambda t: ["info", _named(t, "m\x1b]0;title\x07.urdf", "<robot/>")], 2,
         r"/m\\x1b\]0;title\\x07\.urdf: line 1: <robot>: the URDF has no <link>$"),
    Case("names", "a byte that is not UTF-8, an MJCF model", lambda t: ["stiffness", _named(
        t, b"m\xff.xml", MJCF.replace(MOTOR, '<motor name="leg1_motor" joint="leg9_p"/>'))], 2,
         r"/m\\xff\.xml: line 54: <motor name=\"leg1_motor\">: acts on joint 'leg9_p'"),
    Case("MJCF", "an include through a link out of the folder", lambda t: ["info", _linked(t)], 2,
         r"line 8: <include>: includes 'parts\.xml', outside the model's folder"),
    Case("names", "a newline, a directory", lambda t: ["info", _folder(t, "a\nb")], 2,
         r"/a\\nb: is a directory, not a model file$"),
    Case("names", "an ESC in --closures", lambda t: [*gepetto(t), "--closures", t / "x\x1b[2J.yaml"], 2,
         r"/x\\x1b\[2J\.yaml: file not found$"),
]


def _named(folder, name: bytes | str, text: str):
    path = os.path.join(os.fsencode(folder), os.fsencode(name))
    with open(path, "w") as f:
        f.write(text)
    return os.fsdecode(path)


def _linked(folder):
    """A model whose include is a symbolic link to a file outside its folder."""
    (folder / "outside").mkdir()
    (folder / "outside" / "parts.xml").write_text(INC.format("<size/>"))
    (folder / "model").mkdir()
    (folder / "model" / "parts.xml").symlink_to(folder / "outside" / "parts.xml")
    return mjcf_file(folder / "model", Edit("", COMPILER, COMPILER + '<include file="parts.xml"/>', ""))


def _folder(folder, name: str):
    (folder / name).mkdir()
    return folder / name


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)


@pytest.mark.parametrize("name, bundled", [("m\x1b[31m.urdf", "rrr_1dof.urdf"), ("m\x9b2J.xml", "three_rps.mjcf.xml")])
def test_file_names_are_printed_escaped_in_normal_output_too(tmp_path, capfd, name, bundled):
    """pm2e info names the file, and an import's notes too: escaped (ESC, and the 8-bit CSI)."""
    shutil.copy(MODELS / bundled, tmp_path / name)
    code, out, err = pm2e(capfd, "info", tmp_path / name)
    shown = name.encode("unicode_escape").decode()
    assert code == 0 and out[0].endswith(f"/{shown})") and not any(name in line for line in out)
    assert not any(c in line for line in out for c in "\x1b\x9b")


def test_matplotlib_says_nothing_when_home_is_not_writable(tmp_path):
    """HOME a file (so ~/.config/matplotlib cannot be made, even by root): a plot is written and stderr
    is empty; the temporary folder pm2e gave matplotlib is gone afterwards."""
    home = tmp_path / "home"
    home.write_text("not a folder")
    env = {k: v for k, v in os.environ.items() if k not in ("MPLCONFIGDIR", "XDG_CONFIG_HOME", "XDG_CACHE_HOME")}
    env.update(HOME=str(home), TMPDIR=str(tmp_path), PYTHONPATH=str(ROOT))
    out = subprocess.run(COMMAND + ["map", MODELS / "mechanism_I.urdf", "--grid", "x=0.16:0.2:2,y=0.13:0.15:2",
                                    "--fixed", "rz=0", "--metric", "kmin-trans", "--plot", tmp_path / "map.png"],
                         capture_output=True, text=True, env=env, cwd=tmp_path)
    assert (out.returncode, out.stderr) == (0, ""), out.stderr
    assert (tmp_path / "map.png").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["home", "map.png"]


def test_a_writable_home_is_left_to_matplotlib(monkeypatch, tmp_path):
    from pm2e_pin import cli
    monkeypatch.delenv("MPLCONFIGDIR", raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cli.quiet_matplotlib_folders()
    assert "MPLCONFIGDIR" not in os.environ and not (tmp_path / "config").exists()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file" / "cache"))
    (tmp_path / "file").write_text("")
    cli.quiet_matplotlib_folders()
    assert os.environ["MPLCONFIGDIR"] != str(tmp_path) and os.path.isdir(os.environ["MPLCONFIGDIR"])


if sys.platform == "win32":  # pragma: no cover
    pytestmark = pytest.mark.skip("file names with any byte, /dev/urandom: POSIX")
