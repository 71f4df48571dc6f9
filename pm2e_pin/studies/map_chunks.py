"""A map cut into chunks (:class:`MapJob`), each solved on its own from the home pose (so that the
result does not depend on who computes it, :mod:`.scaleout`): slabs of whole grid rows or runs of
poses, with the traversal that seeds each pose from a solved neighbour: the continuation steps from
the home pose, the neighbour graph (a grid's, or each listed pose's nearest in pose space) and a
grid's coarse sub-grid (:mod:`.maps`' docstring).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics.assembly import Configuration
from ..model.mechanism import Mechanism
from ..statics.options import AnalysisOptions
from .grids import Grid


CHUNK = {"batched": 2048, "per-pose": 128}  # poses per chunk: a task, and the unit of a partial result

#: a continuation step of assembly (assembly._path_steps): 0.2 rad, or a tenth of the mechanism's size
STEP_ROTATION, STEP_LENGTH = 0.2, 0.1


@dataclass(frozen=True, eq=False)
class MapJob:
    """One chunk of a map: its poses (global indices, end-effector placements), the graph of their
    neighbours (local indices), the coarse points and how the chunk is computed. Picklable."""

    mech: Mechanism
    options: AnalysisOptions
    route: str
    index: np.ndarray
    targets: dict | None  # ee -> (R: n x 3 x 3, p: n x 3); None: the poses below
    neighbours: list  # local index -> array of local neighbour indices
    steps: np.ndarray  # continuation steps from the home pose (the root is the nearest)
    coarse: np.ndarray | None = None  # bool (n): the coarse sub-grid
    nearest_coarse: np.ndarray | None = None  # local index of each point's nearest coarse point
    coarse_neighbours: list | None = None  # the coarse points' neighbours on the coarse sub-grid
    poses: list | None = None  # the poses themselves, where they are given by joint values


@dataclass(frozen=True, eq=False)
class ChunkResult:
    K: np.ndarray
    wrench: np.ndarray
    residual: np.ndarray
    q: np.ndarray
    reason: list
    routes: np.ndarray


def make_chunks(mech, grid: Grid | None, targets: dict | None, listed: list | None, N: int, route: str,
                options: AnalysisOptions, home: Configuration, size: float, chunk_size: int | None) -> list[MapJob]:
    """The map cut into jobs: slabs of whole grid rows (along the first axis), or runs of poses."""
    per = chunk_size or CHUNK[route]
    steps = _home_steps(targets, home, size) if targets is not None else np.arange(N, dtype=float)
    if grid is not None and len(grid.shape) > 1:
        layer = int(np.prod(grid.shape[1:]))
        rows = max(1, per // layer)
        bounds = [(a * layer, min(grid.shape[0], a + rows) * layer) for a in range(0, grid.shape[0], rows)]
    else:
        bounds = [(a, min(N, a + per)) for a in range(0, N, per)]
    neighbours = grid.neighbours() if grid is not None else None
    jobs = []
    for lo, hi in bounds:
        index = np.arange(lo, hi)
        local = {g: k for k, g in enumerate(index)}
        part = {k: (v[0][lo:hi], v[1][lo:hi]) for k, v in targets.items()} if targets is not None else None
        if neighbours is not None:
            nb = [np.array([local[g] for g in neighbours[i] if lo <= g < hi], dtype=int) for i in index]
        elif part is not None:
            nb = _nearest_neighbours(part, size)
        else:  # poses by joint values: each from the one before it
            nb = [np.array([j for j in (k - 1, k + 1) if 0 <= j < hi - lo], dtype=int) for k in range(hi - lo)]
        coarse = (None, None, None)
        if grid is not None and route == "batched":
            coarse = _coarse(grid, lo, hi, size)
        jobs.append(MapJob(mech, options, route, index, part, nb, steps[lo:hi], *coarse,
                           listed[lo:hi] if targets is None else None))
    return jobs


def _home_steps(targets: dict, home: Configuration, size: float) -> np.ndarray:
    """Continuation steps from the home pose to each pose (assembly._path_steps' measure)."""
    out = 0.0
    for name, (R, p) in targets.items():
        H = home.ee[name]
        Rrel = np.einsum("ba,nbc->nac", H.rotation, R)
        angle = np.arccos(np.clip((np.einsum("nii->n", Rrel) - 1) / 2, -1, 1))
        out = np.maximum(out, np.maximum(angle / STEP_ROTATION,
                                         np.linalg.norm(p - H.translation, axis=1) / (STEP_LENGTH * size)))
    return out


def _nearest_neighbours(targets: dict, size: float, k: int = 4) -> list:
    """For poses given as a sequence: each pose's k nearest others (in continuation steps) and the
    previous and next pose, both ways."""
    keys = []
    for R, p in targets.values():
        keys.append(p / (STEP_LENGTH * size))
        keys.append(R.reshape(len(R), 9) / STEP_ROTATION)
    X = np.concatenate(keys, axis=1)
    n = len(X)
    out = [set() for _ in range(n)]
    for i in range(n):
        d = np.linalg.norm(X - X[i], axis=1)
        d[i] = np.inf
        for j in np.argsort(d)[:min(k, n - 1)]:
            out[i].add(int(j))
            out[int(j)].add(i)
        if i + 1 < n:
            out[i].add(i + 1)
            out[i + 1].add(i)
    return [np.array(sorted(s), dtype=int) for s in out]


def _coarse(grid: Grid, lo: int, hi: int, size: float) -> tuple[np.ndarray, np.ndarray, list]:
    """The coarse sub-grid of a slab [lo, hi) of a grid: along each axis every s-th point (and the
    last), s such that coarse neighbours are at most one continuation step apart and every point is
    within one step of its nearest coarse point (as ``assemble(start=...)`` would take it in one
    Newton solve). Returns its mask,
    each point's nearest coarse point and the coarse points' neighbours (local indices)."""
    layer = int(np.prod(grid.shape[1:]))
    shape = ((hi - lo) // layer,) + grid.shape[1:]
    keep, nearest_axis = [], []
    share = min(1.0, 2.0 / math.sqrt(len(shape)))  # a point is then within one step of its nearest coarse point
    for n, axis in zip(shape, grid.axes):
        limit = share * (STEP_ROTATION if grid.chart.unit(axis.name) == "rad" else STEP_LENGTH * size)
        if axis.name in ("dx", "dy", "dz"):
            limit *= 2  # an opening moves each end-effector by half of it
        s = max(1, int(math.floor(limit / axis.step + 1e-9)))
        points = sorted(set(range(0, n, s)) | {n - 1})
        keep.append(points)
        nearest_axis.append(np.array([min(points, key=lambda c: (abs(c - i), c)) for i in range(n)]))
    mask = np.zeros(shape, dtype=bool)
    mask[np.ix_(*keep)] = True
    idx = np.indices(shape).reshape(len(shape), -1)
    nearest = np.ravel_multi_index(tuple(nearest_axis[a][idx[a]] for a in range(len(shape))), shape)
    graph = [set() for _ in range(hi - lo)]
    for point in np.argwhere(mask):
        here = int(np.ravel_multi_index(tuple(point), shape))
        for a, points in enumerate(keep):
            at = points.index(point[a])
            if at + 1 < len(points):
                other = point.copy()
                other[a] = points[at + 1]
                there = int(np.ravel_multi_index(tuple(other), shape))
                graph[here].add(there)
                graph[there].add(here)
    return mask.ravel(), nearest, [np.array(sorted(g), dtype=int) for g in graph]
