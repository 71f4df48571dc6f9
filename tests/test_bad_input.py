"""The bad-input corpus: files, URDF, pm2e elements, poses, options, expectation files, JUnit
reports and the viewer. Every case runs the ``pm2e`` command (in-process, pm2e_pin.cli.main,
with file descriptors captured: a C library's own output would show) and asserts its exit
status and the one line it prints: ``pm2e: error: FILE: ELEMENT: PROBLEM`` (status 2), or for
``pm2e check`` the one ``FAIL`` line of the check concerned (status 1). No traceback, no
second line, and no number that is not finite."""
from __future__ import annotations

import builtins
import json
import math
import os
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import MODELS
from support import COMMAND, Case, as_nobody, assert_one_line, pm2e

from pm2e_pin.model.file_format import example_robot_data_dir
from pm2e_pin.model.extension import NS

pytest_plugins = ["pytester"]

MECH_I = (MODELS / "mechanism_I.urdf").read_text()
TRUNCATED = MECH_I.index("<pm2e:loop ") + len("<pm2e:loop ")  # the file cut inside a tag
EXPECT_I = (MODELS / "mechanism_I.expect.toml").read_text()
UR10 = f"{example_robot_data_dir()}/ur_description/urdf/ur10_robot.urdf"
LEG1_P = '<axis xyz="1.0 0 0"/>\n    <limit lower="0.04" upper="0.3" effort="100" velocity="1"/>'
assert LEG1_P in MECH_I


def model(tmp_path: Path, old: str | None = None, new: str = "", text: str = MECH_I, name: str = "m.urdf") -> Path:
    """Mechanism I (or ``text``) with ``old`` replaced once by ``new``, written to tmp_path."""
    if old is not None:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / name
    path.write_text(text)
    return path


def pm2e_in_link(tag: str) -> str:
    return f'<link name="base"><{tag}/></link>'


def _bad_model(kind, id, old, new, line, command=("stiffness",), extra=()):
    return Case(kind, id, lambda t: [*command, model(t, old, new), *extra], 2, line)


def _origin(attr):
    return '<origin xyz="-0.038 0 0" rpy="0 0 0"/>', f'<origin {attr}/>'


