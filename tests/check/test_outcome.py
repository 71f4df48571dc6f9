"""The outcome of one check and a model's report (pm2e_pin.check.outcome): the names and lines every
output is made from, and an error as one line without what the line already names."""
from __future__ import annotations

import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.check.outcome import FAIL, PASS, SKIP, ModelReport, Outcome, one_line, problem_text


def test_names_and_lines_of_the_model_and_of_a_pose():
    model = Outcome("m.urdf", None, "model", PASS, "3 DoF")
    pose = Outcome("m.urdf", "I-a", "K[x,x]", FAIL, "differs")
    assert model.name == "model" and model.line == "m.urdf: 3 DoF"
    assert pose.name == "I-a::K[x,x]" and pose.line == "m.urdf: pose 'I-a': K[x,x]: differs"
    # control characters of a file or pose name are shown escaped: the line stays one line
    odd = Outcome("m\nx\t.urdf", "a\nb", "stiffness", PASS, "K  (thesis)")
    assert odd.line == "m\\nx\\t.urdf: pose 'a\\nb': stiffness: K  (thesis)"


def test_a_report_fails_only_with_a_failing_check():
    r = ModelReport("m.urdf")
    assert r.ok
    r.add(None, "model", PASS, "loaded")
    r.add("I-a", "stiffness", SKIP, "not asked")
    assert r.ok and all(o.model == "m.urdf" for o in r.outcomes)
    r.add("I-a", "K[x,x]", FAIL, "differs")
    assert not r.ok and r.outcomes[-1].name == "I-a::K[x,x]"


def test_a_pose_error_is_one_line_without_the_model_file_or_the_pose(mech_I):
    far = pin.SE3(pin.SE3.Identity().rotation, pm2e_pin.assemble(mech_I, "I-a").ee["ee"].translation + [5.0, 0, 0])
    with pytest.raises(pm2e_pin.PoseError) as exc:
        pm2e_pin.assemble(mech_I, pm2e_pin.Pose({"ee": far}))
    e = exc.value
    model = str(model_path("mechanism_I.urdf"))
    text = problem_text(e, model)
    assert model not in text and "\n" not in text and text.endswith(one_line(e.problem))
    assert problem_text(e, "other.urdf").startswith(str(e.file))  # another file than the model's is named


def test_the_pose_named_by_the_outcome_is_left_out():
    e = pm2e_pin.PoseError("m.urdf", "pose 'I-a'", "unreachable:\n  too far")
    assert problem_text(e, "m.urdf", "I-a") == "unreachable: too far"
    assert problem_text(e, "m.urdf", "I-b") == "pose 'I-a': unreachable: too far"


def test_an_exception_that_is_not_the_packages_is_an_internal_error_to_report():
    text = problem_text(ZeroDivisionError("float division\nby zero"), "m.urdf")
    assert text == "internal error (ZeroDivisionError: float division by zero); please report it"
