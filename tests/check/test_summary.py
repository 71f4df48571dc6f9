"""What ``pm2e check`` prints of its reports (pm2e_pin.check.summary): a line per pose and one for the
model, one line naming every pose with the same failure, the totals, and JSON of plain values only
(a number that is not finite as null), from a small expectation file written in tmp_path with values
the package computes."""
from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np

import pm2e_pin
from conftest import MODELS
from pm2e_pin.check.checks import check_model
from pm2e_pin.check.outcome import FAIL, PASS, SKIP, ModelReport
from pm2e_pin.kinematics.jacobians import mobility
from pm2e_pin.check.summary import json_safe, report_json, summary_lines, totals_line


def model_with_expectations(tmp_path, kxx_factor: float):
    """rrr_1dof with K[x,x] at 'home' expected at ``kxx_factor`` times the computed value, and the
    same wrong mobility at 'low' and 'high'."""
    model = tmp_path / "rrr_1dof.urdf"
    shutil.copy(MODELS / "rrr_1dof.urdf", model)
    mech = pm2e_pin.load_mechanism(model)
    kxx = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "home")).K["x", "x"]
    (tmp_path / "rrr_1dof.expect.toml").write_text(
        f'rtol = 1e-6\n\n[pose.home]\n"K[x,x]" = {kxx * kxx_factor!r}\n\n'
        "[pose.low]\nmobility = 2\n\n[pose.high]\nmobility = 2\n")
    return model, kxx


def test_a_passing_model_has_a_line_per_pose_and_the_totals(tmp_path):
    model, _ = model_with_expectations(tmp_path, 1.0)
    r = check_model(model, label="rrr")
    lines = summary_lines(r)
    assert lines[0].startswith("ok    rrr: rrr_1dof: spatial")
    home = [line for line in lines if "pose 'home'" in line]
    assert len(home) == 1 and home[0].startswith("ok    ") and home[0].endswith("1 expectation met")
    low = [line for line in lines if line.startswith("FAIL")]
    mech = pm2e_pin.load_mechanism(model)
    dof = mobility(mech, pm2e_pin.assemble(mech, "low")).dof
    assert dof != 2 and low == [f"FAIL  rrr: poses 'low', 'high': mobility: expected 2, actual {dof}"]
    n = {s: sum(o.status == s for o in r.outcomes) for s in (PASS, FAIL, SKIP)}
    assert n[FAIL] == 2
    assert totals_line([r]) == (f"pm2e check: 1 model(s), 1 failing; {n[PASS]} checks passed, 2 failed, "
                                f"{n[SKIP]} not checked")


def test_a_wrong_value_is_a_line_of_its_own_and_the_json_has_every_check(tmp_path):
    model, kxx = model_with_expectations(tmp_path, 1.01)
    r = check_model(model, label="rrr")
    fails = [line for line in summary_lines(r) if line.startswith("FAIL")]
    assert len(fails) == 2 and fails[0].startswith("FAIL  rrr: pose 'home': K[x,x]: expected ")
    shown = re.search(r"expected (\S+) N/m, actual (\S+) N/m", fails[0])
    assert math.isclose(float(shown[1]), 1.01 * kxx, rel_tol=1e-9) and math.isclose(float(shown[2]), kxx, rel_tol=1e-9)
    doc = json.loads(json.dumps(json_safe(report_json([r])), allow_nan=False))
    assert doc["ok"] is False and len(doc["models"]) == 1
    m = doc["models"][0]
    assert m["model"] == "rrr" and m["ok"] is False and m["expectation_file"].endswith("rrr_1dof.expect.toml")
    assert len(m["checks"]) == len(r.outcomes) and all("model" not in c for c in m["checks"])
    (entry,) = [c for c in m["checks"] if c["pose"] == "home" and c["check"] == "K[x,x]"]
    assert entry["status"] == FAIL and entry["values"]["unit"] == "N/m"
    assert math.isclose(entry["values"]["actual"], kxx, rel_tol=1e-12)
    assert math.isclose(entry["values"]["expected"], 1.01 * kxx, rel_tol=1e-12)


def test_json_safe_gives_plain_values_and_null_for_what_is_not_finite():
    v = json_safe({"a": np.float64(np.nan), "b": [np.int64(3), np.inf, np.bool_(True)], "c": (1.5, "x")})
    assert v == {"a": None, "b": [3, None, True], "c": [1.5, "x"]}
    assert type(v["b"][0]) is int and type(v["b"][2]) is bool
    json.dumps(v, allow_nan=False)


def test_a_report_without_outcomes_and_several_reports_total_up():
    a, b = ModelReport("a.urdf"), ModelReport("b.urdf")
    a.add(None, "model", PASS, "loaded")
    b.add(None, "model", FAIL, "cannot read")
    b.add("p", "stiffness", SKIP, "no assembly")
    assert summary_lines(b) == ["FAIL  b.urdf: cannot read", "ok    b.urdf: pose 'p': stiffness not checked; "
                                "no expectations"]
    assert totals_line([a, b]) == "pm2e check: 2 model(s), 1 failing; 1 checks passed, 1 failed, 1 not checked"
    assert report_json([a, b])["ok"] is False and report_json([a])["ok"] is True
