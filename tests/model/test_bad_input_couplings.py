"""Bad input to the pm2e elements of joint couplings, tendon springs and locked joints
(``<pm2e:coupling>``, ``<pm2e:tendon>``, ``role="locked"``), in Mechanism I: each is one line
``pm2e: error: FILE: ELEMENT: PROBLEM``, exit status 2; a model that has them, well written, is the
elastic model's (none, exact), and the thesis's leg analysis refuses it by name."""
from __future__ import annotations

import pytest
from conftest import MODELS
from support import Case, assert_one_line

MECH_I = (MODELS / "mechanism_I.urdf").read_text()
GRIPPER = MODELS.parent / "tests" / "formats" / "mjcf" / "gripper_2f85.xml"
END = "</robot>"
LEG1_R1 = '<pm2e:joint name="leg1_r1" role="zero_stiffness" seed="-0.22"/>'
TERM = '<pm2e:term joint="leg1_p" coef="1"/>'


def model(tmp_path, old: str, new: str):
    assert old in MECH_I, old
    path = tmp_path / "m.urdf"
    path.write_text(MECH_I.replace(old, new, 1))
    return path


def added(id: str, element: str, line: str) -> Case:
    return Case("pm2e couplings", id, lambda t: ["info", model(t, END, element + END)], 2, line)


