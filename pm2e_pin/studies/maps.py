"""Workspace stiffness maps: K, the wrench and metrics at many poses (:func:`stiffness_map`).

A map takes a grid of the mechanism's pose chart (:mod:`.grids`) or a sequence of poses and returns
arrays, never per-pose Pinocchio data: ``K`` (N x n x n, in the order of ``axes``), ``wrench``
(N x n), ``residual`` (N), ``q`` (N x nq), ``reachable`` (N) with a ``reason`` for every pose that
is not, and the requested metrics by name (:mod:`.metrics`). Memory is linear in N (about
8 (n^2 + n + nq + 2) bytes a pose plus the metrics).

Two routes compute the same numbers:

``batched``
    For the ``thesis`` and ``none`` variants without loads (the common case): the poses are
    assembled together (:mod:`pm2e_pin.kinematics.batched`) and K follows from the stacked
    Eq. 2.43 / 6.2 (:mod:`pm2e_pin.statics.batched`). Each pose is seeded from a solved neighbour:
    a coarse sub-grid is solved first by waves from the pose nearest the home pose (its points are
    at most one continuation step apart), then every other point from its nearest coarse point
    (within one continuation step of it, which :func:`pm2e_pin.kinematics.assembly.assemble` would
    take in one Newton solve), then by waves from solved neighbours.
``per-pose``
    Every other analysis (``exact``, loads, declared end-effector directions, a redundant arm):
    :func:`pm2e_pin.kinematics.assembly.assemble` from the solved neighbour and
    :func:`pm2e_pin.statics.cartesian.stiffness`, pose by pose, along the same traversal.

Any pose the batched route cannot assemble or analyse (no convergence, a joint limit, a singular
twist matrix) is handed to the single-pose API (``assemble(mech, pose)`` from the home pose, then
``stiffness``), which either computes it or says why not; its message is the pose's ``reason``.
The map records which route each pose took. The map is cut into chunks of poses that are solved
independently (each from the home pose), so that the result does not depend on who computes the
chunks (:mod:`.scaleout`: here, or on Dask).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import Pm2eError, PoseError, SingularityError
from ..kinematics.assembly import Configuration, assemble, detached, home_configuration, mechanism_size
from ..kinematics.batched import NotStackable, StackedMechanism, State
from ..model.mechanism import Mechanism
from ..model.poses import Pose, named_pose
from ..statics.batched import StackedAnalysis, check_stackable
from ..statics.cartesian import stiffness
from .grids import Grid
from .metrics import evaluate, parse_metrics
from .scaleout import Interrupted, progress_bar, run_chunks

ROUTES = ("auto", "batched", "per-pose")
NOT_COMPUTED, BATCHED, PER_POSE = 0, 1, 2
ROUTE_NAMES = {NOT_COMPUTED: "not computed", BATCHED: "batched", PER_POSE: "per-pose"}
CHUNK = {"batched": 2048, "per-pose": 128}  # poses per chunk: a task, and the unit of a partial result
SUB_BATCH = 2048  # poses solved together at most (memory)
INTERRUPTED = "not computed (interrupted)"
#: a continuation step of assembly (assembly._path_steps): 0.2 rad, or a tenth of the mechanism's size
STEP_ROTATION, STEP_LENGTH = 0.2, 0.1


@dataclass(frozen=True, eq=False)
class StiffnessMap:
    """K, the wrench and metrics at N poses (module docstring); index metrics by name: ``m["kmin-trans"]``."""

    model: str
    axes: tuple
    K: np.ndarray
    wrench: np.ndarray
    residual: np.ndarray
    q: np.ndarray
    reachable: np.ndarray
    reason: tuple
    metrics: dict
    units: dict  # metric name -> unit
    routes: np.ndarray  # per pose: 0 not computed, 1 batched, 2 per-pose
    route: str  # the map's route, and why
    loading: str
    structural: bool
    frame: str
    loads: dict = field(default_factory=dict)
    hold: str = "actuators"  # with loads: who holds the pose (statics.cartesian.HOLDS)
    grid: Grid | None = None
    coordinates: dict = field(default_factory=dict)  # name -> (N) chart coordinates (a grid's)
    partial: bool = False
    notes: tuple = ()

    def __getitem__(self, name: str) -> np.ndarray:
        return self.metrics[name]

    def __len__(self) -> int:
        return len(self.reachable)

    @property
    def shape(self) -> tuple:
        return self.grid.shape if self.grid is not None else (len(self),)

    @property
    def computed(self) -> np.ndarray:
        return self.routes != NOT_COMPUTED

    def summary(self) -> dict:
        """Counts of poses by outcome and route."""
        return {"poses": len(self), "reachable": int(self.reachable.sum()),
                "unreachable": int((self.computed & ~self.reachable).sum()),
                "not_computed": int((~self.computed).sum()),
                "batched": int((self.routes == BATCHED).sum()), "per_pose": int((self.routes == PER_POSE).sum())}


def loads_text(loads: dict) -> str:
    """The loads of a map (``Loads.describe()``) in one line: ``ee: fx=1 N, mz=0.1 N m; gravity 0,0,-9.81 m/s^2``."""
    parts = []
    for ee, w in loads.get("wrenches", {}).items():
        parts.append(f"{ee}: " + ", ".join(f"{k}={v:g} {'N m' if k.startswith('m') else 'N'}" for k, v in w.items()))
    if loads.get("gravity") is not None:
        parts.append("gravity " + ",".join(f"{v:g}" for v in loads["gravity"]) + " m/s^2")
    if loads.get("torques"):
        parts.append("torques " + ", ".join(f"{k}={v:g}" for k, v in loads["torques"].items()))
    return "; ".join(parts) or "no external load"


def stiffness_map(mech: Mechanism, poses, loading: str = "thesis", structural: bool = True, loads=None,
                  metrics=(), moment_arm: str = "ee", torsion: str | None = None, frame: str = "ee",
                  hold: str = "actuators", route: str = "auto", workers: int | None = None,
                  scheduler: str | None = None, progress: bool = True, chunk_size: int | None = None
                  ) -> StiffnessMap:
    """K, the wrench and ``metrics`` (names, :mod:`.metrics`) at every pose of ``poses``: a
    :class:`~pm2e_pin.studies.grids.Grid` or a sequence of :class:`~pm2e_pin.model.poses.Pose`
    (or pose names), with the options of :func:`pm2e_pin.statics.cartesian.stiffness`.

    ``route``: ``auto`` (batched where it covers the analysis), ``batched`` (an error where it
    does not) or ``per-pose``. ``workers``/``scheduler``: run the chunks on Dask
    (:mod:`.scaleout`). A KeyboardInterrupt returns the chunks done so far, ``partial=True``.
    """
    if route not in ROUTES:
        raise Pm2eError(None, "route", f"'{route}' is not one of {', '.join(ROUTES)}")
    specs = parse_metrics(mech, metrics)
    options = {"loading": loading, "moment_arm": moment_arm, "structural": structural, "torsion": torsion,
               "frame": frame, "loads": loads, "hold": hold}
    chosen, why = _choose_route(mech, options, route)
    grid = poses if isinstance(poses, Grid) else None
    listed = None
    if grid is not None:
        targets = grid.placements()
        N = grid.size
    else:
        listed = [named_pose(mech, p) if isinstance(p, str) else p for p in poses]
        N = len(listed)
        targets = _pose_targets(mech, listed)
        if targets is None:
            chosen, why = "per-pose", "poses given by joint values (or with joint seeds) are assembled pose by pose"
    if N == 0:
        raise Pm2eError(mech.files, "poses", "no pose to map")
    home = home_configuration(mech)
    probe = grid.base if grid is not None else listed[0]
    axes = _probe(mech, probe, options)
    size = mechanism_size(mech, home.q)
    jobs = _chunks(mech, grid, targets, listed, N, chosen, options, home, size, chunk_size)
    with progress_bar(progress, N, "pose", "map") as bar:
        outcome = run_chunks(compute_chunk, jobs, [len(j.index) for j in jobs], workers, scheduler, bar)
    return _assemble_map(mech, axes, jobs, outcome, N, specs, grid, options, chosen, why)


def _choose_route(mech, options: dict, route: str) -> tuple[str, str]:
    if route == "per-pose":
        return "per-pose", "asked for"
    try:
        check_stackable(mech, options["loading"], options["moment_arm"], options["loads"], options["frame"])
        StackedAnalysis(StackedMechanism(mech), options["loading"], options["moment_arm"], options["structural"],
                        options["torsion"], options["frame"])
    except NotStackable as exc:
        if route == "batched":
            raise Pm2eError(mech.files, "route", f"the batched route does not cover this analysis: {exc}") from None
        return "per-pose", str(exc)
    return "batched", "the stacked Eq. 2.43 / 6.2 (thesis and none variants)"


def _probe(mech: Mechanism, pose: Pose, options: dict) -> tuple:
    """The analysis at one pose through the single-pose API, before any map: what is wrong with the
    model or the options (not with a pose) is raised here, once. Returns K's axes."""
    try:
        cfg = assemble(mech, pose)
        return tuple(stiffness(mech, cfg, **options).axes)
    except (PoseError, SingularityError):  # the base pose itself may be out of reach: the axes without it
        return _probe_axes(mech)