CASES = [
    # ------------------------------------------------------------------ files
    Case("files", "missing file", lambda t: ["stiffness", t / "nope.urdf"], 2, r"nope\.urdf: file not found$"),
    Case("files", "a directory", lambda t: ["info", t], 2, r": is a directory, not a model file$"),
    Case("files", "not XML", lambda t: ["info", model(t, text="\x00\x01 binary")], 2,
         r"m\.urdf: line 1: not well-formed XML"),
    Case("files", "empty file", lambda t: ["info", model(t, text="")], 2, r"m\.urdf: line 1: not well-formed XML"),
    Case("files", "truncated", lambda t: ["info", model(t, text=MECH_I[:TRUNCATED])], 2,
         rf"m\.urdf: line {MECH_I[:TRUNCATED].count(chr(10)) + 1}: not well-formed XML \("),
    Case("files", "not UTF-8", lambda t: ["info", _latin1(t)], 2,
         r"m\.urdf: line 6: not well-formed XML \(Invalid bytes in character encoding"),
    Case("files", "root is not robot", lambda t: ["info", model(t, text="<foo/>")], 2,
         r"m\.urdf: line 1: <foo>: is not a URDF \(<robot>\), an MJCF file \(<mujoco>\) or a <pm2e:extension>$"),
    Case("files", "sidecar names a missing URDF",
         lambda t: ["info", model(t, text=f'<pm2e:extension xmlns:pm2e="{NS}" urdf="gone.urdf"/>', name="s.xml")],
         2, r"gone\.urdf: file not found$"),
    Case("files", "--extension missing", lambda t: ["info", MODELS / "mechanism_I.urdf", "--extension",
                                                    t / "no.xml"], 2, r"no\.xml: file not found$"),
    Case("files", "empty MODEL", lambda t: ["info", ""], 2, r"^pm2e: error: MODEL: is empty"),
    # ------------------------------------------------------------------ URDF
    _bad_model("URDF", "NaN in an origin", *_origin('xyz="nan 0 0" rpy="0 0 0"'),
               r'm\.urdf: line 28: <origin> in <joint name="platform_a1_fixed">: attribute xyz=\'nan 0 0\' is not '
               r"finite$"),
    _bad_model("URDF", "inf in an rpy", *_origin('xyz="0 0 0" rpy="0 inf 0"'),
               r"line 28: <origin> in <joint name=\"platform_a1_fixed\">: attribute rpy='0 inf 0' is not finite$"),
    _bad_model("URDF", "two numbers for xyz", *_origin('xyz="0 0"'),
               r"line 28: <origin> in <joint name=\"platform_a1_fixed\">: attribute xyz='0 0' needs 3 numbers$"),
    _bad_model("URDF", "axis not numeric", '<axis xyz="1.0 0 0"/>', '<axis xyz="a b c"/>',
               r"line 41: <axis> in <joint name=\"leg1_p\">: attribute xyz='a b c' is not numeric$"),
    _bad_model("URDF", "zero-length axis", '<axis xyz="1.0 0 0"/>', '<axis xyz="0 0 0"/>',
               r'line 37: <joint name="leg1_p">: <axis xyz="0 0 0"> has zero length: a prismatic joint needs a '
               r"direction$"),
    _bad_model("URDF", "NaN limit", 'lower="0.04"', 'lower="nan"',
               r"line 42: <limit> in <joint name=\"leg1_p\">: attribute lower='nan' is not finite$"),
    _bad_model("URDF", "no limit on a prismatic joint", LEG1_P, '<axis xyz="1.0 0 0"/>',
               r'line 37: <joint name="leg1_p">: a prismatic joint needs a <limit'),
    _bad_model("URDF", "lower above upper", 'lower="0.04" upper="0.3"', 'lower="0.4" upper="0.3"',
               r'line 37: <joint name="leg1_p">: <limit> lower=0.4 is above upper=0.3$'),
    _bad_model("URDF", "limit without effort", 'lower="0.04" upper="0.3" effort="100"', 'lower="0.04" upper="0.3"',
               r"line 42: <limit> in <joint name=\"leg1_p\">: missing attribute 'effort'"),
    _bad_model("URDF", "NaN damping", LEG1_P, LEG1_P + '<dynamics damping="nan"/>',
               r"<dynamics> in <joint name=\"leg1_p\">: attribute damping='nan' is not finite$"),
    _bad_model("URDF", "empty dynamics", LEG1_P, LEG1_P + '<dynamics/>',
               r"<dynamics> in <joint name=\"leg1_p\">: needs damping or friction$"),
    _bad_model("URDF", "mimic multiplier", LEG1_P, LEG1_P + '<mimic joint="leg1_r1" multiplier="x"/>',
               r"<mimic> in <joint name=\"leg1_p\">: attribute multiplier='x' is not numeric$"),
    _bad_model("URDF", "NaN mass", '<link name="base"/>', '<link name="base"><inertial><mass value="nan"/>'
               '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>',
               r"line 6: <mass> in <link name=\"base\">: attribute value='nan' is not finite$"),
    _bad_model("URDF", "inertia not numeric", '<link name="base"/>', '<link name="base"><inertial><mass value="1"/>'
               '<inertia ixx="one" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>',
               r"<inertia> in <link name=\"base\">: attribute ixx='one' is not numeric$"),
    _bad_model("URDF", "NaN visual origin", '<link name="base"/>', '<link name="base"><visual><origin xyz="0 nan 0"/>'
               '<geometry><box size="1 1 1"/></geometry></visual></link>',
               r"<origin> in <link name=\"base\">: attribute xyz='0 nan 0' is not finite$"),
    _bad_model("URDF", "box size", '<link name="base"/>', '<link name="base"><collision><geometry>'
               '<box size="1 1"/></geometry></collision></link>',
               r"<box> in <link name=\"base\">: attribute size='1 1' needs 3 numbers$"),
    _bad_model("URDF", "mesh scale", '<link name="base"/>', '<link name="base"><visual><geometry>'
               '<mesh filename="x.stl" scale="1 1 inf"/></geometry></visual></link>',
               r"<mesh> in <link name=\"base\">: attribute scale='1 1 inf' is not finite$"),
    _bad_model("URDF", "colour", '<link name="base"/>', '<link name="base"><visual><geometry><box size="1 1 1"/>'
               '</geometry><material name="m"><color rgba="1 0 0"/></material></visual></link>',
               r"<color> in <link name=\"base\">: attribute rgba='1 0 0' needs 4 numbers$"),
    _bad_model("URDF", "unknown joint type", '<joint name="leg1_p" type="prismatic">',
               '<joint name="leg1_p" type="slider">',
               r'line 37: <joint name="leg1_p">: unknown joint type \'slider\'$'),
    _bad_model("URDF", "link defined twice", '<link name="platform"/>', '<link name="base"/>',
               r'line 7: <link name="base">: link \'base\' is defined twice$'),
    _bad_model("URDF", "missing parent link", '<parent link="leg1_link1"/>', '<parent link="nowhere"/>',
               r'line 37: <joint name="leg1_p">: parent link \'nowhere\' does not exist$'),
    _bad_model("URDF", "a second root", '<link name="base"/>', '<link name="base"/><link name="stray"/>',
               r"line 4: <robot name=\"mechanism_I\">: the tree must have exactly one root link"),
    # ------------------------------------------------------------------ pm2e elements
    _bad_model("pm2e elements", "a pose inside a link", '<link name="base"/>',
               '<link name="base"><pm2e:pose name="x"><pm2e:ee name="ee" xyz="0.18 0.147 0"/></pm2e:pose></link>',
               r'm\.urdf: line 6: <pm2e:pose name="x">: a pm2e element inside line 6: <link name="base"> is ignored: '
               r"put it directly in line 4: <robot name=\"mechanism_I\">$"),
    _bad_model("pm2e elements", "a role inside a joint", LEG1_P,
               LEG1_P + '<pm2e:joint name="leg1_p" role="actuated" stiffness="1" rest="0.1"/>',
               r'<pm2e:joint name="leg1_p">: a pm2e element inside line 37: <joint name="leg1_p"> is ignored'),
    _bad_model("pm2e elements", "a loop inside a pose", '<pm2e:pose name="I-a">',
               '<pm2e:pose name="I-a"><pm2e:loop name="x" link="leg1_tip" to="platform"/>',
               r'<pm2e:loop name="x">: inside line \d+: <pm2e:pose name="I-a">, which holds only <pm2e:ee>, '
               r"<pm2e:joint>$"),
    _bad_model("pm2e elements", "a child in a loop", '<pm2e:loop name="leg1" type="planar" link="leg1_tip" '
               'to="platform_a1"/>', '<pm2e:loop name="leg1" type="planar" link="leg1_tip" to="platform_a1">'
               '<pm2e:ee name="ee"/></pm2e:loop>',
               r'<pm2e:ee name="ee">: inside line \d+: <pm2e:loop name="leg1">, which takes no child elements$'),
    _bad_model("pm2e elements", "NaN in a pose", 'xyz="0.18 0.147 0"', 'xyz="0.18 nan 0"',
               r"line \d+: <pm2e:ee name=\"ee\">: attribute xyz='0.18 nan 0' is not finite$"),
    _bad_model("pm2e elements", "NaN stiffness", 'stiffness="114.2"', 'stiffness="nan"',
               r"<pm2e:joint name=\"leg1_p\">: attribute stiffness='nan' is not finite$"),
    _bad_model("pm2e elements", "infinite stiffness", 'stiffness="114.2"', 'stiffness="inf"',
               r"<pm2e:joint name=\"leg1_p\">: attribute stiffness='inf' is not finite$"),
    _bad_model("pm2e elements", "NaN rest", 'rest="0.092"', 'rest="NaN"',
               r"<pm2e:joint name=\"leg1_p\">: attribute rest='NaN' is not finite$"),
    _bad_model("pm2e elements", "unknown element", '<pm2e:loop name="leg1"', '<pm2e:lop name="x"/><pm2e:loop '
               'name="leg1"', r'<pm2e:lop name="x">: unknown element <pm2e:lop>$'),
    _bad_model("pm2e elements", "a pose seeds universe", '<pm2e:ee name="ee" xyz="0.18 0.147 0" rpy="0 0 0"/>',
               '<pm2e:ee name="ee" xyz="0.18 0.147 0" rpy="0 0 0"/><pm2e:joint name="universe" value="1"/>',
               r"<pm2e:pose name=\"I-a\">: unknown joint 'universe' \('universe' is Pinocchio's root, not a joint"),
    _bad_model("pm2e elements", "a pose seeds a floating joint", '<pm2e:ee name="ee" xyz="0.18 0.147 0" '
               'rpy="0 0 0"/>', '<pm2e:ee name="ee" xyz="0.18 0.147 0" rpy="0 0 0"/><pm2e:joint '
               'name="platform_free" value="1"/>',
               r"<pm2e:pose name=\"I-a\">: joint 'platform_free' is not a revolute or prismatic joint"),
    _bad_model("pm2e elements", "unknown loop type", 'type="planar" link="leg1_tip"', 'type="hinge" link="leg1_tip"',
               r'<pm2e:loop name="leg1">: loop type \'hinge\' is not one of'),
    _bad_model("pm2e elements", "unknown attribute", 'role="zero_stiffness" seed="-0.22"',
               'role="zero_stiffness" sed="-0.22"', r'<pm2e:joint name="leg1_r1">: unknown attribute \'sed\'$'),
    _bad_model("pm2e elements", "reference xyz and world", '<pm2e:reference xyz="0 0 0"/>',
               '<pm2e:reference xyz="0 0 0" world="0 0 0"/>',
               r"<pm2e:reference>: give exactly one of xyz= \(on the EE body\) or world=$"),
    Case("pm2e elements", "a URDF element in a sidecar",
         lambda t: ["info", model(t, text=f'<pm2e:extension xmlns:pm2e="{NS}" urdf="{UR10}"><link name="x"/>'
                                           '</pm2e:extension>', name="s.xml")], 2,
         r's\.xml: line 1: <link name="x">: only pm2e elements belong in a <pm2e:extension>'),
    # ------------------------------------------------------------------ poses
    Case("poses", "unknown pose", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-z"], 2,
         r"mechanism_I\.urdf: pose 'I-z': unknown pose name \(known: I-a, "),
    Case("poses", "--pose empty", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--pose", ""], 2,
         r"^pm2e: error: --pose: is empty: give a value, or leave the option out$"),
    Case("poses", "--ee empty", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", ""], 2,
         r"^pm2e: error: --ee: is empty"),
    Case("poses", "--ee in mm", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=180,y=147"], 2,
         r"mechanism_I\.urdf: the given pose: unreachable: loop 'leg1' cannot close: its end would be \d+\.\d+ m "
         r"from its first joint, beyond the chain's reach of 0\.3 m"),
    Case("poses", "--ee 1e6 m away", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=1e6"], 2,
         r"the given pose: unreachable: loop 'leg1' cannot close: its end would be 1e\+06 m from its first joint"),
    Case("poses", "--ee 1e300 m away", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=1e300,y=1e300"],
         2, r"unreachable: loop 'leg1' cannot close: its end would be 1\.41421e\+300 m from its first joint"),
    Case("poses", "spatial 1e6 m away", lambda t: ["stiffness", MODELS / "griffis_duffy_6ups.urdf", "--ee",
                                                   "z=1e6"], 2,
         r"griffis_duffy_6ups\.urdf: the given pose: unreachable"),
    Case("poses", "PM2E 1e6 m away", lambda t: ["wrench", MODELS / "mechanism_IV.urdf", "--ee1", "x=1e6", "--ee2",
                                                "x=0.06,z=0.21"], 2,
         r"mechanism_IV\.urdf: the given pose: unreachable"),
    Case("poses", "--ee nan", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=nan"], 2,
         r"^pm2e: error: --ee: 'nan' is not finite$"),
    Case("poses", "--ee unknown coordinate", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "z=1"], 2,
         r"--ee: unknown coordinate 'z' \(names: x, y, rz\)$"),
    Case("poses", "--ee repeated", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=0.1,x=0.2"], 2,
         r"--ee: coordinate 'x' given twice$"),
    Case("poses", "--pose and --ee", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-a", "--ee",
                                                "x=0.18"], 2, r"--pose: give a pose name, or an explicit"),
    Case("poses", "--ee1 on a PM", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee1", "x=0.18", "--ee2",
                                              "x=0.18"], 2,
         r"--ee1/--ee2: this model has one end-effector: give --ee$"),
    Case("poses", "--joints universe", lambda t: ["stiffness", MODELS / "ur10.pm2e.xml", "--joints", "universe=1"], 2,
         r"ur10\.pm2e\.xml: --joints: unknown joint 'universe' \('universe' is Pinocchio's root"),
    Case("poses", "--joints repeated", lambda t: ["stiffness", MODELS / "ur10.pm2e.xml", "--joints",
                                                  "elbow_joint=1,elbow_joint=2"], 2,
         r"^pm2e: error: --joints: joint 'elbow_joint' given twice$"),
    Case("poses", "--joints unknown", lambda t: ["stiffness", MODELS / "ur10.pm2e.xml", "--joints", "elbow=1"], 2,
         r"--joints: unknown joint 'elbow' \(the joints: shoulder_pan_joint, "),
    Case("poses", "--joints nan", lambda t: ["stiffness", MODELS / "ur10.pm2e.xml", "--joints", "elbow_joint=nan"], 2,
         r"--joints: 'elbow_joint=nan': the value is not finite$"),
    Case("poses", "--joints not a number", lambda t: ["stiffness", MODELS / "ur10.pm2e.xml", "--joints",
                                                      "elbow_joint=one"], 2, r"--joints: 'one' is not a number$"),
    Case("poses", "--relative-to unknown", lambda t: ["wrench", MODELS / "mechanism_IV.urdf", "--pose", "b1",
                                                      "--relative-to", "zz"], 2, r"pose 'zz': unknown pose name"),
    # ------------------------------------------------------------------ options
    Case("options", "--joint-stiffness inf", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--joint-stiffness",
                                                        "leg1_p=inf@0.092"], 2,
         r"^pm2e: error: --joint-stiffness: 'leg1_p=inf@0\.092': stiffness and rest must be finite numbers$"),
    Case("options", "--joint-stiffness NaN rest", lambda t: ["stiffness", MODELS / "mechanism_I.urdf",
                                                             "--joint-stiffness", "leg1_p=100@nan"], 2,
         r"--joint-stiffness: 'leg1_p=100@nan': stiffness and rest must be finite numbers$"),
    Case("options", "--joint-stiffness negative", lambda t: ["stiffness", MODELS / "mechanism_I.urdf",
                                                             "--joint-stiffness", "leg1_p=-1"], 2,
         r"--joint-stiffness: 'leg1_p=-1': stiffness must be positive$"),
    Case("options", "--joint-stiffness repeated", lambda t: ["stiffness", MODELS / "mechanism_I.urdf",
                                                             "--joint-stiffness", "leg1_p=1,leg1_p=2"], 2,
         r"--joint-stiffness: joint 'leg1_p' given twice$"),
    Case("options", "--loading unknown", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--loading", "full"], 2,
         r"^pm2e: error: argument --loading: invalid choice: 'full'"),
    Case("options", "--ee-link empty", lambda t: ["stiffness", UR10, "--ee-link", ""], 2, r"--ee-link: is empty"),
    Case("options", "a stiffness of 1e308", lambda t: ["stiffness", _huge(t), "--pose", "I-a"], 2,
         r"m\.urdf: pose 'I-a': K\[x,x\] is inf: the computation overflows the floating-point range; the stiffest "
         r"joint is 'leg1_p' at 1e\+308 N/m \(line \d+: <pm2e:joint name=\"leg1_p\">\)$"),
    Case("options", "a stiffness of 1e308, JSON", lambda t: ["stiffness", _huge(t), "--json"], 2,
         r"m\.urdf: pose 'I-a': K\[x,x\] is inf: the computation overflows"),
    Case("options", "--finite-differences in a frame", lambda t: ["stiffness", MODELS / "mechanism_III.urdf", "--pose",
                                                                  "III-a", "--frame", "world", "--finite-differences"],
         2, r"--finite-differences: finite differences are taken at the EE reference points"),
    Case("options", "--expect with two models", lambda t: ["check", MODELS / "mechanism_I.urdf",
                                                           MODELS / "rrr_1dof.urdf", "--expect", t / "x.toml"], 2,
         r"--expect: names the expectation file of one model"),
    # ------------------------------------------------------------------ expectation files (FAIL lines, status 1)
    Case("expectation files", "empty file", lambda t: _check(t, ""), 1,
         r"expectation file: .*m\.expect\.toml: no expectations, so nothing would be checked; write them with "
         r"`pm2e check .*m\.urdf --update`, review the file and commit it$"),
    Case("expectation files", "settings only", lambda t: _check(t, 'loading = "exact"\n'), 1,
         r"expectation file: .*m\.expect\.toml: no expectations, so nothing would be checked"),
    Case("expectation files", "not UTF-8", lambda t: _check(t, b'[pose.I-a]\n"K[x,x]" = 1.0 # \xff\n'), 1,
         r"expectation file: .*m\.expect\.toml: line 2: not UTF-8 text \(byte 0xff\); TOML files are UTF-8$"),
    Case("expectation files", "nested too deeply", lambda t: _check(t, "x = " + "[" * 20000 + "]" * 20000 + "\n"), 1,
         r"expectation file: .*m\.expect\.toml: not valid TOML here: its arrays or tables are nested too deeply$"),
    Case("expectation files", "a directory", lambda t: ["check", model(t), "--expect", t], 1,
         r"expectation file: .*: is a directory, not an expectation file$"),
    Case("expectation files", "a directory beside the model", lambda t: _directory_beside(t), 1,
         r"expectation file: .*m\.expect\.toml: is a directory, not an expectation file$"),
    Case("expectation files", "not TOML", lambda t: _check(t, "[pose\n"), 1, r"m\.expect\.toml: not valid TOML"),
    Case("expectation files", "unknown key", lambda t: _check(t, "[pose.I-a]\nstiff = 1.0\n"), 1,
         r"m\.expect\.toml: \[pose\.I-a\]: unknown key 'stiff'"),
    Case("expectation files", "unknown pose", lambda t: _check(t, "[pose.I-zz]\nmobility = 3\n"), 1,
         r"m\.expect\.toml: pose\(s\) I-zz are not named poses of the model"),
    Case("expectation files", "NaN value", lambda t: _check(t, '[pose.I-a]\n"K[x,x]" = nan\n'), 1,
         r"m\.expect\.toml: \[pose\.I-a\] K\[x,x\]: expected a number or a table, got nan$"),
    Case("expectation files", "inf bound", lambda t: _check(t, '[pose.I-a]\n"K[x,x]" = { min = -inf }\n'), 1,
         r"m\.expect\.toml: \[pose\.I-a\] K\[x,x\]: min must be a finite number$"),
    Case("expectation files", "--update into a missing folder",
         lambda t: ["check", model(t), "--update", "--expect", t / "gone" / "x.toml"], 1,
         r"expectation file: .*x\.toml: cannot write the expectation file: the directory '.*gone' does not exist$"),
    # ------------------------------------------------------------------ JUnit
    Case("JUnit", "--junit-xml into a missing folder", lambda t: ["check", MODELS / "rrr_1dof.urdf", "--junit-xml",
                                                                  t / "reports" / "r.xml"], 2,
         r"r\.xml: --junit-xml: the directory '.*reports' does not exist$"),
    Case("JUnit", "--junit-xml into a directory", lambda t: ["check", MODELS / "rrr_1dof.urdf", "--junit-xml", t], 2,
         r": --junit-xml: is a directory, not a file$"),
    Case("JUnit", "--junit-xml on a full device", lambda t: ["check", MODELS / "rrr_1dof.urdf", "--junit-xml",
                                                             "/dev/full"], 2,
         r"^pm2e: error: /dev/full: cannot write the JUnit XML report \(No space left on device\)$"),
    # ------------------------------------------------------------------ viewer
    Case("viewer", "mesh /etc/shadow", lambda t: _view(t, "/etc/shadow"), 2,
         r"m\.urdf: line 6: <mesh> in <link name=\"base\">: '/etc/shadow' is not a mesh file the viewer draws "
         r"\(\.dae, \.stl, \.obj\); the link is drawn without it$"),
    Case("viewer", "mesh ../../..", lambda t: _view(t, "../../.."), 2,
         r"<mesh> in <link name=\"base\">: '.*/\.\./\.\./\.\.' is not a mesh file \(it is a directory or a device\)"),
    Case("viewer", "missing package:// mesh", lambda t: _view(t, "package://nope/x.stl"), 2,
         r"<mesh> in <link name=\"base\">: cannot find 'package://nope/x\.stl' \(searched"),
    Case("viewer", "missing mesh file", lambda t: _view(t, "meshes/gone.stl"), 2,
         r"<mesh> in <link name=\"base\">: mesh file '.*meshes/gone\.stl' not found; the link is drawn without it$"),
    Case("viewer", "--scale nan", lambda t: ["view", MODELS / "mechanism_I.urdf", "--scale", "nan", "--html",
                                             t / "v.html"], 2, r"^pm2e: error: --scale: nan is not a positive finite"),
    Case("viewer", "--scale 0", lambda t: ["view", MODELS / "mechanism_I.urdf", "--scale", "0", "--html",
                                           t / "v.html"], 2, r"--scale: 0 is not a positive finite amplification$"),
    Case("viewer", "--scale -inf", lambda t: ["view", MODELS / "mechanism_I.urdf", "--scale=-inf", "--html",
                                              t / "v.html"], 2, r"--scale: -inf is not a positive finite"),
    Case("viewer", "--html into a missing folder", lambda t: ["view", MODELS / "mechanism_I.urdf", "--html",
                                                              t / "no" / "v.html"], 2,
         r"v\.html: --html: the directory '.*no' does not exist$"),
    Case("viewer", "--html into a directory", lambda t: ["view", MODELS / "mechanism_I.urdf", "--html", t], 2,
         r": --html: is a directory, not a file$"),
    Case("viewer", "--html on a full device", lambda t: ["view", MODELS / "mechanism_I.urdf", "--html", "/dev/full"],
         2, r"^pm2e: error: /dev/full: cannot write the page \(No space left on device\)$"),
    Case("viewer", "a planar model's fz", lambda t: ["view", MODELS / "mechanism_I.urdf", "--wrench", "fz=1",
                                                     "--html", t / "v.html"], 2,
         r"^pm2e: error: --wrench: unknown wrench component 'fz' \(names: mz, fx, fy\)$"),
    Case("viewer", "unknown chain", lambda t: ["view", MODELS / "mechanism_I.urdf", "--chain", "leg9", "--html",
                                               t / "v.html"], 2, r"mechanism_I\.urdf: chain 'leg9': unknown chain"),
    Case("viewer", "--wrench empty", lambda t: ["view", MODELS / "mechanism_I.urdf", "--wrench", "", "--html",
                                                t / "v.html"], 2, r"^pm2e: error: --wrench: is empty"),
    # ------------------------------------------------------------------ maps and sweeps
    Case("maps and sweeps", "zero points", lambda t: _map("x=0.1:0.2:0"), 2,
         r"^pm2e: error: --grid: x: '0\.1:0\.2:0': N = 0 points: a grid axis needs at least 2 \(a single value "
         r"belongs in --fixed\)$"),
    Case("maps and sweeps", "negative step", lambda t: _map("x=0.2:0.1:5"), 2,
         r"^pm2e: error: --grid: x: '0\.2:0\.1:5': the step is -0\.025 m: STOP must be greater than START$"),
    Case("maps and sweeps", "zero step", lambda t: _map("y=0.15:0.15:3"), 2, r"the step is 0 m: STOP must be"),
    Case("maps and sweeps", "unknown coordinate", lambda t: _map("z=0:1:3"), 2,
         r"^pm2e: error: --grid: unknown coordinate 'z' \(the pose chart's: x, y, rz\)$"),
    Case("maps and sweeps", "unknown fixed coordinate", lambda t: _map("x=0.1:0.2:3", "--fixed", "yaw=0"), 2,
         r"^pm2e: error: --fixed: unknown coordinate 'yaw'"),
    Case("maps and sweeps", "unknown metric", lambda t: _map("x=0.1:0.2:3", metric="kmin"), 2,
         r"^pm2e: error: --metric: unknown metric 'kmin' \(did you mean kmin-rot, kmin-trans\?\); the metrics: "
         r"kmin-trans, "),
    Case("maps and sweeps", "a metric given twice", lambda t: _map("x=0.1:0.2:3", metric="cond,cond"), 2,
         r"^pm2e: error: --metric: 'cond' given twice$"),
    Case("maps and sweeps", "a PM2E's block metric without its end-effector",
         lambda t: ["map", MODELS / "mechanism_IV.urdf", "--grid", "dx=0.1:0.12:2", "--metric", "kmin-trans"], 2,
         r"--metric: 'kmin-trans': a PM2E has one per end-effector and one for the relative motion: "
         r"e1\.kmin-trans, e2\.kmin-trans or rel\.kmin-trans$"),
    Case("maps and sweeps", "unknown parameter", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--set",
                                                            "leg1_p.stifness=300"], 2,
         r"mechanism_I\.urdf: --set: unknown parameter 'leg1_p\.stifness' \(close matches: leg1_p\.stiffness"),
    Case("maps and sweeps", "a sweep's unknown parameter", lambda t: _sweep("leg1_p.stifnes=100:200:3"), 2,
         r"mechanism_I\.urdf: --vary: unknown parameter 'leg1_p\.stifnes' \(close matches: leg1_p\.stiffness"),
    Case("maps and sweeps", "a sweep of one value", lambda t: _sweep("leg1_p.stiffness=100:200:1"), 2,
         r"^pm2e: error: --vary: leg1_p\.stiffness: '100:200:1': N = 1 points"),
    Case("maps and sweeps", "a negative stiffness in a sweep", lambda t: _sweep("leg1_p.stiffness=-100:200:3"), 2,
         r"--vary: 'leg1_p\.stiffness' = -100: must be positive \(N/m\)$"),
    Case("maps and sweeps", "--set not NAME=VALUE", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--set",
                                                               "leg1_p.stiffness"], 2,
         r"^pm2e: error: --set: 'leg1_p\.stiffness' is not NAME=VALUE$"),
    # --scheduler and --workers: tests/cli/test_bad_input_scaleout.py
    Case("maps and sweeps", "every pose unreachable", lambda t: _map("x=5:6:3"), 2,
         r"mechanism_I\.urdf: --grid: every one of the 3 poses is unreachable \(first: unreachable: loop 'leg\d' "
         r"cannot close: its end would be"),
    Case("maps and sweeps", "a plot of four coordinates",
         lambda t: ["map", MODELS / "griffis_duffy_6ups.urdf", "--grid", "x=0.09:0.1:2,y=0.03:0.04:2,z=0.11:0.12:2,"
                    "yaw=0.7:0.8:2", "--metric", "cond", "--plot", t / "m.png"], 2,
         r"^pm2e: error: --plot: a plot shows 1-, 2- or 3-dimensional grids; --grid has 4 coordinates"),
    Case("maps and sweeps", "chunks of no pose", lambda t: _map("x=0.17:0.19:2", "--chunk-size", "0"), 2,
         r"^pm2e: error: --chunk-size: 0: give at least 1 pose per chunk$"),
    Case("maps and sweeps", "--csv into a missing folder", lambda t: _map("x=0.17:0.19:2", "--csv",
                                                                          t / "no" / "m.csv"), 2,
         r"m\.csv: --csv: the directory '.*no' does not exist$"),
]


