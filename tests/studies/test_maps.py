"""Workspace maps (pm2e_pin.studies.maps): the same numbers as the single-pose API, masks and reasons,
the routes, memory, and the same result on Dask as here."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.kinematics.assembly import home_configuration, mechanism_size
from pm2e_pin.studies.grids import make_grid, pose_bytes
from pm2e_pin.statics.loads import Loads
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.map_routes import BATCHED, INTERRUPTED, PER_POSE

GRIDS = {  # model: (grid, fixed, route it takes)
    "mechanism_I.urdf": ("x=0.12:0.24:13,y=0.10:0.20:11", "rz=0.1", "batched"),
    "griffis_duffy_3rpr.urdf": ("x=0.28:0.32:5,y=0.38:0.42:5", None, "batched"),
    "griffis_duffy_6ups.urdf": ("x=0.08:0.12:5,z=0.11:0.13:5", None, "batched"),
    "mechanism_II.urdf": ("z=0.19:0.2:5", None, "batched"),
    "rrr_1dof.urdf": ("z=0.19:0.2:4", None, "batched"),
    "three_rps.urdf": ("z=0.2:0.3:6", None, "batched"),
    "ur10.pm2e.xml": ("x=0.8:0.9:4,z=0.35:0.45:4", None, "batched"),
    "mechanism_III.urdf": ("e1.x=0.09:0.11:5,e2.y=0.17:0.19:5", None, "batched"),
    "mechanism_IV.urdf": ("dx=0.09:0.16:8,z=0.185:0.23:7", None, "batched"),
    "pm2e_five_legs.urdf": ("e1.x=0.24:0.26:4,e1.y=0.22:0.24:4", None, "batched"),
    "delta.urdf": ("x=-0.02:0.02:3,z=-0.42:-0.38:3", None, "per-pose"),
    "five_bar.urdf": ("x=-0.02:0.02:3,y=0.17:0.19:3", None, "per-pose"),
}


def single(mech, grid, k, loading="thesis", **options):
    """Grid point k through the single-pose API, from the home pose."""
    pose = pm2e_pin.Pose({n: pin.SE3(R[k], p[k]) for n, (R, p) in grid.placements().items()})
    return pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, pose), loading, **options)


def close(mech, a: np.ndarray, b: np.ndarray, K: np.ndarray, tol=1e-12) -> bool:
    """|a - b| within tol of K's largest entry (times the mechanism's size for a wrench)."""
    size = mechanism_size(mech, home_configuration(mech).q)
    scale = np.abs(K).max() * (size if a.ndim == 1 else 1.0)
    return np.abs(a - b).max() <= tol * max(scale, np.abs(b).max())


@pytest.mark.parametrize("model", sorted(GRIDS))
def test_a_map_equals_the_single_pose_api_at_random_grid_points(model):
    grid_text, fixed, route = GRIDS[model]
    mech = pm2e_pin.load_mechanism(model_path(model))
    grid = make_grid(mech, grid_text, fixed)
    m = stiffness_map(mech, grid, progress=False)
    assert m.route.startswith(route)
    assert m.reachable.sum() >= 2
    if route == "batched":  # all but the chunk's first pose, which the single-pose API solves from home
        assert (m.routes[m.reachable] == PER_POSE).sum() == 1
    else:
        assert (m.routes == PER_POSE).all()
    rng = np.random.default_rng(0)
    for k in rng.choice(np.flatnonzero(m.reachable), min(6, int(m.reachable.sum())), replace=False):
        ref = single(mech, grid, k)
        assert m.axes == tuple(ref.axes)
        assert close(mech, m.K[k], ref.K.values, ref.K.values), k
        assert close(mech, m.wrench[k], ref.wrench.values, ref.K.values), k


@pytest.mark.parametrize("options", [{"loading": "none", "structural": False}, {"frame": "measurement"},
                                     {"loading": "none", "frame": "world"}])
def test_a_pm2e_map_equals_the_single_pose_api_with_other_options(mech_IV, options):
    grid = make_grid(mech_IV, "dx=0.1:0.14:3,z=0.2:0.22:3")
    m = stiffness_map(mech_IV, grid, progress=False, **options)
    assert (m.routes == BATCHED).sum() >= 8
    for k in (0, 4, 8):
        ref = single(mech_IV, grid, k, **options)
        assert close(mech_IV, m.K[k], ref.K.values, ref.K.values)
        assert close(mech_IV, m.wrench[k], ref.wrench.values, ref.K.values)


def test_the_base_point_moment_arm_is_batched(gd_3rpr):
    grid = make_grid(gd_3rpr, "x=0.28:0.32:3,y=0.38:0.42:3")
    m = stiffness_map(gd_3rpr, grid, moment_arm="base", progress=False)
    assert m.route.startswith("batched")
    ref = single(gd_3rpr, grid, 4, moment_arm="base")
    assert close(gd_3rpr, m.K[4], ref.K.values, ref.K.values)
    assert not np.allclose(ref.K.values, ref.K.values.T)  # Eq. 4.33's asymmetry, kept


@pytest.mark.parametrize("fixture, spec", [("mech_I", ("x=0.16:0.2:3,y=0.13:0.15:2", "rz=0")),
                                            ("mech_IV", ("dx=0.09:0.16:3,z=0.185:0.23:2", None))])
def test_the_exact_variant_is_batched_and_gives_the_single_pose_numbers(fixture, spec, request):
    """``exact`` by the batched elastic equilibrium (statics/batched_tangent.py): every pose but the
    chunk's first (the single-pose API, the seed) by the batched route."""
    mech = request.getfixturevalue(fixture)
    grid = make_grid(mech, *spec)
    m = stiffness_map(mech, grid, loading="exact", progress=False)
    assert m.route.startswith("batched") and "elastic equilibrium" in m.route
    assert (m.routes == BATCHED).sum() == len(m) - 1 and m.reachable.all()
    for k in range(len(m)):
        ref = single(mech, grid, k, loading="exact")
        assert close(mech, m.K[k], ref.K.values, ref.K.values)
        assert close(mech, m.wrench[k], ref.wrench.values, ref.K.values)


