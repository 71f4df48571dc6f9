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
from .grids import Grid, grid_neighbours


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
    keys: np.ndarray | None = None  # the poses in pose space (pose_keys), where given by placements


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
    """The map cut into jobs: slabs of whole grid rows (along the first axis); listed poses in slabs
    along their principal direction in pose space (:func:`listed_order`), or runs of poses given by
    joint values."""
    per = chunk_size or CHUNK[route]
    steps = _home_steps(targets, home, size) if targets is not None else np.arange(N, dtype=float)
    order = np.arange(N)
    if grid is not None and len(grid.shape) > 1:
        layer = int(np.prod(grid.shape[1:]))
        rows = max(1, per // layer)
        bounds = [(a * layer, min(grid.shape[0], a + rows) * layer) for a in range(0, grid.shape[0], rows)]
    else:
        bounds = [(a, min(N, a + per)) for a in range(0, N, per)]
        if grid is None and targets is not None:
            order = listed_order(pose_keys(targets, size))
    jobs = []
    for lo, hi in bounds:
        index = order[lo:hi]
        part = {k: (v[0][index], v[1][index]) for k, v in targets.items()} if targets is not None else None
        coarse = (None, None, None)
        if grid is not None:  # a slab of whole rows: a grid itself
            nb = grid_neighbours(((hi - lo) // int(np.prod(grid.shape[1:])),) + tuple(grid.shape[1:]))
            if route == "batched":
                coarse = _coarse(grid, lo, hi, size)
        elif part is not None:
            nb = nearest_neighbours(pose_keys(part, size))
            if route == "batched":
                coarse = landmarks(pose_keys(part, size))
        else:  # poses by joint values: each from the one before it
            nb = [np.array([j for j in (k - 1, k + 1) if 0 <= j < hi - lo], dtype=int) for k in range(hi - lo)]
        jobs.append(MapJob(mech, options, route, index, part, nb, steps[index], *coarse,
                           [listed[k] for k in index] if targets is None else None,
                           pose_keys(part, size) if part is not None else None))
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


def pose_keys(targets: dict, size: float) -> np.ndarray:
    """Each pose as a point whose distances count continuation steps: the end-effectors' positions
    per step length and their rotation matrices' entries per step rotation (n x 12 per end-effector)."""
    keys = []
    for R, p in targets.values():
        keys.append(p / (STEP_LENGTH * size))
        keys.append(R.reshape(len(R), 9) / STEP_ROTATION)
    return np.concatenate(keys, axis=1)


def listed_order(keys: np.ndarray) -> np.ndarray:
    """Listed poses sorted along their principal direction in pose space (the first right singular
    vector of the centred keys; ties by list order), so that a chunk holds poses near each other."""
    X = keys - keys.mean(axis=0)
    if len(X) < 2 or not np.abs(X).max(initial=0.0) > 0:
        return np.arange(len(keys))
    axis = np.linalg.svd(X, full_matrices=False)[2][0]
    return np.argsort(X @ axis, kind="stable")


def nearest_neighbours(keys: np.ndarray, k: int = 6) -> list:
    """For poses given as a sequence: each pose's k nearest others in pose space (:func:`pose_keys`,
    scipy's k-d tree), both ways."""
    from scipy.sparse import coo_matrix
    from scipy.spatial import cKDTree
    n = len(keys)
    if n < 2:
        return [np.zeros(0, dtype=int) for _ in range(n)]
    _, idx = cKDTree(keys).query(keys, k=min(k, n - 1) + 1)
    rows, cols = np.repeat(np.arange(n), idx.shape[1]), idx.ravel()
    A = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    A = (A + A.T).tocsr()
    A.setdiag(0)
    A.eliminate_zeros()
    A.sort_indices()
    return np.split(A.indices.astype(int), A.indptr[1:-1])


def landmarks(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    """The listed poses' coarse set, as :func:`_coarse` is a grid's: pose space cut into cubes whose
    diagonal is one continuation step, the pose nearest each occupied cube's centre its landmark, so
    that every pose is within one step of its nearest landmark. The landmarks' graph joins each to its
    nearest landmarks and holds their minimum spanning tree (so that it is connected). Returns the
    mask, each pose's nearest landmark and the landmarks' neighbours (local indices)."""
    from scipy.sparse.csgraph import minimum_spanning_tree
    from scipy.spatial import cKDTree
    from scipy.spatial.distance import pdist, squareform
    n = len(keys)
    moving = np.ptp(keys, axis=0) > 1e-12
    X = keys[:, moving]
    h = 1.0 / math.sqrt(max(1, X.shape[1]))
    cells = np.floor(X / h)
    _, cell = np.unique(cells, axis=0, return_inverse=True)
    cell = cell.ravel()
    off = np.linalg.norm(X - (cells + 0.5) * h, axis=1)
    by = np.lexsort((np.arange(n), off, cell))
    first = by[np.r_[True, cell[by][1:] != cell[by][:-1]]]
    mark = np.sort(first)
    mask = np.zeros(n, dtype=bool)
    mask[mark] = True
    nearest = mark[cKDTree(keys[mark]).query(keys)[1]] if len(mark) else np.arange(n)
    graph = [set() for _ in range(n)]
    if len(mark) > 1:
        for i, js in enumerate(nearest_neighbours(keys[mark], k=4)):
            graph[mark[i]].update(int(mark[j]) for j in js)
        tree = minimum_spanning_tree(squareform(pdist(keys[mark]))).tocoo()
        for i, j in zip(tree.row, tree.col):
            graph[mark[i]].add(int(mark[j]))
            graph[mark[j]].add(int(mark[i]))
    return mask, nearest, [np.array(sorted(g), dtype=int) for g in graph]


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