def _map(grid: str, *extra, metric: str = "kmin-trans") -> list:
    return ["map", MODELS / "mechanism_I.urdf", "--grid", grid, "--metric", metric, *extra]


def _sweep(vary: str) -> list:
    return ["sweep", MODELS / "mechanism_I.urdf", "--vary", vary, "--over", "x=0.17:0.19:2", "--fixed", "rz=0",
            "--metric", "kmin-trans"]


def _check(tmp_path: Path, expectations: str | bytes | None) -> list:
    m = model(tmp_path)
    if expectations is not None:
        f = tmp_path / "m.expect.toml"
        f.write_bytes(expectations if isinstance(expectations, bytes) else expectations.encode())
    return ["check", m]


def _huge(tmp_path: Path) -> Path:
    """Mechanism I with springs of 1e308 N/m (finite, but K overflows)."""
    return model(tmp_path, text=MECH_I.replace('stiffness="114.2"', 'stiffness="1e308"'))


def _latin1(tmp_path: Path) -> Path:
    path = tmp_path / "m.urdf"
    path.write_bytes(MECH_I.encode().replace(b'<link name="base"/>', b'<link name="b\xe9"/>'))
    return path


def _directory_beside(tmp_path: Path) -> list:
    (tmp_path / "m.expect.toml").mkdir()
    return ["check", model(tmp_path)]


