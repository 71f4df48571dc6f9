"""studies/pose_lists.py: a list of poses by pose-chart coordinates (``pm2e map --poses``): the file's
columns, the fixed and base coordinates, the placements the chart gives (those of a grid at the same
coordinates), each refusal naming the file, the line and the column; and a map of a list: every pose's
K that of the single-pose API, in the file's order."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from hypothesis import given, settings
from hypothesis import strategies as st

import pm2e_pin
from pm2e_pin.errors import Pm2eError
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.pose_lists import PoseList, read_pose_list


@pytest.fixture(scope="module")
def mech_I():
    return pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")


@pytest.fixture(scope="module")
def mech_IV():
    return pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")


def write(tmp_path, text, name="poses.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_the_columns_fixed_and_base_coordinates(mech_I, tmp_path):
    path = write(tmp_path, "# a path\n\nx, y\n0.15,0.12\n\n0.16,0.13\n0.17,0.14\n")
    poses = read_pose_list(mech_I, path, "rz=0.05")
    assert isinstance(poses, PoseList) and poses.size == 3 and poses.shape == (3,)
    assert poses.varied == ("x", "y") and poses.names == ("x", "y", "rz")
    c = poses.coordinates()
    assert np.array_equal(c["x"], [0.15, 0.16, 0.17]) and np.array_equal(c["rz"], [0.05] * 3)
    assert poses.base.name == mech_I.home_pose and "3 poses of" in poses.describe()


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 0.07), st.floats(-0.02, 0.02)), min_size=1, max_size=8))
def test_a_lists_placements_are_the_grids_at_the_same_coordinates(mech_IV, tmp_path_factory, rows):
    """A PM2E's pair coordinates (the opening dx and the height z): each listed pose's placements equal
    those of a one-point grid at its coordinates (the same chart)."""
    path = write(tmp_path_factory.mktemp("l"), "dx,z\n" + "".join(f"{0.09 + a!r},{0.2 + b!r}\n" for a, b in rows))
    placed = read_pose_list(mech_IV, path).placements()
    for k, (a, b) in enumerate(rows):
        g = make_grid(mech_IV, f"dx={0.09 + a!r}:{0.09 + a + 1e-3!r}:2", f"z={0.2 + b!r}")
        for name, (R, p) in g.placements().items():
            assert np.abs(placed[name][0][k] - R[0]).max() < 1e-15 and np.abs(placed[name][1][k] - p[0]).max() < 1e-15


@pytest.mark.parametrize("text, fixed, problem", [
    ("x,q\n0.1,0.2\n", None, r"poses\.csv: the header, column 2: 'q' is not a coordinate of the pose chart \(pose "
     r"chart: end-effector x, y \(m\), rz \(rad\)\)"),
    ("x,y\n0.1,abc\n", None, r"poses\.csv: line 2, column 2: 'abc' is not a number \(y, m\)"),
    ("x,y\n0.1,nan\n", None, r"poses\.csv: line 2, column 2: y is nan, not a finite number"),
    ("x,y\n0.1,0.2\n0.1,-inf\n", None, r"poses\.csv: line 3, column 2: y is -inf, not a finite number"),
    ("x,y\n", None, r"poses\.csv: has a header but no pose"),
    ("", None, r"poses\.csv: has no header line"),
    ("x,y\n0.1\n", None, r"poses\.csv: line 2: 1 values for the 2 columns of the header"),
    ("x,x\n0.1,0.2\n", None, r"poses\.csv: line 1, column 2: column 'x' given twice"),
    ("x,rz\n0.1,0.2\n", "rz=0", r"--fixed: coordinate 'rz' is already a column of .*poses\.csv"),
    ("x,y\n0.1,0.2\n", "w=1", r"--fixed"),
])
def test_each_problem_is_named(mech_I, tmp_path, text, fixed, problem):
    with pytest.raises(Pm2eError, match=problem):
        read_pose_list(mech_I, write(tmp_path, text), fixed)


def test_a_missing_file_is_named(mech_I, tmp_path):
    with pytest.raises(Pm2eError, match=r"nothere\.csv: file not found"):
        read_pose_list(mech_I, str(tmp_path / "nothere.csv"))


def test_a_map_of_a_list_is_the_single_pose_api_in_the_files_order(mech_I, tmp_path):
    """Shuffled points of the workspace and one out of reach: each K equals pm2e_pin.stiffness at the
    assembled pose (1e-10 of max |K|; measured 1e-13), in the file's order; the far pose has a reason."""
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(0.13, 0.23, 40), rng.uniform(0.11, 0.19, 40)])
    pts[17] = [2.0, 2.0]
    path = write(tmp_path, "x,y\n" + "".join(f"{float(x)!r},{float(y)!r}\n" for x, y in pts))
    poses = read_pose_list(mech_I, path, "rz=0")
    m = stiffness_map(mech_I, poses, metrics=["kmin-trans"], progress=False)
    assert m.grid is poses and m.shape == (40,) and np.array_equal(m.coordinates["x"], pts[:, 0])
    assert not m.reachable[17] and "unreachable" in m.reason[17] and m.reachable.sum() == 39
    scale = np.abs(m.K[m.reachable]).max()
    for k in np.flatnonzero(m.reachable):
        cfg = pm2e_pin.assemble(mech_I, poses.pose(k))
        assert np.abs(pm2e_pin.stiffness(mech_I, cfg).K.values - m.K[k]).max() < 1e-10 * scale