def _pose_targets(mech, poses: list) -> dict | None:
    """End-effector name -> (R, p) of every pose; None if some pose is given by joint values or carries
    joint seeds (those are assembled as the single-pose API does, from their seeds)."""
    if any(p.joints or any(n not in p.ee for n in mech.end_effectors) for p in poses):
        return None
    return {name: (np.array([p.ee[name].rotation for p in poses]), np.array([p.ee[name].translation for p in poses]))
            for name in mech.end_effectors}


# ----------------------------------------------------------------------------- chunks


@dataclass(frozen=True, eq=False)
class MapJob:
    """One chunk of a map: its poses (global indices, end-effector placements), the graph of their
    neighbours (local indices), the coarse points and how the chunk is computed. Picklable."""

    mech: Mechanism
    options: dict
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


def _chunks(mech, grid: Grid | None, targets: dict | None, listed: list | None, N: int, route: str, options: dict,
            home: Configuration, size: float, chunk_size: int | None) -> list[MapJob]:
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


# ----------------------------------------------------------------------------- computing a chunk


def compute_chunk(job: MapJob, progress=None) -> ChunkResult:
    """K, wrench, residual, q, reason and route of every pose of a chunk (the module docstring's routes).
    ``progress(n)`` is told as poses are done. A KeyboardInterrupt in the per-pose route raises
    :class:`~.scaleout.Interrupted` with the poses done so far."""
    return _Chunk(job).run(progress)