def _view(tmp_path: Path, mesh: str) -> list:
    visual = f'<link name="base"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>'
    return ["view", model(tmp_path, '<link name="base"/>', visual), "--pose", "I-a", "--html", tmp_path / "v.html"]


def test_the_corpus_covers_every_class_with_sixty_cases_or_more():
    kinds = {c.kind for c in CASES}
    assert kinds == {"files", "URDF", "pm2e elements", "poses", "options", "expectation files", "JUnit", "viewer",
                     "maps and sweeps"}
    assert len(CASES) >= 60 and len({(c.kind, c.id) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)

# ----------------------------------------------------------------------------- what the corpus cannot run in-process


@pytest.fixture
def unreadable_model():
    folder = Path(tempfile.mkdtemp(prefix="pm2e-unreadable-"))
    folder.chmod(0o755)
    shutil.copy(MODELS / "mechanism_I.urdf", folder / "m.urdf")
    (folder / "m.urdf").chmod(0o000)
    (folder / "m.expect.toml").write_text(EXPECT_I)
    (folder / "m.expect.toml").chmod(0o644)
    shutil.copy(MODELS / "rrr_1dof.urdf", folder / "ok.urdf")
    (folder / "ok.urdf").chmod(0o644)
    folder.joinpath("reports").mkdir(mode=0o777)
    folder.joinpath("reports").chmod(0o777)
    yield folder
    shutil.rmtree(folder)


def test_a_model_file_the_user_may_not_read(unreadable_model):
    """Run as a user without read permission (as nobody: root reads everything): pm2e stiffness
    gives one line, pm2e check a FAIL line, still checks the other model and writes its report."""
    prefix = as_nobody()
    if prefix is None:
        pytest.skip("cannot run a command as another user here (no setpriv, or nobody cannot run pm2e)")
    m = unreadable_model / "m.urdf"
    out = subprocess.run(prefix + COMMAND + ["stiffness", str(m)], capture_output=True, text=True, check=False)
    assert (out.returncode, out.stderr) == (2, f"pm2e: error: {m}: cannot read it (Permission denied)\n")
    report = unreadable_model / "reports" / "r.xml"
    out = subprocess.run(prefix + COMMAND + ["check", str(m), str(unreadable_model / "ok.urdf"), "--junit-xml",
                                             str(report)], capture_output=True, text=True, check=False)
    assert out.returncode == 1 and out.stderr == ""
    assert f"FAIL  {m}: cannot read it (Permission denied)" in out.stdout.splitlines()
    assert f"ok    {unreadable_model / 'ok.urdf'}: rrr_1dof: " in out.stdout
    assert ET.parse(report).getroot().get("failures") == "1"


def test_an_unreadable_file_in_process(tmp_path, monkeypatch, capfd):
    """The same code path as for a user without permission, as root: open() raises
    PermissionError for the model, then for the expectation file."""
    m = model(tmp_path)
    expect = tmp_path / "m.expect.toml"
    expect.write_text(EXPECT_I)
    forbidden = {str(m)}
    real_open = builtins.open

    def guarded(path, *args, **kwargs):
        if str(path) in forbidden:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)
    monkeypatch.setattr(builtins, "open", guarded)
    code, _, err = pm2e(capfd, "info", m)
    assert (code, err) == (2, [f"pm2e: error: {m}: cannot read it (Permission denied)"])
    forbidden = {str(expect)}
    code, out, err = pm2e(capfd, "check", m)
    assert code == 1 and err == []
    want = f"FAIL  {m}: expectation file: {expect}: cannot read it (Permission denied)"
    assert [line for line in out if line.startswith("FAIL")] == [want]
    assert sum(line.startswith(f"ok    {m}: pose ") for line in out) == 8  # the model is still checked


