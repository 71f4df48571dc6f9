"""Grids of the pose chart (pm2e_pin.studies.grids): values, the pair coordinates of a PM2E, errors."""
from __future__ import annotations

import numpy as np
import pytest

from pm2e_pin.studies.grids import GridError, make_grid


def test_a_grid_runs_from_start_to_stop_with_the_last_coordinate_fastest(mech_I):
    g = make_grid(mech_I, "x=0.1:0.2:3,y=0.15:0.16:2", "rz=0.2")
    assert g.shape == (3, 2) and g.names == ("x", "y", "rz")
    c = g.coordinates()
    assert list(c["x"]) == pytest.approx([0.1, 0.1, 0.15, 0.15, 0.2, 0.2])
    assert list(c["y"]) == pytest.approx([0.15, 0.16] * 3)
    R, p = g.placements()["ee"]
    assert p[3] == pytest.approx([0.15, 0.16, 0.0])
    assert np.arctan2(R[3, 1, 0], R[3, 0, 0]) == pytest.approx(0.2)
    assert [list(n) for n in g.neighbours()][:2] == [[1, 2], [0, 3]]


def test_coordinates_neither_set_keep_the_base_pose(mech_I):
    g = make_grid(mech_I, "x=0.1:0.2:2", None, "I-d")  # I-d: rz = pi/4, y = 0.14
    R, p = g.placements()["ee"]
    assert p[:, 1] == pytest.approx([0.14, 0.14])
    assert np.arctan2(R[0, 1, 0], R[0, 0, 0]) == pytest.approx(np.pi / 4)


def test_a_pm2e_maps_over_its_midpoint_and_opening(mech_IV):
    """Mechanism IV's gripper: opening dx and height z; the end-effectors at x = -+dx/2 (midpoint 0)."""
    g = make_grid(mech_IV, "dx=0.1:0.12:2,z=0.2:0.21:2")
    p1, p2 = g.placements()["ee1"][1], g.placements()["ee2"][1]
    assert p1[:, 0] == pytest.approx([-0.05, -0.05, -0.06, -0.06]) and p2[:, 0] == pytest.approx(-p1[:, 0])
    assert p1[:, 2] == pytest.approx([0.2, 0.21, 0.2, 0.21]) and p2[:, 2] == pytest.approx(p1[:, 2])
    g = make_grid(mech_IV, "e1.x=-0.06:-0.05:2", "e2.z=0.22")
    (_, p1), (_, p2) = g.placements()["ee1"], g.placements()["ee2"]
    assert p1[:, 0] == pytest.approx([-0.06, -0.05]) and p2[:, 0] == pytest.approx([0.0525, 0.0525])
    assert p2[:, 2] == pytest.approx([0.22, 0.22]) and p1[:, 2] == pytest.approx([0.2165, 0.2165])


def test_a_serial_arm_posed_by_its_joints_takes_the_placement_they_give(ur10):
    g = make_grid(ur10, "x=0.8:0.9:2")
    (R, p) = g.placements()["tool"]
    assert p[0, 1:] == pytest.approx([0.164, 0.4398], abs=1e-4)


@pytest.mark.parametrize("grid, fixed, problem", [
    ("x=0.1:0.2:0", None, "N = 0 points: a grid axis needs at least 2"),
    ("x=0.1:0.2:-3", None, "N = -3 points"),
    ("x=0.1:0.2:1", None, "N = 1 points"),
    ("x=0.2:0.1:5", None, "the step is -0.025 m: STOP must be greater than START"),
    ("x=0.2:0.2:5", None, "the step is 0 m"),
    ("q=0:1:3", None, "unknown coordinate 'q' (the pose chart's: x, y, rz)"),
    ("x=0.1:0.2", None, "is not START:STOP:N"),
    ("x=0.1:0.2:2.5", None, "N must be a whole number"),
    ("x=0.1:nan:3", None, "must be finite"),
    ("x=0.1:0.2:3,x=0:1:2", None, "coordinate 'x' given twice"),
    ("x=0.1:0.2:3", "x=0.1", "'x' is already an axis of the grid"),
    ("x=0.1:0.2:3", "z=0", "unknown coordinate 'z'"),
    ("x=0.1:0.2:3", "rz=abc", "'abc' is not a number"),
])
def test_bad_grids_say_what_is_wrong(mech_I, grid, fixed, problem):
    with pytest.raises(GridError) as exc:
        make_grid(mech_I, grid, fixed)
    assert problem in str(exc.value)


def test_pair_and_own_coordinates_of_the_same_axis_conflict(mech_IV):
    with pytest.raises(GridError, match="'dx' and 'e1.x' both set the end-effectors' x"):
        make_grid(mech_IV, "dx=0.1:0.12:2", "e1.x=-0.05")