class _Chunk:
    """The state of one chunk while it is computed."""

    def __init__(self, job: MapJob):
        self.job, self.mech = job, job.mech
        n = self.n = len(job.index)
        self.K = self.W = None
        self.residual = np.full(n, np.nan)
        self.q = np.full((n, job.mech.model.nq), np.nan)
        self.reason = [""] * n
        self.routes = np.zeros(n, dtype=np.int8)
        self.done = np.zeros(n, dtype=bool)  # K computed, or a reason given
        self.kin = None

    def result(self) -> ChunkResult:
        if self.K is None:  # nothing assembled: NaN of K's shape
            m = len(_probe_axes(self.mech))
            self.K, self.W = np.full((self.n, m, m), np.nan), np.full((self.n, m), np.nan)
        return ChunkResult(self.K, self.W, self.residual, self.q, self.reason, self.routes)

    def pose(self, k: int) -> Pose:
        if self.job.poses is not None:
            return self.job.poses[k]
        return Pose({name: pin.SE3(R[k], p[k]) for name, (R, p) in self.job.targets.items()})

    def _store(self, k: int, K: np.ndarray, W: np.ndarray, residual: float, q: np.ndarray, route: int) -> None:
        if self.K is None:
            self.K = np.full((self.n,) + K.shape, np.nan)
            self.W = np.full((self.n,) + W.shape, np.nan)
        self.K[k], self.W[k], self.residual[k], self.q[k] = K, W, residual, q
        self.routes[k] = route
        self.done[k] = True

    def single(self, k: int, start: Configuration | None = None) -> Configuration | None:
        """Pose k through the single-pose API (from ``start`` if given, and from the home pose if that
        fails): its K, or the reason it has none. Returns its configuration (no Pinocchio data) or None."""
        pose = self.pose(k)
        if pose.joints:  # a pose with its own joint values or seeds starts from those (as assemble does)
            start = None
        try:
            try:
                cfg = assemble(self.mech, pose, start=start)
            except (PoseError, SingularityError):
                if start is None:
                    raise
                cfg = assemble(self.mech, pose)
            res = stiffness(self.mech, cfg, **self.job.options)
        except Pm2eError as exc:
            self.reason[k] = exc.problem if exc.element in (None, "the given pose") else f"{exc.element}: {exc.problem}"
            self.routes[k] = PER_POSE
            self.done[k] = True
            return None
        self._store(k, res.K.values, res.wrench.values, cfg.residual, cfg.q, PER_POSE)
        light = detached(cfg)
        if self.kin is not None:  # the batched route: a seed for its neighbours
            s = self.kin.state_of(light)
            self.state.qj[k], self.state.Rb[k], self.state.pb[k] = s.qj[0], s.Rb[0], s.pb[0]
            self.seed[k] = True
        return light

    def run(self, progress) -> ChunkResult:
        if self.job.route == "batched":
            self._batched()
            if progress is not None:
                progress(self.n)
        else:
            self._per_pose(progress)
        return self.result()

    def _roots(self):
        """Local indices in the order in which they are tried as the chunk's first pose: nearest the
        home pose (in continuation steps) first."""
        return np.argsort(self.job.steps, kind="stable")

    # -------------------------------------------------------------- per pose

    def _per_pose(self, progress) -> None:
        """Breadth first from the pose nearest the home pose, each pose from a solved neighbour's
        configuration; an interruption keeps what is done."""
        tick = progress or (lambda n: None)
        configs = {}
        try:
            for root in self._roots():
                if self.done[root]:
                    continue
                cfg = self.single(root)
                tick(1)
                if cfg is None:
                    continue
                configs[root] = cfg
                queue = [root]
                while queue:
                    nxt = []
                    for i in queue:
                        for j in self.job.neighbours[i]:
                            if not self.done[j]:
                                c = self.single(j, configs[i])
                                tick(1)
                                if c is not None:
                                    configs[j] = c
                                    nxt.append(j)
                    queue = nxt
        except KeyboardInterrupt:
            for k in np.flatnonzero(~self.done):
                self.reason[k] = INTERRUPTED
            self.routes[~self.done] = NOT_COMPUTED
            raise Interrupted(self.result()) from None

    # -------------------------------------------------------------- batched

    def _batched(self) -> None:
        job, mech, n = self.job, self.mech, self.n
        o = job.options
        self.kin = kin = StackedMechanism(mech)
        analysis = StackedAnalysis(kin, o["loading"], o["moment_arm"], o["structural"], o["torsion"], o["frame"])
        self.state = State(np.zeros((n, len(kin.coordinates))), np.zeros((n, len(kin.bodies), 3, 3)),
                           np.zeros((n, len(kin.bodies), 3)))
        self.seed = np.zeros(n, dtype=bool)  # a solved configuration, usable as a seed
        self.solved = np.zeros(n, dtype=bool)  # assembled by the stacked kinematics, K still to compute
        self.res = np.zeros(n)
        root = next((k for k in self._roots() if self.single(k) is not None), None)
        if root is not None:
            if job.coarse is not None:
                graph = [g.copy() for g in job.coarse_neighbours]
                near = int(job.nearest_coarse[root])
                if near != root:  # the root joins the coarse sub-grid at its nearest coarse point
                    graph[root], graph[near] = np.append(graph[root], near), np.append(graph[near], root)
                self._waves(graph, job.coarse & ~self.done)
                fill = np.flatnonzero(~self.done & ~self.solved & ~job.coarse)
                seeds = job.nearest_coarse[fill]
                usable = self.seed[seeds]
                self._solve(fill[usable], seeds[usable])
            self._waves(job.neighbours, ~self.done & ~self.solved)
        for k in np.flatnonzero(~self.done & ~self.solved):  # never next to a solved pose
            self.single(k)
        self._analyse(analysis)

    def _waves(self, graph: list, candidates: np.ndarray) -> None:
        """Breadth-first waves: every candidate next to a seed, seeded from it, solved together; a
        pose that fails goes to the single-pose API."""
        candidates = candidates.copy()
        while True:
            frontier, seeds = [], []
            for k in np.flatnonzero(candidates):
                nb = graph[k]
                good = nb[self.seed[nb]] if len(nb) else nb
                if len(good):
                    frontier.append(k)
                    seeds.append(int(good[0]))
            if not frontier:
                return
            frontier, seeds = np.array(frontier), np.array(seeds)
            ok = self._solve(frontier, seeds)
            candidates[frontier] = False
            for k in frontier[~ok]:
                self.single(k)

    def _solve(self, idx: np.ndarray, seeds: np.ndarray) -> np.ndarray:
        """Assemble poses ``idx`` together, each from the state of its seed; they become seeds."""
        ok = np.zeros(len(idx), dtype=bool)
        for a in range(0, len(idx), SUB_BATCH):
            i, s = idx[a:a + SUB_BATCH], seeds[a:a + SUB_BATCH]
            if not len(i):
                continue
            sol = self.kin.solve(self.state.take(s), {k: (R[i], p[i]) for k, (R, p) in self.job.targets.items()})
            g = i[sol.ok]
            self.state.qj[g], self.state.Rb[g], self.state.pb[g] = (sol.state.qj[sol.ok], sol.state.Rb[sol.ok],
                                                                  sol.state.pb[sol.ok])
            self.solved[g] = self.seed[g] = True
            self.res[g] = sol.residual[sol.ok]
            ok[a:a + SUB_BATCH] = sol.ok
        return ok

    def _analyse(self, analysis: StackedAnalysis) -> None:
        """K and the wrench of the poses the stacked kinematics assembled (the stacked Eq. 2.43 / 6.2);
        a pose it cannot analyse (singular, not finite) goes to the single-pose API."""
        idx = np.flatnonzero(self.solved & ~self.done)
        for a in range(0, len(idx), SUB_BATCH):
            i = idx[a:a + SUB_BATCH]
            st = self.state.take(i)
            out = analysis(self.kin.placements(st), st, {k: (R[i], p[i]) for k, (R, p) in self.job.targets.items()})
            q = self.kin.q(st)
            for good in np.flatnonzero(out.ok):
                self._store(i[good], out.K[good], out.wrench[good], self.res[i[good]], q[good], BATCHED)
            for k in i[~out.ok]:
                self.single(k)