def test_urdfdom_never_speaks_on_the_console():
    """A NaN in an origin used to print six urdfdom ``Error:`` lines before pm2e's own: the real
    stderr of the command is one line."""
    with tempfile.TemporaryDirectory() as folder:
        m = model(Path(folder), *_origin('xyz="nan 0 0"'))
        out = subprocess.run(COMMAND + ["info", str(m)], capture_output=True, text=True, check=False)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "Error:" not in out.stderr


def test_what_urdfdom_alone_refuses_is_one_line_with_its_reason(tmp_path, monkeypatch, capfd):
    """Should urdfdom refuse something the checks let through, its own message (captured from
    file descriptor 2) ends the one line, and nothing else reaches the console."""
    import pinocchio as pin

    def refuse(xml):
        os.write(2, b"Error:   something urdfdom alone checks\n         at line 1 in urdf_parser.cpp\n")
        raise ValueError("The XML stream does not contain a valid URDF model.")
    monkeypatch.setattr(pin, "buildModelFromXML", refuse)
    code, _, err = pm2e(capfd, "info", MODELS / "mechanism_I.urdf")
    assert code == 2 and err == [(f"pm2e: error: {MODELS / 'mechanism_I.urdf'}: Pinocchio cannot build the tree: "
                                  "The XML stream does not contain a valid URDF model. (urdfdom: something urdfdom "
                                  "alone checks)")]


