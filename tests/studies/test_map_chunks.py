"""A map cut into chunks (pm2e_pin.studies.map_chunks): the chunks cover every pose exactly once,
whole grid rows at a time; each pose's neighbours are its grid neighbours inside the chunk (or, for a
sequence of poses, its nearest ones, both ways); the coarse sub-grid seeds every point; and how the
map is cut does not change it."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.kinematics.assembly import home_configuration, mechanism_size
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.map_chunks import CHUNK, make_chunks
from pm2e_pin.studies.maps import stiffness_map

OPTIONS = {"loading": "thesis", "moment_arm": "ee", "structural": True, "torsion": None, "frame": "ee",
           "loads": None, "hold": "actuators"}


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


def test_a_sequence_of_poses_has_its_previous_next_and_nearest_poses_as_neighbours(mech_I):
    names = ["I-c", "I-a", "I-b", "I-h", "I-d", "I-e", "I-f", "I-g"]
    poses = [pm2e_pin.named_pose(mech_I, n) for n in names]
    home = home_configuration(mech_I)
    R = np.array([p.ee["ee"].rotation for p in poses])
    t = np.array([p.ee["ee"].translation for p in poses])
    for size in (3, 8):
        jobs = make_chunks(mech_I, None, {"ee": (R, t)}, poses, len(poses), "per-pose", OPTIONS, home,
                           mechanism_size(mech_I, home.q), size)
        assert np.array_equal(np.concatenate([j.index for j in jobs]), np.arange(len(poses)))
        for j in jobs:
            n = len(j.index)
            for k, nb in enumerate(j.neighbours):
                assert ({k - 1, k + 1} & set(range(n))) <= set(nb.tolist()) and k not in nb
                assert len(nb) >= min(4, n - 1) and all(k in j.neighbours[i] for i in nb)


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