def _probe_axes(mech) -> tuple:
    from ..statics.subspace import declared_axes
    return declared_axes(mech)


# ----------------------------------------------------------------------------- the map


def _assemble_map(mech, axes, jobs, outcome, N, specs, grid, options, route, why) -> StiffnessMap:
    n = len(axes)
    K = np.full((N, n, n), np.nan)
    W = np.full((N, n), np.nan)
    residual = np.full(N, np.nan)
    q = np.full((N, mech.model.nq), np.nan)
    reason = [INTERRUPTED] * N
    routes = np.zeros(N, dtype=np.int8)
    for job, res in zip(jobs, outcome.results):
        if res is None:
            continue
        i = job.index
        K[i], W[i], residual[i], q[i], routes[i] = res.K, res.wrench, res.residual, res.q, res.routes
        for k, r in zip(i, res.reason):
            reason[k] = r
    reachable = (routes != NOT_COMPUTED) & np.isfinite(K).all(axis=(1, 2))
    for k in np.flatnonzero(reachable):
        reason[k] = ""
    values, units = evaluate(specs, K, reachable, mech, axes)
    loads = options["loads"].describe() if options["loads"] else {}
    text = f"{route} ({why})"
    notes = ()
    if outcome.partial:
        notes = (f"partial: interrupted after {int((routes != NOT_COMPUTED).sum())} of {N} poses",)
    return StiffnessMap(mech.files, tuple(axes), K, W, residual, q, reachable, tuple(reason), values, units, routes,
                        text, options["loading"], options["structural"], options["frame"], loads, options["hold"], grid,
                        grid.coordinates() if grid is not None else {}, outcome.partial, notes)
