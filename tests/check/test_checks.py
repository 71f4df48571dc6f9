"""``pm2e check``: the bundled models pass, changed and corrupt models fail with clear lines."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import MODELS, ROOT
from support import copy_model, set_joint_stiffness

import pm2e_pin
from pm2e_pin import cli
from pm2e_pin.check.checks import check_model, expectation_path
from pm2e_pin.check.summary import summary_lines
from pm2e_pin.check.pose_analysis import POSE_CHECKS
from pm2e_pin.check.expectations import read_expectations
from pm2e_pin.kinematics.jacobians import chain_length, chain_screws, condition_number
from pm2e_pin.model.extension import NS

BUNDLED = sorted(MODELS.glob("*.urdf")) + sorted(MODELS.glob("*.pm2e.xml"))


def pm2e_check(capsys, *args):
    """``pm2e check ARGS`` in this process: (exit status, stdout lines)."""
    code = cli.main(["check", *map(str, args)])
    return code, capsys.readouterr().out.splitlines()


def add_pose(model, name, xyz):
    text = model.read_text().replace(
        "</robot>", f'  <pm2e:pose name="{name}"><pm2e:ee name="ee" xyz="{xyz}" rpy="0 0 0"/></pm2e:pose>\n</robot>')
    model.write_text(text)


# ----------------------------------------------------------------------------- acceptance


def test_check_passes_on_every_bundled_model_with_its_expectation_file():
    assert BUNDLED and expectation_path(MODELS / "mechanism_I.urdf").is_file()
    out = subprocess.run([sys.executable, "-m", "pm2e_pin", "check", *[str(m.relative_to(ROOT)) for m in BUNDLED]],
                         capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert not [line for line in lines if line.startswith("FAIL")]
    for m in BUNDLED:  # one line per model and pose, and every expectation of the file was compared
        mech = pm2e_pin.load_mechanism(m)
        rel = str(m.relative_to(ROOT))
        assert sum(line.startswith(f"ok    {rel}: pose ") for line in lines) == len(mech.poses)
        if expectation_path(m).is_file():
            n = sum(len(p.expectations) for p in read_expectations(expectation_path(m)).poses.values())
            assert any(line.startswith(f"ok    {rel}: expectation file:") and f": {n} expectations" in line
                       for line in lines)


def test_a_changed_spring_stiffness_fails_its_expectation_and_update_then_expect_passes(tmp_path, capsys):
    model = copy_model(tmp_path)
    set_joint_stiffness(model, "leg2_p", 1.05)
    mech = pm2e_pin.load_mechanism(model)
    actual = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-a")).K["y", "y"]
    (signed,) = [e for e in read_expectations(expectation_path(model)).for_pose("I-a").expectations
                 if e.quantity.key == "K[y,y]"]
    code, lines = pm2e_check(capsys, model)
    assert code == 1
    (line,) = [x for x in lines if x.startswith(f"FAIL  {model}: pose 'I-a': K[y,y]: ")]
    assert (f"expected {signed.value:.10g} N/m, actual {actual:.10g} N/m, "
            f"tolerance {signed.tolerance(signed.value):.3g} N/m") in line
    assert abs(actual - signed.value) > signed.tolerance(signed.value)

    new = tmp_path / "signed.expect.toml"
    code, lines = pm2e_check(capsys, model, "--update", "--expect", new)
    assert code == 0 and f"wrote {new}" in lines
    code, lines = pm2e_check(capsys, model, "--expect", new)
    assert code == 0 and not [x for x in lines if x.startswith("FAIL")]
    (updated,) = [e for e in read_expectations(new).for_pose("I-a").expectations if e.quantity.key == "K[y,y]"]
    assert updated.problem(actual) is None


def test_corrupt_models_fail_with_one_line_each_and_the_other_models_are_still_checked(tmp_path, capsys):
    not_xml = tmp_path / "not_xml.urdf"
    not_xml.write_text("<robot><link name='base'>")
    missing = copy_model(tmp_path, with_expectations=False, folder="missing")
    missing.write_text(missing.read_text().replace('to="platform_a1"', 'to="platform_nowhere"'))
    unreachable = copy_model(tmp_path, with_expectations=False, folder="unreachable")
    add_pose(unreachable, "far", "0.9 0.1 0")
    good = copy_model(tmp_path, "griffis_duffy_3rpr", folder="good")
    code, lines = pm2e_check(capsys, not_xml, missing, unreachable, good)
    assert code == 1
    failures = [x for x in lines if x.startswith("FAIL")]
    assert len(failures) == 3, failures
    assert failures[0].startswith(f"FAIL  {not_xml}: line ") and "not well-formed XML" in failures[0]
    assert failures[1].startswith(f"FAIL  {missing}: line ") and "'platform_nowhere' is not a link" in failures[1]
    assert failures[2].startswith(f"FAIL  {unreachable}: pose 'far': assembly: unreachable: ")
    # the unreachable pose's model is checked at its other poses, and the good model in full
    mech = pm2e_pin.load_mechanism(unreachable)
    assert sum(x.startswith(f"ok    {unreachable}: pose ") for x in lines) == len(mech.poses) - 1
    assert any(x.startswith(f"ok    {good}: pose 'GD': ") for x in lines)
    assert check_model(good).ok


def test_a_singular_pose_fails_unless_the_expectation_file_says_it_is_singular(tmp_path, capsys):
    sidecar = tmp_path / "ur10.pm2e.xml"  # the UR10 of example-robot-data, found from anywhere
    shutil.copy(MODELS / "ur10.pm2e.xml", sidecar)
    (stiff,) = [o for o in check_model(sidecar).outcomes if o.status == "fail"]
    assert (stiff.pose, stiff.check) == ("wrist-singular", "stiffness") and "condition number" in stiff.detail
    code, lines = pm2e_check(capsys, sidecar, "--update")
    assert code == 0 and f"wrote {tmp_path / 'ur10.pm2e.expect.toml'}" in lines
    (singular,) = read_expectations(expectation_path(sidecar)).for_pose("wrist-singular").expectations
    assert (singular.quantity.key, singular.value) == ("singular", True)
    report = check_model(sidecar)
    assert report.ok and {o.check: o.status for o in report.outcomes if o.pose == "wrist-singular"} == {
        "assembly": "pass", "mobility analysis": "pass", "stiffness": "pass", "unloaded K": "skip", "singular": "pass"}
    expectation_path(sidecar).write_text("[pose.ready]\nsingular = true\n")  # but 'ready' is regular
    failing = {(o.pose, o.check) for o in check_model(sidecar).outcomes if o.status == "fail"}
    assert failing == {("ready", "singular"), ("wrist-singular", "stiffness")}


def test_near_singular_poses_are_flagged_with_the_condition_number(tmp_path):
    model = copy_model(tmp_path, with_expectations=False)
    mech = pm2e_pin.load_mechanism(model)
    worst = {}
    for pose in mech.poses:
        cfg = pm2e_pin.assemble(mech, pose)
        worst[pose] = max(condition_number(mech, chain_screws(mech, cfg, c).twists, chain_length(cfg, c))
                          for c in mech.chains)
    threshold = float(np.median(list(worst.values())))
    expectation_path(model).write_text(f"near_singular = {threshold!r}\n[pose.I-a]\nmobility = 3\n")  # one
    # expectation: a file without any fails (test_bad_input)
    report = check_model(model)
    flagged = {o.pose: o.warning for o in report.outcomes if o.warning}
    assert report.ok and set(flagged) == {p for p, c in worst.items() if c > threshold} != set()
    for pose, warning in flagged.items():
        assert f"condition number {worst[pose]:.3g}" in warning
    assert any(line.startswith("warn  ") and "near-singular: chain" in line for line in summary_lines(report))


def test_loop_residual_above_the_tolerance_fails_the_assembly(tmp_path):
    model = copy_model(tmp_path, with_expectations=False)
    expectation_path(model).write_text("residual_tol = 1e-30\n[pose.I-a]\nmobility = 3\n")
    mech = pm2e_pin.load_mechanism(model)
    above = {p for p in mech.poses if max(pm2e_pin.assemble(mech, p).residual,
                                          pm2e_pin.assemble(mech, p).residual_rotation) > 1e-30}
    failed = {o.pose for o in check_model(model).outcomes if o.status == "fail"}
    assert above and failed == above


def test_block_quantities_and_deflection_agree_with_K(tmp_path):
    model = copy_model(tmp_path, with_expectations=False)
    signed = tmp_path / "signed.expect.toml"
    signed.write_text("[pose.I-a]\nload = { y = -1.0, rz = 0.01 }\n")  # --update keeps the load and adds values
    assert check_model(model, signed, update=True).ok
    entries = {e.quantity.key: e.value for e in read_expectations(signed).for_pose("I-a").expectations}
    mech = pm2e_pin.load_mechanism(model)
    K = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-a")).K
    assert K["x", "y"] == pytest.approx(0.0, abs=1e-9)  # so the translational block is diagonal
    assert entries["min_translational_stiffness"] == pytest.approx(min(K["x", "x"], K["y", "y"]), rel=1e-9)
    assert entries["eigenvalues[rotation]"] == pytest.approx((K["rz", "rz"],), rel=1e-9)
    d = np.array([entries[f"deflection[{a}]"] for a in K.rows])
    assert K.values @ d == pytest.approx([0.01, 0.0, -1.0], abs=1e-9)  # K dx = the load
    assert entries["mobility"] == 3 and entries["overconstraint"] == 0


def test_a_model_kind_the_analysis_does_not_cover_gets_one_line_per_problem_not_a_crash(tmp_path):
    two = tmp_path / "two_ee.urdf"
    two.write_text(TWO_END_EFFECTORS)
    report = check_model(two)
    assert report.outcomes[0].check == "model" and report.outcomes[0].status == "pass"
    lines = summary_lines(report)
    for o in report.outcomes:
        assert "\n" not in o.line and "internal error" not in o.line
    failing = [line for line in lines if line.startswith("FAIL")]
    # the same problem at both poses is one line naming them
    assert all(f"{two}: poses 'p1', 'p2': " in line for line in failing)
    assert len(failing) == len({(o.check, o.detail) for o in report.outcomes if o.status == "fail"})


def test_problems_in_the_expectation_file_are_checks_that_fail(tmp_path, capsys):
    model = copy_model(tmp_path, with_expectations=False)
    expectation_path(model).write_text('[pose.I-a]\n"K[q,x]" = 1.0\n"deflection[x]" = 0.0\n[pose.I-zz]\nmobility = 3\n')
    code, lines = pm2e_check(capsys, model)
    assert code == 1
    failing = [x for x in lines if x.startswith("FAIL")]
    assert failing[0].startswith(f"FAIL  {model}: expectation file: ") and "pose(s) I-zz are not named poses" in \
        failing[0]
    assert f"FAIL  {model}: pose 'I-a': K[q,x]: unknown axis 'q' (axes: rz x y)" in failing
    assert any(x.startswith(f"FAIL  {model}: pose 'I-a': deflection[x]: a deflection needs a load") for x in failing)
    bad_toml = copy_model(tmp_path, with_expectations=False, folder="bad")
    expectation_path(bad_toml).write_text("[pose\n")
    code, lines = pm2e_check(capsys, bad_toml)
    assert code == 1 and any(x.startswith(f"FAIL  {bad_toml}: expectation file: ") and "not valid TOML" in x
                             for x in lines)
    assert any(x.startswith(f"ok    {bad_toml}: pose 'I-a': ") for x in lines)  # the model is still checked
    code, _ = pm2e_check(capsys, bad_toml, "--update")
    assert code == 1 and expectation_path(bad_toml).read_text() == "[pose\n"  # never overwritten
    code, lines = pm2e_check(capsys, model, "--update", "--expect", tmp_path / "no such folder" / "x.toml")
    assert code == 1 and any(x.startswith(f"FAIL  {model}: expectation file: ")
                             and "cannot write the expectation file" in x for x in lines)


def test_an_unloaded_K_that_is_not_symmetric_fails(tmp_path, monkeypatch):
    import pm2e_pin.check.pose_analysis as check

    def skewed(mech, cfg, options):
        result = pm2e_pin.stiffness(mech, cfg, options)
        if options.loading != "none":
            return result
        K = result.K.values.copy()
        K[0, 1] += 1.0
        return type("R", (), {"K": type(result.K)(K, result.K.rows, result.K.cols)})
    monkeypatch.setattr(check, "stiffness", skewed)
    report = check_model(copy_model(tmp_path, with_expectations=False))
    failed = [o for o in report.outcomes if o.status == "fail"]
    assert failed and all(o.check == "unloaded K" and "not symmetric" in o.detail for o in failed)


def test_json_output_has_every_check(tmp_path, capsys):
    model = copy_model(tmp_path)
    code = cli.main(["check", str(model), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["ok"] is True
    (m,) = data["models"]
    assert m["model"] == str(model) and m["expectation_file"] == str(expectation_path(model))
    assert len(m["checks"]) == len(check_model(model).outcomes)
    kxx = next(c for c in m["checks"] if c["pose"] == "I-a" and c["check"] == "K[x,x]")
    assert kxx["status"] == "pass" and kxx["values"]["unit"] == "N/m"
    assert abs(kxx["values"]["actual"] - kxx["values"]["expected"]) <= kxx["values"]["tolerance"]
    assert {c["check"] for c in m["checks"] if c["pose"] == "I-a"} >= set(POSE_CHECKS)


def test_expect_names_the_file_of_one_model_only(capsys):
    code = cli.main(["check", str(BUNDLED[0]), str(BUNDLED[1]), "--expect", "x.toml"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("pm2e: error: --expect: ")


TWO_LEGS = """
  <link name="{e}"/><link name="{e}_a"/><link name="{e}_l1"/><link name="{e}_l2"/><link name="{e}_tip"/>
  <joint name="{e}_free" type="floating"><parent link="base"/><child link="{e}"/></joint>
  <joint name="{e}_a_fixed" type="fixed"><parent link="{e}"/><child link="{e}_a"/></joint>
  <joint name="{e}_r1" type="revolute"><parent link="base"/><child link="{e}_l1"/><axis xyz="0 0 1"/>
    <limit lower="-7" upper="7" effort="1" velocity="1"/></joint>
  <joint name="{e}_p" type="prismatic"><parent link="{e}_l1"/><child link="{e}_l2"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <joint name="{e}_r2" type="revolute"><parent link="{e}_l2"/><child link="{e}_tip"/><axis xyz="0 0 1"/>
    <limit lower="-7" upper="7" effort="1" velocity="1"/></joint>
  <pm2e:end_effector name="{e}" link="{e}"/>
  <pm2e:loop name="{e}_leg" type="planar" link="{e}_tip" to="{e}_a"/>
  <pm2e:joint name="{e}_r1" role="zero_stiffness" seed="{seed}"/>
  <pm2e:joint name="{e}_p" role="passive_compliant" stiffness="100" rest="0.05" seed="0.3"/>
  <pm2e:joint name="{e}_r2" role="zero_stiffness" seed="-{seed}"/>"""
#: two end-effectors, each on a leg of its own: a model kind beyond a single-EE analysis
TWO_END_EFFECTORS = f"""<?xml version="1.0"?>
<robot name="two_ee" xmlns:pm2e="{NS}">
  <link name="base"/>{TWO_LEGS.format(e="e1", seed=0.0)}{TWO_LEGS.format(e="e2", seed=1.5708)}
  <pm2e:mechanism planar="true"/>
  <pm2e:pose name="p1"><pm2e:ee name="e1" xyz="0.3 0 0"/><pm2e:ee name="e2" xyz="0 0.3 0"/></pm2e:pose>
  <pm2e:pose name="p2"><pm2e:ee name="e1" xyz="0.35 0 0"/><pm2e:ee name="e2" xyz="0 0.35 0"/></pm2e:pose>