def test_the_plugin_turns_a_broken_expectation_file_into_a_failing_test(pytester):
    """Not UTF-8, or nested too deeply: a failing item `model.urdf::expectation file`, and the
    model's other checks still run; never a collection error."""
    from support import plugin_args
    shutil.copy(MODELS / "mechanism_I.urdf", pytester.path / "a.urdf")
    (pytester.path / "a.expect.toml").write_bytes(b"\xff\xfe not text")
    shutil.copy(MODELS / "mechanism_I.urdf", pytester.path / "b.urdf")
    (pytester.path / "b.expect.toml").write_text("x = " + "[" * 20000 + "]" * 20000)
    result = pytester.runpytest(*plugin_args(), "a.urdf", "b.urdf")
    outcomes = result.parseoutcomes()
    assert outcomes.get("failed") == 2 and "error" not in outcomes and outcomes.get("passed", 0) > 50
    deep = "*b.urdf: expectation file: *b.expect.toml: not valid TOML here: its arrays or tables are nested too deeply*"
    result.stdout.fnmatch_lines(["*a.urdf: expectation file: *a.expect.toml: line 1: not UTF-8 text (byte 0xff)*",
                                 deep])


# ----------------------------------------------------------------------------- JSON and JUnit: always well formed


def _refuse_constant(name):
    raise AssertionError(f"{name} is not JSON (RFC 8259)")


