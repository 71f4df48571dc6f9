"""A map cut into chunks (pm2e_pin.studies.map_chunks): the chunks cover every pose exactly once,
whole grid rows at a time; each pose's neighbours are its grid neighbours inside the chunk (or, for a
list of poses, its nearest ones in pose space, both ways); the coarse sub-grid (a list's landmarks)
seeds every point; and how the map is cut does not change it."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import pm2e_pin
from pm2e_pin.statics.options import AnalysisOptions
from pm2e_pin.kinematics.assembly import home_configuration, mechanism_size
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.map_chunks import CHUNK, landmarks, make_chunks, nearest_neighbours
from pm2e_pin.studies.maps import stiffness_map

OPTIONS = AnalysisOptions()  # thesis, at the EE reference points, no loads


def chunks_of(mech, grid, route, chunk_size):
    home = home_configuration(mech)
    return make_chunks(mech, grid, grid.placements(), None, grid.size, route, OPTIONS, home,
                       mechanism_size(mech, home.q), chunk_size)


def random_cuts(n: int, seed: int = 0) -> list:
    """(grid points along x, along y (1: a grid of x only), chunk size or None, route) drawn at random."""
    rng = np.random.default_rng(seed)
    return [(int(rng.integers(2, 9)), int(rng.integers(1, 7)), None if rng.random() < 0.2 else int(rng.integers(1, 51)),
             str(rng.choice(["batched", "per-pose"]))) for _ in range(n)]


@pytest.mark.parametrize("nx, ny, chunk, route", random_cuts(30))
def test_chunks_cover_every_grid_point_once_in_whole_rows_with_its_grid_neighbours(mech_I, nx, ny, chunk, route):
    grid = make_grid(mech_I, f"x=0.14:0.2:{nx},y=0.12:0.16:{ny}" if ny > 1 else f"x=0.14:0.2:{nx}",
                     "rz=0" if ny > 1 else "y=0.14,rz=0")
    jobs = chunks_of(mech_I, grid, route, chunk)
    index = np.concatenate([j.index for j in jobs])
    assert np.array_equal(index, np.arange(grid.size))
    per = chunk or CHUNK[route]
    assert all(len(j.index) % ny == 0 and len(j.index) <= max(per, ny) for j in jobs)  # whole rows of y
    everything = grid.neighbours()
    p_all = grid.placements()["ee"][1]
    for j in jobs:
        lo, hi = j.index[0], j.index[-1] + 1
        assert np.array_equal(j.targets["ee"][1], p_all[lo:hi])
        for k, nb in enumerate(j.neighbours):
            inside = [g - lo for g in everything[lo + k] if lo <= g < hi]
            assert sorted(nb.tolist()) == sorted(inside)
            assert all(k in j.neighbours[i] for i in nb)  # both ways
        if route == "batched":
            coarse = j.coarse
            assert coarse.any() and coarse[j.nearest_coarse].all()  # every point's nearest coarse point is coarse
            assert coarse[j.nearest_coarse[coarse]].all() and (j.nearest_coarse[coarse] == np.flatnonzero(coarse)).all()
            for i in np.flatnonzero(coarse):
                assert coarse[j.coarse_neighbours[i]].all() and all(i in j.coarse_neighbours[n]
                                                                    for n in j.coarse_neighbours[i])
            assert all(len(j.coarse_neighbours[i]) == 0 for i in np.flatnonzero(~coarse))
        else:
            assert j.coarse is None


def test_the_coarse_sub_grid_is_connected_and_within_a_continuation_step(mech_I):
    """On a fine grid the coarse points are a sub-grid every s points (and the last), s as large as
    one continuation step (0.1 of the mechanism's size) allows: connected, fewer than the points."""
    grid = make_grid(mech_I, "x=0.14:0.2:25,y=0.12:0.16:17", "rz=0")
    (job,) = chunks_of(mech_I, grid, "batched", 10_000)
    coarse = np.flatnonzero(job.coarse)
    assert 4 <= len(coarse) < grid.size / 4
    seen, todo = {int(coarse[0])}, [int(coarse[0])]
    while todo:
        for n in job.coarse_neighbours[todo.pop()]:
            if int(n) not in seen:
                seen.add(int(n))
                todo.append(int(n))
    assert seen == set(coarse.tolist())
    size = mechanism_size(mech_I, home_configuration(mech_I).q)
    p = job.targets["ee"][1]
    far = np.linalg.norm(p - p[job.nearest_coarse], axis=1).max()
    assert 0 < far <= 0.1 * size


def listed_jobs(mech, n: int, size: int, route: str, seed: int = 0):
    """A shuffled plain list of n poses of Mechanism I's workspace, cut into chunks of ``size``."""
    grid = make_grid(mech, "x=0.13:0.23:30,y=0.11:0.19:30", "rz=0.1")
    (R, t), = grid.placements().values()
    pick = np.random.default_rng(seed).permutation(grid.size)[:n]
    home = home_configuration(mech)
    scale = mechanism_size(mech, home.q)
    return make_chunks(mech, None, {"ee": (R[pick], t[pick])}, None, n, route, OPTIONS, home, scale, size), scale


@pytest.mark.parametrize("n,size", [(8, 3), (300, 64), (500, 2048)])
def test_a_list_is_cut_along_its_principal_direction_and_each_pose_knows_its_nearest(mech_I, n, size):
    """Listed poses: every pose in exactly one chunk, the chunks slabs along the list's principal
    direction in pose space (not runs of list order), and each pose's neighbours its nearest poses
    in pose space (the 6 nearest, both ways, never itself)."""
    jobs, _ = listed_jobs(mech_I, n, size, "per-pose")
    assert np.array_equal(np.sort(np.concatenate([j.index for j in jobs])), np.arange(n))
    assert all(len(j.index) == min(size, n - size * i) for i, j in enumerate(jobs))
    keys = np.concatenate([j.keys for j in jobs])
    X = keys - keys.mean(axis=0)
    along = X @ np.linalg.svd(X, full_matrices=False)[2][0]
    steps = np.diff(along * np.sign(along[-1] - along[0]))  # the singular vector's sign is arbitrary
    assert np.all(steps >= -1e-12)  # the slabs follow one another along the principal direction
    for j in jobs:
        m = len(j.index)
        d = np.linalg.norm(j.keys[:, None] - j.keys[None], axis=2)
        np.fill_diagonal(d, np.inf)
        for k, nb in enumerate(j.neighbours):
            assert k not in nb and all(k in j.neighbours[i] for i in nb)
            nearest = np.argsort(d[k], kind="stable")[:min(6, m - 1)]
            assert d[k, nearest].max() <= d[k, nb].max() + 1e-12 and len(nb) >= min(6, m - 1)
            assert d[k].argmin() in nb


def test_a_lists_landmarks_are_connected_and_within_a_continuation_step(mech_I):
    """The batched route's coarse set of a list: landmarks fewer than the poses, every pose within one
    continuation step of its nearest landmark (in pose space, the steps of :func:`pose_keys`), and the
    landmarks' graph connected (their minimum spanning tree is in it)."""
    (job,), _ = listed_jobs(mech_I, 900, 2048, "batched")
    marks = np.flatnonzero(job.coarse)
    assert 4 <= len(marks) < len(job.index) / 4
    assert job.coarse[job.nearest_coarse].all()
    far = np.linalg.norm(job.keys - job.keys[job.nearest_coarse], axis=1)
    assert 0 < far.max() <= 1.0
    d = np.linalg.norm(job.keys[:, None] - job.keys[marks][None], axis=2)
    assert np.allclose(far, d.min(axis=1), rtol=0, atol=1e-12)  # the nearest landmark indeed
    seen, todo = {int(marks[0])}, [int(marks[0])]
    while todo:
        for k in job.coarse_neighbours[todo.pop()]:
            assert job.coarse[k]
            if int(k) not in seen:
                seen.add(int(k))
                todo.append(int(k))
    assert seen == set(marks.tolist())


def test_a_shuffled_list_maps_as_the_grid_of_its_poses(mech_I):
    """The same poses as a grid and as a shuffled list: K and q equal pose by pose (a list seeds each
    pose from its nearest solved neighbour, the grid from its grid neighbours)."""
    grid = make_grid(mech_I, "x=0.13:0.23:12,y=0.11:0.19:10", "rz=0")
    (R, t), = grid.placements().values()
    order = np.random.default_rng(3).permutation(grid.size)
    listed = [pm2e_pin.Pose({"ee": pin.SE3(R[k], t[k])}) for k in order]
    by_grid = stiffness_map(mech_I, grid, progress=False)
    by_list = stiffness_map(mech_I, listed, progress=False, chunk_size=50)
    assert by_grid.reachable.all() and by_list.reachable.all()
    assert (by_list.routes == 1).sum() >= grid.size - 3  # batched, but for each chunk's first pose
    scale = np.abs(by_grid.K).max()
    assert np.abs(by_list.K - by_grid.K[order]).max() < 1e-11 * scale  # measured 3e-14
    assert np.abs(by_list.q - by_grid.q[order]).max() < 1e-10


@pytest.mark.parametrize("route", ["batched", "per-pose"])
def test_cutting_a_map_into_chunks_of_any_size_does_not_change_it(mech_I, route):
    grid = make_grid(mech_I, "x=0.12:0.24:7,y=0.10:0.20:6", "rz=0.1")
    maps = [stiffness_map(mech_I, grid, route=route, chunk_size=c, progress=False) for c in (None, 6, 12, 18)]
    ref = maps[0]
    assert ref.reachable.all()
    scale = np.abs(ref.K[ref.reachable]).max()
    for m in maps[1:]:
        assert np.array_equal(m.reachable, ref.reachable) and m.reason == ref.reason
        # measured: up to 2.7e-14 of max |K|, 5.1e-14 rad or m in q (a pose's seed differs with its chunk)
        assert np.nanmax(np.abs(m.K - ref.K)) <= 1e-12 * scale
        assert np.nanmax(np.abs(m.q - ref.q)) <= 5e-12


@settings(max_examples=60, deadline=None)
@given(points=arrays(np.float64, st.tuples(st.integers(1, 60), st.integers(1, 4)),
                     elements=st.floats(-5, 5, allow_nan=False)))
def test_neighbours_and_landmarks_of_any_point_set(points):
    """For any points (duplicates included): each point's neighbours are its nearest others, both ways,
    never itself; every point is within one step of its nearest landmark, which is a landmark; the
    landmarks' graph joins landmarks only and is connected."""
    n = len(points)
    nb = nearest_neighbours(points)
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(d, np.inf)
    for k in range(n):
        assert k not in nb[k] and all(k in nb[i] for i in nb[k]) and len(nb[k]) >= min(6, n - 1)
        assert n == 1 or d[k, nb[k]].min() <= d[k].min() + 1e-12
    mask, nearest, graph = landmarks(points)
    assert mask[nearest].all() and mask.any()
    assert np.linalg.norm(points - points[nearest], axis=1).max() <= 1.0 + 1e-12
    marks = np.flatnonzero(mask)
    seen, todo = {int(marks[0])}, [int(marks[0])]
    while todo:
        for k in graph[todo.pop()]:
            assert mask[k]
            if int(k) not in seen:
                seen.add(int(k))
                todo.append(int(k))
    assert seen == set(marks.tolist())