</robot>
"""


def test_a_pm2e_is_checked_with_its_own_stiffness_analysis_and_labels(tmp_path):
    model = copy_model(tmp_path, "mechanism_III", with_expectations=False)
    report = check_model(model, update=True)
    assert report.ok and report.written == str(expectation_path(model))
    mech = pm2e_pin.load_mechanism(model)
    ef = read_expectations(expectation_path(model))
    assert set(ef.poses) == set(mech.poses)
    keys = {e.quantity.key for e in ef.for_pose(next(iter(mech.poses))).expectations}
    assert {"K[e1.x,e2.x]", "wrench[e2.rz]", "min_translational_stiffness", "mobility"} <= keys
    assert all(e.value == 6 for p in ef.poses for e in ef.for_pose(p).expectations if e.quantity.key == "mobility")
    assert not [o for o in report.outcomes if o.status == "skip"]
    assert check_model(model).ok


def test_a_deflection_where_K_is_singular_is_a_failing_check_and_is_not_signed_off(tmp_path):
    model = copy_model(tmp_path, with_expectations=False)
    mech = pm2e_pin.load_mechanism(model)
    K = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-a"), "none").K.values
    assert np.linalg.matrix_rank(K) < 3  # the unloaded K of Mechanism I at I-a is singular
    expectation_path(model).write_text('[pose.I-a]\nloading = "none"\nload = { y = -1.0 }\n"deflection[y]" = 0.0\n')
    (o,) = [o for o in check_model(model).outcomes if o.check == "deflection[y]"]
    assert o.status == "fail" and o.detail.startswith("no unique deflection: K is singular")
    signed = tmp_path / "signed.expect.toml"
    signed.write_text('[pose.I-a]\nloading = "none"\nload = { y = -1.0 }\n')
    assert check_model(model, signed, update=True).ok
    keys = {e.quantity.key for e in read_expectations(signed).for_pose("I-a").expectations}
    assert "K[y,y]" in keys and not any(k.startswith("deflection") for k in keys)