@pytest.mark.parametrize("args", [
    ["stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-a", "--json", "--finite-differences"],
    ["stiffness", MODELS / "mechanism_III.urdf", "--pose", "III-a", "--json", "--frame", "measurement"],
    ["wrench", MODELS / "mechanism_IV.urdf", "--pose", "b1", "--relative-to", "b0", "--json"],
    ["check", MODELS / "mechanism_III.urdf", "--json"],
], ids=["stiffness", "PM2E stiffness", "wrench", "check"])
def test_json_output_is_strict_rfc_8259(args, capfd):
    code, out, _ = pm2e(capfd, *args)
    assert code == 0
    data = json.loads("\n".join(out), parse_constant=_refuse_constant)
    assert data


def test_check_json_has_no_non_finite_number_even_for_a_failing_model(tmp_path, capfd):
    m = _huge(tmp_path)
    (tmp_path / "m.expect.toml").write_text('[pose.I-a]\n"K[x,x]" = 1.0\n')
    code, out, _ = pm2e(capfd, "check", m, "--json")
    data = json.loads("\n".join(out), parse_constant=_refuse_constant)
    assert code == 1 and not data["ok"]
    (stiff,) = [c for c in data["models"][0]["checks"] if c["pose"] == "I-a" and c["check"] == "stiffness"]
    assert stiff["status"] == "fail" and "K[x,x] is inf" in stiff["detail"]


