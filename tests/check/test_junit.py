"""``pm2e check --junit-xml``: JUnit XML with one test case per model x pose x check."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from support import copy_model, set_joint_stiffness

import pm2e_pin
from pm2e_pin import cli
from pm2e_pin.check.checks import check_model, expectation_path
from pm2e_pin.check.pose_analysis import POSE_CHECKS
from pm2e_pin.check.expectations import read_expectations


def expected_names(model) -> list[str]:
    """Every check of a model: the model, its expectation file, the pose checks, the expectations."""
    mech = pm2e_pin.load_mechanism(model)
    ef = read_expectations(expectation_path(model))
    names = ["model", "expectation file"] + [f"{p}::{c}" for p in mech.poses for c in POSE_CHECKS]
    return names + [f"{p}::{e.quantity.key}" for p, pe in ef.poses.items() for e in pe.expectations]


def test_junit_xml_has_one_test_case_per_model_pose_and_expectation(tmp_path, capsys):
    good = copy_model(tmp_path, folder="good")
    stiffer = copy_model(tmp_path, folder="stiffer")
    set_joint_stiffness(stiffer, "leg2_p", 1.05)
    corrupt = tmp_path / "corrupt.urdf"
    corrupt.write_text("not XML at all")
    out = tmp_path / "report.xml"
    assert cli.main(["check", str(good), str(stiffer), str(corrupt), "--junit-xml", str(out)]) == 1
    capsys.readouterr()

    root = ET.parse(out).getroot()
    assert root.tag == "testsuites"
    suites = {s.get("name"): s for s in root.findall("testsuite")}
    assert list(suites) == [str(good), str(stiffer), str(corrupt)]
    total = 0
    for model in (good, stiffer):
        suite = suites[str(model)]
        cases = suite.findall("testcase")
        assert sorted(c.get("name") for c in cases) == sorted(expected_names(model))  # each once
        assert all(c.get("classname") == str(model) for c in cases)
        times = [float(c.get("time")) for c in cases]  # each check's seconds; the suite's is their sum
        assert all(math.isfinite(t) and t >= 0 for t in times) and sum(times) > 0
        assert abs(float(suite.get("time")) - sum(times)) <= 1e-6 * len(times)  # each printed to 1e-6 s
        failures = [c.find("failure") for c in cases if c.find("failure") is not None]
        failing = [o for o in check_model(model).outcomes if o.status == "fail"]
        assert [f.get("message") for f in failures] == [o.line for o in failing]
        assert suite.get("tests") == str(len(cases)) and suite.get("failures") == str(len(failures))
        assert suite.get("errors") == "0" and suite.get("skipped") == "0"
        total += len(cases)
    assert suites[str(good)].get("failures") == "0" and int(suites[str(stiffer)].get("failures")) > 0
    assert all(f.get("message").startswith(f"{stiffer}: pose '") for f in
               suites[str(stiffer)].iter("failure"))
    (case,) = suites[str(corrupt)].findall("testcase")
    assert case.get("name") == "model" and "not well-formed XML" in case.find("failure").get("message")
    assert root.get("tests") == str(total + 1)
    assert int(root.get("failures")) == int(suites[str(stiffer)].get("failures")) + 1


def test_checks_that_were_not_run_are_skipped_test_cases(tmp_path, capsys):
    model = copy_model(tmp_path, with_expectations=False)
    model.write_text(model.read_text().replace(
        "</robot>", '<pm2e:pose name="far"><pm2e:ee name="ee" xyz="0.9 0.1 0"/></pm2e:pose></robot>'))
    out = tmp_path / "report.xml"
    assert cli.main(["check", str(model), "--junit-xml", str(out)]) == 1
    capsys.readouterr()
    cases = {c.get("name"): c for c in ET.parse(out).getroot().iter("testcase")}
    assert cases["far::assembly"].find("failure") is not None
    for check in ("mobility analysis", "stiffness", "unloaded K"):
        assert cases[f"far::{check}"].find("skipped") is not None
