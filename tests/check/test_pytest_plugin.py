"""The pytest plugin: model files with an expectation file beside them are collected as tests."""
from __future__ import annotations

import shutil

import yourdfpy  # noqa: F401 - imported before pytester snapshots sys.modules: pytester drops the modules a
from conftest import MODELS, ROOT
from support import plugin_args, set_joint_stiffness

#                 test imported, and trimesh's nanobind extension (via yourdfpy) aborts if imported twice
import pm2e_pin
from pm2e_pin.check.checks import check_model
from pm2e_pin.check.expectations import tomllib

pytest_plugins = ["pytester"]
EXAMPLE = ROOT / "examples" / "ci" / "mechanism_I.expect.toml"


def place(folder, model="mechanism_I", expectations=EXAMPLE):
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(MODELS / f"{model}.urdf", folder / f"{model}.urdf")
    if expectations is not None:
        shutil.copy(expectations, folder / f"{model}.expect.toml")
    return folder / f"{model}.urdf"


def counts(*reports) -> dict:
    return {kind: sum(o.status == status for r in reports for o in r.outcomes)
            for kind, status in (("passed", "pass"), ("failed", "fail"), ("skipped", "skip"))}


def test_the_plugin_collects_and_runs_the_example_expectation_file(pytester):
    good = place(pytester.path)
    stiffer = place(pytester.path / "stiffer")
    set_joint_stiffness(stiffer, "leg2_p", 1.05)
    reports = [check_model(good, label="mechanism_I.urdf"), check_model(stiffer, label="stiffer/mechanism_I.urdf")]
    assert reports[0].ok and not reports[1].ok
    result = pytester.runpytest(*plugin_args(), "-rf")
    result.assert_outcomes(**counts(*reports))
    out = result.stdout.str()
    assert "mechanism_I.urdf::I-a::K[x,x] PASSED" in pytester.runpytest(*plugin_args(), "-v").stdout.str()
    for o in reports[1].outcomes:
        if o.status == "fail":  # the failure reads like the CLI's line, under the item's node id
            assert f"FAILED stiffer/mechanism_I.urdf::{o.name}" in out and o.line in out


def test_only_model_files_with_expectations_are_collected_once_and_testpaths_still_rule(pytester):
    pytester.makepyprojecttoml('[tool.pytest.ini_options]\ntestpaths = ["tests"]\n')
    pytester.mkdir("tests")
    (pytester.path / "tests" / "test_a.py").write_text("def test_a():\n    pass\n")
    model = place(pytester.path / "models")
    place(pytester.path / "models", "griffis_duffy_3rpr", expectations=None)  # no expectation file
    n = counts(check_model(model))["passed"]
    args = plugin_args()
    pytester.runpytest(*args).assert_outcomes(passed=1)  # testpaths: the model is not collected
    pytester.runpytest(*args, "models").assert_outcomes(passed=n)
    pytester.runpytest(*args, ".").assert_outcomes(passed=n + 1)
    pytester.runpytest(*args, "tests", "models", "models/mechanism_I.urdf").assert_outcomes(passed=n + 1)
    pytester.runpytest("-p", "no:pm2e", "models").assert_outcomes()  # the plugin can be turned off


def test_fixtures_give_the_model_and_the_assembled_pose(pytester):
    place(pytester.path, expectations=None)
    pytester.makeini("[pytest]\n")
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    kxx = pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, "I-a")).K["x", "x"]
    pytester.makepyfile(test_custom=f"""
import pm2e_pin

def test_stiff_enough(pm2e_model, pm2e_pose):
    mech = pm2e_model("mechanism_I.urdf")             # relative to the rootdir
    assert mech is pm2e_model("mechanism_I.urdf")      # loaded once
    cfg = pm2e_pose(mech, "I-a")
    assert cfg is pm2e_pose("mechanism_I.urdf", "I-a") and cfg.pose_name == "I-a"
    assert pm2e_pin.stiffness(mech, cfg).K["x", "x"] == {kxx!r}

def test_too_stiff_a_requirement(pm2e_model, pm2e_pose):
    mech = pm2e_model("mechanism_I.urdf")
    assert pm2e_pin.stiffness(mech, pm2e_pose(mech, "I-a")).K["x", "x"] > {2 * kxx!r}
""")
    pytester.runpytest(*plugin_args()).assert_outcomes(passed=1, failed=1)


def test_the_plugin_is_registered_as_the_pytest11_entry_point_pm2e():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["entry-points"]["pytest11"] == {"pm2e": "pm2e_pin.check.pytest_plugin"}
    import pm2e_pin.check.pytest_plugin as plugin
    assert callable(plugin.pytest_collect_file) and plugin.pm2e_model and plugin.pm2e_pose