CASES = [
    added("a coupling without joint", '<pm2e:coupling name="c" polycoef="0 1"/>',
          r'm\.urdf: line \d+: <pm2e:coupling name="c">: missing attribute \'joint\'$'),
    added("a polycoef of six numbers", '<pm2e:coupling name="c" joint="leg1_r1" to="leg2_r1" polycoef="0 1 0 0 0 0"/>',
          r"<pm2e:coupling name=\"c\">: attribute polycoef='0 1 0 0 0 0' needs 1 to 5 numbers$"),
    added("a NaN polycoef", '<pm2e:coupling name="c" joint="leg1_r1" to="leg2_r1" polycoef="0 nan"/>',
          r"<pm2e:coupling name=\"c\">: attribute polycoef='0 nan' is not finite$"),
    added("a joint coupled to itself", '<pm2e:coupling name="c" joint="leg1_r1" to="leg1_r1" polycoef="0 1"/>',
          r"<pm2e:coupling name=\"c\">: joint 'leg1_r1' is coupled to itself$"),
    added("to_ref without to", '<pm2e:coupling name="c" joint="leg1_r1" polycoef="0" to_ref="1"/>',
          r"<pm2e:coupling name=\"c\">: to_ref= without to=$"),
    added("an unknown attribute of a coupling", '<pm2e:coupling name="c" joint="leg1_r1" polycoef="0" gain="1"/>',
          r"<pm2e:coupling name=\"c\">: unknown attribute 'gain'$"),
    added("two couplings of one name", '<pm2e:coupling name="c" joint="leg1_r1" polycoef="0"/>'
          '<pm2e:coupling name="c" joint="leg2_r1" polycoef="0"/>', r"coupling name\(s\) \['c'\] used twice$"),
    added("a tendon without terms", '<pm2e:tendon name="t" stiffness="10"/>',
          r"<pm2e:tendon name=\"t\">: a tendon needs at least one <pm2e:term joint=\.\.\. coef=\.\.\.>$"),
    added("a tendon of negative stiffness", f'<pm2e:tendon name="t" stiffness="-1">{TERM}</pm2e:tendon>',
          r"<pm2e:tendon name=\"t\">: stiffness=-1 must be positive$"),
    added("a tendon without stiffness", f'<pm2e:tendon name="t">{TERM}</pm2e:tendon>',
          r"<pm2e:tendon name=\"t\">: missing attribute 'stiffness'$"),
    added("a tendon's rest not finite", f'<pm2e:tendon name="t" stiffness="1" rest="inf">{TERM}</pm2e:tendon>',
          r"<pm2e:tendon name=\"t\">: attribute rest='inf' is not finite$"),
    added("a term of coef 0", '<pm2e:tendon name="t" stiffness="1"><pm2e:term joint="leg1_p" coef="0"/></pm2e:tendon>',
          r"<pm2e:term>: coef=0: the joint is not part of the tendon$"),
    added("a joint twice in a tendon", f'<pm2e:tendon name="t" stiffness="1">{TERM}{TERM}</pm2e:tendon>',
          r"<pm2e:term>: joint 'leg1_p' is given twice in tendon 't'$"),
    added("another element in a tendon", '<pm2e:tendon name="t" stiffness="1"><pm2e:joint name="x"/></pm2e:tendon>',
          r"<pm2e:joint name=\"x\">: inside line \d+: <pm2e:tendon name=\"t\">, which holds only <pm2e:term>$"),
    added("a term outside a tendon", TERM, r"<pm2e:term>: unknown element <pm2e:term>$"),
    Case("pm2e couplings", "a locked joint with a stiffness", lambda t: ["info", model(
        t, LEG1_R1, '<pm2e:joint name="leg1_r1" role="locked" stiffness="10"/>')], 2,
         r"<pm2e:joint name=\"leg1_r1\">: a locked joint takes no stiffness or rest value$"),
    # ------------------------------------------------------------------ well written: the elastic model's
    Case("pm2e couplings", "a tendon spring in the thesis's loading", lambda t: ["stiffness", model(
        t, END, f'<pm2e:tendon name="t" stiffness="1">{TERM}</pm2e:tendon>' + END), "--pose", "I-a",
        "--loading", "thesis"], 2, r"m\.urdf: loading thesis: needs the mechanism as legs from body to body "
        r"\(Ch\. 2\), which this one is not: a tendon spring ties its joints \('t'\); the elastic model's "
        r"loadings \(none, exact\) analyse any topology$"),
    Case("pm2e couplings", "--lock of an unknown joint", lambda t: ["info", MODELS / "mechanism_I.urdf", "--lock",
         "nosuch"], 2, r"mechanism_I\.urdf: --lock: joint 'nosuch' is not a joint of the URDF$"),
    Case("pm2e couplings", "--ee-link naming one link twice", lambda t: ["info", GRIPPER, "--ee-link",
         "right_pad,right_pad"], 2, r"^pm2e: error: --ee-link: 'right_pad,right_pad': give one link, or two "
         r"different links \(a PM2E\)$"),
    Case("pm2e couplings", "--ee-link of three links", lambda t: ["info", GRIPPER, "--ee-link", "a,b,c"], 2,
         r"^pm2e: error: --ee-link: 'a,b,c': give one link, or two different links \(a PM2E\)$"),
    Case("pm2e couplings", "a joint locked and given a stiffness", lambda t: ["info", MODELS / "mechanism_I.urdf",
         "--lock", "leg1_p", "--joint-stiffness", "leg1_p=5"], 2, r"--lock: joint 'leg1_p' is also given by "
         r"--joint-stiffness$"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)


def test_export_writes_couplings_and_tendon_springs_back(tmp_path):
    """pm2e export (which does not analyse) takes them and writes the same elements; exporting the export
    changes nothing."""
    from support import run

    from pm2e_pin.model.extension_xml import read_extension
    from pm2e_pin.model.urdf import read_xml
    elements = ('<pm2e:coupling name="c" joint="leg1_r1" to="leg2_r1" polycoef="0.1 2 -0.5" joint_ref="0.3" '
                f'to_ref="-0.2"/><pm2e:tendon name="t" stiffness="12.5" rest="0.02">{TERM}'
                '<pm2e:term joint="leg2_p" coef="-0.5"/></pm2e:tendon><pm2e:tendon name="servo" stiffness="3">'
                f'{TERM}</pm2e:tendon>')
    source = model(tmp_path, END, elements + END)
    run("export", source, "-o", tmp_path / "out.urdf")
    run("export", tmp_path / "out.urdf", "-o", tmp_path / "again.urdf")

    def read(path):
        ext = read_extension(read_xml(path).getroot(), str(path))
        return [(c.name, c.joint, c.to, c.polycoef, c.joint_ref, c.to_ref) for c in ext.couplings], \
            [(t.name, t.terms, t.stiffness, t.rest) for t in ext.tendons]
    assert read(tmp_path / "out.urdf") == read(source) == read(tmp_path / "again.urdf")
    assert read(source)[0] == [("c", "leg1_r1", "leg2_r1", (0.1, 2.0, -0.5), 0.3, -0.2)]