def test_text_output_never_shows_an_overflowed_matrix_as_numbers(tmp_path, capfd):
    """1e308 N/m used to print K as zeros (scaled by an infinite largest entry), status 0."""
    m = _huge(tmp_path)
    for command in (["stiffness", m, "--pose", "I-a"], ["stiffness", m, "--loading", "none"]):
        code, out, err = pm2e(capfd, *command)
        assert code == 2 and out == [] and len(err) == 1 and " is inf" in err[0], (command, out, err)


def test_an_overflowed_wrench_is_refused_by_name(tmp_path, capfd):
    """Springs of 1e308 N/m stretched 10 m from their rest length: the wrench overflows (and no
    numpy warning reaches the console: the command's stderr is the one line)."""
    m = model(tmp_path, text=MECH_I.replace('stiffness="114.2" rest="0.092"', 'stiffness="1e308" rest="-10"'))
    for args in (["wrench", m, "--pose", "I-a", "--json"], ["wrench", m, "--pose", "I-a"]):
        code, out, err = pm2e(capfd, *args)
        assert (code, out) == (2, []) and len(err) == 1, err
        assert re.match(rf"pm2e: error: {re.escape(str(m))}: wrench\[(rz|x|y)\]: is (-?inf|nan), not a finite "
                        r"number, so it is not printed \(the computation overflowed", err[0]), err[0]


def test_a_labelled_matrix_prints_inf_and_nan_as_such():
    import numpy as np

    from pm2e_pin.labelled import LabelledMatrix
    text = LabelledMatrix(np.array([[math.inf, 1.0], [math.nan, 2.0]]), ("x", "y"), ("x", "y")).to_text()
    assert text.splitlines()[1].split() == ["x", "inf", "1"] and text.splitlines()[2].split() == ["y", "nan", "2"]


def test_junit_reports_with_control_characters_are_well_formed_xml(tmp_path, capfd):
    """A model path, a pose name and an expectation key with characters XML 1.0 forbids (an
    ANSI escape, a bell, NUL; TOML writes them as escapes in its strings)."""
    folder = tmp_path / "dir\x1b[31m\x07"
    folder.mkdir()
    m = model(folder)
    (folder / "m.expect.toml").write_text('[pose."I-\\u001bz"]\nmobility = 3\n\n'
                                          '[pose.I-a]\n"K[x,\\u0007\\u0000]" = 1.0\n')
    report = tmp_path / "r.xml"
    code, _, err = pm2e(capfd, "check", m, "--junit-xml", report)
    assert code == 1 and err == []
    root = ET.parse(report).getroot()  # well formed: it parses
    text = ET.tostring(root, encoding="unicode")
    assert "dir\\x1b[31m\\x07" in text  # the model path, visibly escaped
    assert "I-\\x1bz" in text and "K[x,\\x07\\x00]" in text  # the pose name and the expectation key
    assert root.get("failures") == "2"


def test_a_killed_pipe_reader_is_not_a_traceback():
    out = subprocess.run(f"{' '.join(COMMAND)} info {MODELS / 'mechanism_I.urdf'} | head -1", shell=True,
                         capture_output=True, text=True, check=False)
    assert out.stdout.startswith("model: mechanism_I") and "Traceback" not in out.stderr


def test_an_unreachable_pose_is_refused_before_any_solve(mech_I, monkeypatch):
    """The reach bound comes first: not one Newton step for a pose 1e6 m away (the time it takes
    is measured in scripts/benchmark.py, refuse_far_pose)."""
    import pm2e_pin
    from pm2e_pin.kinematics import assembly
    from pm2e_pin.model.poses import Pose, parse_pose_text
    assembly.home_configuration(mech_I)  # assembled before the solver is taken away
    monkeypatch.setattr(assembly, "gauss_newton", lambda *a, **k: pytest.fail("the solver ran"))
    with pytest.raises(pm2e_pin.PoseError, match="unreachable: loop 'leg1' cannot close"):
        pm2e_pin.assemble(mech_I, Pose({"ee": parse_pose_text("x=1e6", True)}))


@pytest.mark.parametrize("name", ["mechanism_I.urdf", "griffis_duffy_3rpr.urdf", "griffis_duffy_6ups.urdf",
                                  "mechanism_II.urdf", "rrr_1dof.urdf", "mechanism_III.urdf", "mechanism_IV.urdf",
                                  "pm2e_five_legs.urdf", "ur10.pm2e.xml"])
def test_the_reach_bound_holds_at_every_named_pose(name):
    """No named pose of a bundled model is refused by the bound: it is an upper bound."""
    import pm2e_pin
    from pm2e_pin.kinematics.assembly import reach_problem
    mech = pm2e_pin.load_mechanism(MODELS / name)
    for pose in mech.poses:
        cfg = pm2e_pin.assemble(mech, pose)
        assert reach_problem(mech, cfg.q, cfg.ee) is None, pose