def test_loads_take_the_per_pose_route(mech_I):
    grid = make_grid(mech_I, "x=0.16:0.2:3,y=0.13:0.15:2", "rz=0")
    loads = Loads({"ee": np.array([0, 0, 0.01, 1.0, -0.5, 0])})
    m = stiffness_map(mech_I, grid, loads=loads, hold="fixture", progress=False)
    assert m.route.startswith("per-pose") and m.loads["wrenches"]["ee"] == {"mz": 0.01, "fx": 1.0, "fy": -0.5}
    pose = pm2e_pin.Pose({"ee": pin.SE3(grid.placements()["ee"][0][3], grid.placements()["ee"][1][3])})
    ref = pm2e_pin.stiffness(mech_I, pm2e_pin.assemble(mech_I, pose), loads=loads, hold="fixture")
    assert close(mech_I, m.K[3], ref.K.values, ref.K.values)


def test_unreachable_poses_are_masked_with_the_reason_the_single_pose_api_gives(mech_I):
    """A grid that leaves the workspace: the poses outside have reachable False, NaN K and metrics, and the
    one-line reason assemble() raises for them."""
    grid = make_grid(mech_I, "x=0.05:0.31:14,y=0.147:0.5:4", "rz=0")
    m = stiffness_map(mech_I, grid, metrics=["kmin-trans"], progress=False)
    bad = np.flatnonzero(~m.reachable)
    assert 0 < len(bad) < len(m)
    assert np.isnan(m.K[bad]).all() and np.isnan(m["kmin-trans"][bad]).all()
    assert np.isfinite(m["kmin-trans"][m.reachable]).all()
    assert all(m.reason[k] == "" for k in np.flatnonzero(m.reachable))
    for k in bad[:: max(1, len(bad) // 5)]:
        pose = pm2e_pin.Pose({"ee": pin.SE3(grid.placements()["ee"][0][k], grid.placements()["ee"][1][k])})
        with pytest.raises(pm2e_pin.PoseError) as exc:
            pm2e_pin.stiffness(mech_I, pm2e_pin.assemble(mech_I, pose))
        assert m.reason[k] == exc.value.problem and m.reason[k].startswith("unreachable")
    summary = m.summary()
    assert summary["reachable"] + summary["unreachable"] == len(m) and summary["not_computed"] == 0


def test_a_singular_pose_has_the_single_pose_apis_reason(ur10):
    poses = ["ready", "wrist-singular", "loaded"]
    m = stiffness_map(ur10, poses, progress=False)
    assert list(m.reachable) == [True, False, True]
    with pytest.raises(pm2e_pin.SingularityError) as exc:
        pm2e_pin.stiffness(ur10, pm2e_pin.assemble(ur10, "wrist-singular"))
    assert m.reason[1] == f"{exc.value.element}: {exc.value.problem}"


def test_a_sequence_of_poses_is_mapped_in_its_order(mech_I):
    names = ["I-c", "I-a", "I-b", "I-h"]
    m = stiffness_map(mech_I, names, metrics=["K[x,x]"], progress=False)
    assert m.grid is None and m.shape == (4,)
    for k, name in enumerate(names):
        ref = pm2e_pin.stiffness(mech_I, pm2e_pin.assemble(mech_I, name))
        assert close(mech_I, m.K[k], ref.K.values, ref.K.values)
        assert m["K[x,x]"][k] == m.K[k, 1, 1]


def test_a_map_keeps_arrays_only_and_its_size_is_linear_in_the_poses(mech_IV):
    """No Configuration and no pin.Data is kept: every field is a small array or a string."""
    grid = make_grid(mech_IV, "dx=0.1:0.14:6,z=0.2:0.22:5")
    m = stiffness_map(mech_IV, grid, metrics=["e1.kmin-trans"], progress=False)
    arrays = [v for v in vars(m).values() if isinstance(v, np.ndarray)]
    per_pose = sum(a.nbytes for a in arrays) + sum(v.nbytes for v in m.metrics.values())
    n = len(m.axes)
    assert per_pose / len(m) == pytest.approx(8 * (n * n + n + 1 + mech_IV.model.nq + 1) + 1 + 1, rel=0.01)
    # what grids.pose_bytes counts against the memory budget: these and the grid's coordinates
    coordinates = sum(v.nbytes for v in m.coordinates.values())
    assert pose_bytes(mech_IV, len(grid.names), 1) == pytest.approx((per_pose + coordinates) / len(m), rel=0.01)
    assert not any(isinstance(v, (pin.Data, pm2e_pin.Configuration)) for v in vars(m).values())


def test_the_dask_result_equals_the_serial_one(mech_IV):
    """Chunks on a LocalCluster of two processes: every array identical, in order."""
    import distributed  # noqa: F401  (in the test extras: a missing one fails, not skips)
    grid = make_grid(mech_IV, "dx=0.09:0.16:8,z=0.185:0.23:6")
    serial = stiffness_map(mech_IV, grid, metrics=["rel.kmin-trans"], chunk_size=16, progress=False)
    dask = stiffness_map(mech_IV, grid, metrics=["rel.kmin-trans"], chunk_size=16, workers=2, progress=False)
    for a in ("K", "wrench", "q", "residual", "reachable", "routes"):
        assert np.array_equal(getattr(serial, a), getattr(dask, a), equal_nan=a not in ("reachable", "routes")), a
    assert np.array_equal(serial["rel.kmin-trans"], dask["rel.kmin-trans"], equal_nan=True)
    assert serial.reason == dask.reason and not dask.partial


def test_the_route_can_be_chosen_and_a_batched_route_that_does_not_cover_the_analysis_is_refused(mech_I):
    grid = make_grid(mech_I, "x=0.16:0.2:2,y=0.13:0.15:2", "rz=0")
    per = stiffness_map(mech_I, grid, route="per-pose", progress=False)
    batched = stiffness_map(mech_I, grid, route="batched", progress=False)
    assert (per.routes == PER_POSE).all() and (batched.routes == BATCHED).sum() >= 3
    assert np.abs(per.K - batched.K).max() <= 1e-12 * np.abs(per.K).max()
    with pytest.raises(pm2e_pin.Pm2eError, match="batched route does not cover"):
        stiffness_map(mech_I, grid, loads=Loads({"ee": np.array([0, 0, 0.01, 1.0, 0, 0])}), route="batched",
                      progress=False)


def test_an_interrupted_run_keeps_the_chunks_done(mech_I, monkeypatch):
    from pm2e_pin.studies import maps
    grid = make_grid(mech_I, "x=0.16:0.2:4,y=0.13:0.15:3", "rz=0")
    real, calls = maps.compute_chunk, []

    def interrupted_after_one(job, progress=None):
        calls.append(job)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(job, progress)
    monkeypatch.setattr(maps, "compute_chunk", interrupted_after_one)
    m = stiffness_map(mech_I, grid, chunk_size=6, progress=False)  # two rows of 3 points a chunk
    assert m.partial and m.summary()["not_computed"] == 6 and m.reachable.sum() == 6
    assert all(r == INTERRUPTED for r in m.reason[6:]) and "partial" in m.notes[0]
