"""Expectation files: reading, tolerances, the TOML writer, and one clear line per mistake."""
from __future__ import annotations

import math

import pytest

from pm2e_pin.check.expectations import (
    DEFAULTS,
    ExpectationError,
    Quantity,
    parse_quantity,
    read_expectations,
    signed_off,
    to_toml,
    tomllib,
)


def write(tmp_path, text, name="m.expect.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_writer_round_trips_every_kind_of_value_through_a_toml_parser():
    top = {"loading": "exact", "structural": False, "rtol": 1e-06, "note": 'a "quoted" \\ back\tslash',
           "load": {"y": -1.0, "rz": 0.25}}
    poses = {"I-a": {"mobility": 3, "K[x,x]": 246.039605278, "K[x,y]": -0.0, "tiny": 1.5e-300,
                     "big": 1e16, "whole": 246.0, "eigenvalues[translation]": [211.7, 246.0],
                     "K[rz,rz]": {"value": 0.1755, "rtol": 0.001}, "bound": {"min": 200.0}},
             "pose with spaces.and dots": {"singular": True, "inf": math.inf}}
    text = to_toml(["a comment"], top, poses)
    doc = tomllib.loads(text)
    assert {k: v for k, v in doc.items() if k != "pose"} == top
    assert doc["pose"] == poses
    assert isinstance(doc["pose"]["I-a"]["whole"], float) and isinstance(doc["pose"]["I-a"]["mobility"], int)


def test_tolerance_is_the_larger_of_atol_and_rtol_times_the_value(tmp_path):
    ef = read_expectations(write(tmp_path, """
rtol = 1e-3
atol = 0.5
[pose.p]
"K[x,x]" = 1000.0
"K[y,y]" = 1.0
"K[rz,rz]" = { value = 1.0, atol = 0.01 }
min_translational_stiffness = { min = 200.0, max = 300.0 }
mobility = 3
"eigenvalues[rotation]" = [1.0, 2.0]
"""))
    e = {x.quantity.key: x for x in ef.for_pose("p").expectations}
    assert e["K[x,x]"].problem(1000.99) is None and e["K[x,x]"].problem(1001.01) is not None  # rtol x value = 1
    assert e["K[y,y]"].problem(1.49) is None and e["K[y,y]"].problem(1.51) is not None  # atol = 0.5
    assert e["K[rz,rz]"].problem(1.009) is None and e["K[rz,rz]"].problem(1.011) is not None  # its own atol
    assert e["K[rz,rz]"].rtol == 1e-3 and e["K[rz,rz]"].own == {"atol": 0.01}
    bound = e["min_translational_stiffness"]
    assert bound.problem(250.0) is None and bound.problem(199.0) and bound.problem(301.0)
    assert e["mobility"].problem(3) is None and e["mobility"].problem(2) is not None
    assert e["eigenvalues[rotation]"].problem([1.0, 2.0004]) is None
    assert e["eigenvalues[rotation]"].problem([1.0, 2.6]) and e["eigenvalues[rotation]"].problem([1.0])


def test_pose_settings_override_the_file_and_poses_not_mentioned_get_the_file_settings(tmp_path):
    ef = read_expectations(write(tmp_path, """
loading = "exact"
[pose.a]
loading = "none"
structural = false
load = { y = -2.0 }
[pose.b]
mobility = 1
"""))
    assert ef.for_pose("a").settings == {**{k: DEFAULTS[k] for k in ("rtol", "atol")}, "loading": "none",
                                         "structural": False, "load": {"y": -2.0}}
    assert ef.for_pose("b").settings["loading"] == "exact" and ef.for_pose("b").settings["load"] is None
    assert ef.for_pose("elsewhere").settings["loading"] == "exact" and ef.for_pose("elsewhere").expectations == ()


def test_quantity_keys_are_canonical():
    assert parse_quantity("K[ x , y ]", "f", "w") == Quantity("K", ("x", "y"))
    assert parse_quantity("K[e1.x,e2.rz]", "f", "w").key == "K[e1.x,e2.rz]"  # labels of a PM2E
    assert parse_quantity("eigenvalues[rotation]", "f", "w").labels == ("rotation",)
    assert parse_quantity("mobility", "f", "w").key == "mobility"


BAD_FILES = [
    ("not TOML", "[pose.a\n", "not valid TOML"),
    ("unknown top-level key", "rtoll = 1\n", "top level: unknown key 'rtoll'"),
    ("unknown quantity", "[pose.a]\nKxx = 1.0\n", "[pose.a]: unknown key 'Kxx'"),
    ("K with one label", "[pose.a]\n\"K[x]\" = 1.0\n", "'K[x]': K takes 2 axis label(s)"),
    ("unknown block", "[pose.a]\n\"eigenvalues[shear]\" = [1.0]\n", "the block is 'rotation' or 'translation'"),
    ("fractional mobility", "[pose.a]\nmobility = 2.5\n", "[pose.a] mobility: mobility takes an integer"),
    ("value and bounds", "[pose.a]\n\"K[x,x]\" = { value = 1.0, min = 0.5 }\n", "give either value"),
    ("unknown entry key", "[pose.a]\n\"K[x,x]\" = { value = 1.0, tol = 1 }\n", "unknown key(s) ['tol']"),
    ("text for a number", "[pose.a]\n\"K[x,x]\" = \"big\"\n", "expected a number or a table, got 'big'"),
    ("unknown loading", "loading = \"approx\"\n", "loading = 'approx' is not one of thesis, exact, none"),
    ("negative tolerance", "[pose.a]\nrtol = -1.0\n", "[pose.a]: rtol must be a non-negative number"),
    ("bad load", "[pose.a]\nload = { y = \"down\" }\n", "load must be a table of axis = value"),
    ("singular and more", "[pose.a]\nsingular = true\nmobility = 3\n", "a pose expected to be singular has no other"),
    ("singular not boolean", "[pose.a]\nsingular = 1\n", "singular takes true or false"),
]


@pytest.mark.parametrize("case, text, problem", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_a_malformed_expectation_file_is_one_line_naming_file_element_and_problem(tmp_path, case, text, problem):
    path = write(tmp_path, text)
    with pytest.raises(ExpectationError) as err:
        read_expectations(path)
    message = str(err.value)
    assert message.startswith(str(path) + ": ") and problem in message and "\n" not in message, message


def test_missing_file():
    with pytest.raises(ExpectationError, match="expectation file not found"):
        read_expectations("/nonexistent/m.expect.toml")


def test_signed_off_keeps_settings_own_tolerances_and_bounds(tmp_path):
    old = read_expectations(write(tmp_path, """
rtol = 1e-4
[pose.a]
loading = "exact"
"K[x,x]" = { value = 1.0, rtol = 0.01 }
min_translational_stiffness = { min = 200.0 }
"K[y,y]" = 5.0
"""))
    new = {"a": {"K[x,x]": 250.0, "K[y,y]": 7.0, "min_translational_stiffness": 190.0, "mobility": 3},
           "b": {"K[x,x]": {"value": 0.0, "atol": 3e-08}}}
    doc = tomllib.loads(signed_off(old, new, ["header"]))
    assert doc["rtol"] == 1e-4 and "loading" not in doc  # the file's own settings, nothing added
    a = doc["pose"]["a"]
    assert a["loading"] == "exact"
    assert a["K[x,x]"] == {"value": 250.0, "rtol": 0.01}  # new value, own tolerance kept
    assert a["min_translational_stiffness"] == {"min": 200.0}  # a requirement is not overwritten
    assert a["K[y,y]"] == 7.0 and a["mobility"] == 3
    assert doc["pose"]["b"] == {"K[x,x]": {"value": 0.0, "atol": 3e-08}}
