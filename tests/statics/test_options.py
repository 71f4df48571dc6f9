"""The analysis options as one object (statics/options.py): frozen, keyword-only, checked when built with
the package's own checks, picklable, and the same K whether given as an object or as keywords."""
from __future__ import annotations

import argparse
import dataclasses
import pickle

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.cli.common import analysis_args, analysis_options, frame_arg, load_args
from pm2e_pin.errors import StiffnessError
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.frames import check_frame
from pm2e_pin.statics.loading import check_options
from pm2e_pin.statics.loads import NO_LOADS, Loads, check_hold
from pm2e_pin.statics.options import AnalysisOptions
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map

LOAD = Loads({"ee": np.array([0, 0, 0.01, 1.0, -0.5, 0])})  # on Mechanism I's end-effector (mz, fx, fy);
# Mechanism I has no actuated joint: a clamp holds the pose against it (hold="fixture")


def refusal(check) -> StiffnessError:
    with pytest.raises(StiffnessError) as exc:
        check()
    return exc.value


def test_the_options_are_frozen():
    options = AnalysisOptions(loading="exact")
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.loading = "none"
    assert options.replace(loading="none").loading == "none" and options.loading == "exact"


def test_the_options_are_keyword_only():
    with pytest.raises(TypeError):
        AnalysisOptions("exact")


def test_the_defaults_are_those_of_stiffness():
    options = AnalysisOptions()
    assert (options.loading, options.moment_arm, options.structural, options.torsion, options.frame,
            options.hold) == ("thesis", "ee", True, None, "ee", "actuators")
    assert options.loads is NO_LOADS


@pytest.mark.parametrize("given, check", [
    ({"loading": "exactly"}, lambda: check_options("exactly", "ee")),
    ({"moment_arm": "tip"}, lambda: check_options("thesis", "tip")),
    ({"moment_arm": "base", "loading": "exact"}, lambda: check_options("exact", "base")),
    ({"torsion": "warping"}, lambda: check_options("thesis", "ee", "warping")),
    ({"frame": "sensor"}, lambda: check_frame("sensor")),
    ({"hold": "clamp"}, lambda: check_hold("clamp")),
])
def test_an_invalid_option_is_refused_when_built_with_the_existing_message(given, check):
    expected = refusal(check)
    got = refusal(lambda: AnalysisOptions(**given))
    assert (got.element, got.problem) == (expected.element, expected.problem)
    assert str(got) == str(expected)


@pytest.mark.parametrize("given, element", [({"structural": "False"}, "structural"),
                                            ({"loads": {"ee": [0, 0, 1]}}, "loads")])
def test_a_value_of_the_wrong_kind_is_refused_by_name(given, element):
    got = refusal(lambda: AnalysisOptions(**given))
    assert got.element == element


@pytest.mark.parametrize("options", [AnalysisOptions(), AnalysisOptions(loading="exact", structural=False,
                                                                        torsion="saint-venant", frame="world"),
                                     AnalysisOptions(loads=LOAD, hold="fixture"),
                                     AnalysisOptions(loads=Loads(gravity=[0.0, 0.0, -9.81], torques={"j": 1.0}))])
def test_the_options_pickle_round_trip_equal(options):
    back = pickle.loads(pickle.dumps(options))
    assert back == options
    assert back != options.replace(hold="fixture" if options.hold == "actuators" else "actuators")


def test_loads_that_differ_in_one_value_are_not_equal():
    assert Loads(gravity=[0.0, 0.0, -9.81]) == Loads(gravity=np.array([0.0, 0.0, -9.81]))
    assert Loads(gravity=[0.0, 0.0, -9.81]) != Loads(gravity=[0.0, 0.0, -9.8])
    assert LOAD != Loads({"ee": np.array([0, 0, 0.01, 1.0, -0.5, 0.1])})
    assert LOAD != Loads({"ee": LOAD.wrenches["ee"]}, torques={"j": 0.0})


def close(a: np.ndarray, b: np.ndarray) -> bool:
    return np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


@pytest.mark.parametrize("keywords", [{"loading": "exact"}, {"loading": "none", "structural": False},
                                      {"loading": "thesis", "moment_arm": "base"},
                                      {"loading": "exact", "loads": LOAD, "hold": "fixture"},
                                      {"loading": "thesis", "loads": LOAD, "hold": "fixture"}])
def test_stiffness_of_the_options_equals_stiffness_of_its_keywords(mech_I, keywords):
    for pose in mech_I.poses:
        cfg = pm2e_pin.assemble(mech_I, pose)
        by_object = stiffness(mech_I, cfg, options=AnalysisOptions(**keywords))
        by_keywords = stiffness(mech_I, cfg, **keywords)
        assert by_object.axes == by_keywords.axes
        assert close(by_object.K.values, by_keywords.K.values), pose
        assert close(by_object.wrench.values, by_keywords.wrench.values), pose


def test_the_loading_as_a_string_is_the_shorthand_of_its_options(mech_I):
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    assert close(stiffness(mech_I, cfg, "exact").K.values,
                 stiffness(mech_I, cfg, pm2e_pin.AnalysisOptions(loading="exact")).K.values)


def test_options_and_keywords_together_are_refused(mech_I):
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    with pytest.raises(TypeError, match="not both"):
        stiffness(mech_I, cfg, AnalysisOptions(loading="exact"), structural=False)
    with pytest.raises(TypeError, match="twice"):
        stiffness(mech_I, cfg, "exact", loading="none")
    with pytest.raises(TypeError, match="not both"):
        stiffness_map(mech_I, ["I-a"], AnalysisOptions(), loading="exact", progress=False)
    with pytest.raises(TypeError):
        stiffness(mech_I, cfg, {"loading": "exact"})


def test_a_map_of_the_options_equals_the_map_of_its_keywords(mech_I):
    grid = make_grid(mech_I, "x=0.17:0.19:3,y=0.14:0.15:2", "rz=0")
    for keywords in ({"loading": "exact"}, {"loads": LOAD, "hold": "fixture"}):
        a = stiffness_map(mech_I, grid, AnalysisOptions(**keywords), progress=False)
        b = stiffness_map(mech_I, grid, progress=False, **keywords)
        assert a.reachable.all() and (a.routes == b.routes).all()
        assert np.abs(a.K - b.K).max() <= 1e-12 * np.abs(b.K).max()
        assert (a.loading, a.loads) == (b.loading, b.loads)


def test_the_command_line_builds_the_options_from_its_one_declaration():
    p = argparse.ArgumentParser()
    analysis_args(p)
    frame_arg(p)
    load_args(p)
    args = p.parse_args(["--loading", "exact", "--no-structural", "--torsion", "polar", "--frame", "world",
                         "--hold", "fixture"])
    options = analysis_options(args, LOAD)
    assert options == AnalysisOptions(loading="exact", structural=False, torsion="polar", frame="world",
                                      loads=LOAD, hold="fixture")
    assert analysis_options(p.parse_args([])) == AnalysisOptions()
    partial = argparse.ArgumentParser()  # a command that declares fewer options: the others at their defaults
    analysis_args(partial, moment_arm=False, torsion=False)
    assert analysis_options(partial.parse_args(["--loading", "none"])) == AnalysisOptions(loading="none")
