"""Computing one chunk of a map by its route (:mod:`.maps`' docstring): ``batched``, the poses
assembled together (:mod:`pm2e_pin.kinematics.batched`) and K from the batched Eq. 2.43 / 6.2
(:mod:`pm2e_pin.statics.batched`), seeded from solved neighbours; ``per-pose``, the single-pose
API along the same traversal; and any pose the batched route cannot do through the single-pose API.
"""
from __future__ import annotations


import numpy as np
import pinocchio as pin

from ..errors import Pm2eError, PoseError, SingularityError
from ..kinematics.assembly import Configuration, assemble, detached
from ..kinematics.batched import BatchedMechanism, State
from ..kinematics.batched_assembly import solve
from ..model.poses import Pose
from ..statics.batched import BatchedAnalysis
from ..statics.cartesian import stiffness
from ..statics.batched_tangent import BatchedTangent
from .scaleout import Interrupted
from .map_chunks import ChunkResult, MapJob


NOT_COMPUTED, BATCHED, PER_POSE = 0, 1, 2  # a pose's route (StiffnessMap.routes)

INTERRUPTED = "not computed (interrupted)"
SUB_BATCH = 2048  # poses solved together at most (memory)


def compute_chunk(job: MapJob, progress=None) -> ChunkResult:
    """K, wrench, residual, q, reason and route of every pose of a chunk (the routes of :mod:`.maps`' docstring).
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
            m = len(probe_axes(self.mech))
            self.K, self.W = np.full((self.n, m, m), np.nan), np.full((self.n, m), np.nan)
        return ChunkResult(self.K, self.W, self.residual, self.q, self.reason, self.routes)

    def pose(self, k: int) -> Pose:
        if self.job.poses is not None:
            return self.job.poses[k]
        return Pose({name: pin.SE3(R[k], p[k]) for name, (R, p) in self.job.targets.items()})

    def _store(self, k, K: np.ndarray, W: np.ndarray, residual, q: np.ndarray, route: int) -> None:
        """The results of pose k (or of the poses of the index array k: K, W, residual and q stacked)."""
        if self.K is None:
            shape = K.shape[1:] if np.ndim(k) else K.shape
            self.K = np.full((self.n,) + shape, np.nan)
            self.W = np.full((self.n,) + shape[:1], np.nan)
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
            res = stiffness(self.mech, cfg, self.job.options)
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
        # exact: the elastic equilibria take the time, and numba's hundred megabytes of code would take a
        # 10,000-pose exact map over its memory budget (docs/maps.md); the assembly stays with numpy
        self.kin = kin = BatchedMechanism(mech, may_compile=job.options.loading != "exact")
        analysis = (BatchedTangent(mech, job.options) if job.options.loading == "exact" else
                    BatchedAnalysis(kin, job.options))
        self.state = State(np.zeros((n, len(kin.coordinates))), np.zeros((n, len(kin.bodies), 3, 3)),
                           np.zeros((n, len(kin.bodies), 3)))
        self.seed = np.zeros(n, dtype=bool)  # a solved configuration, usable as a seed
        self.solved = np.zeros(n, dtype=bool)  # assembled by the batched kinematics, K still to compute
        self.res = np.zeros(n)
        root = None
        for k in self._roots():
            cfg = self.single(k)
            if cfg is not None:
                root, self.reference_local = k, cfg.reference_local
                break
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
            keys = self.job.keys
            for k in np.flatnonzero(candidates):
                nb = graph[k]
                good = nb[self.seed[nb]] if len(nb) else nb
                if len(good):  # the nearest solved neighbour in pose space
                    frontier.append(k)
                    seeds.append(int(good[np.argmin(np.linalg.norm(keys[good] - keys[k], axis=1))]))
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
            sol = solve(self.kin, self.state.take(s), {k: (R[i], p[i]) for k, (R, p) in self.job.targets.items()})
            g = i[sol.ok]
            self.state.qj[g], self.state.Rb[g], self.state.pb[g] = (sol.state.qj[sol.ok], sol.state.Rb[sol.ok],
                                                                  sol.state.pb[sol.ok])
            self.solved[g] = self.seed[g] = True
            self.res[g] = sol.residual[sol.ok]
            ok[a:a + SUB_BATCH] = sol.ok
        return ok

    def _analyse(self, analysis) -> None:
        """K and the wrench of the poses the batched kinematics assembled (the batched Eq. 2.43 / 6.2, or
        the batched elastic equilibrium for ``exact``);
        a pose it cannot analyse (singular, not finite) goes to the single-pose API."""
        idx = np.flatnonzero(self.solved & ~self.done)
        batch = getattr(analysis, "batch", SUB_BATCH)
        for a in range(0, len(idx), batch):
            i = idx[a:a + batch]
            st = self.state.take(i)
            q = self.kin.q(st)
            ees = {k: (R[i], p[i]) for k, (R, p) in self.job.targets.items()}
            out = (analysis(q, ees, self.reference_local) if isinstance(analysis, BatchedTangent) else
                   analysis(self.kin.placements(st), st, ees))
            good = np.flatnonzero(out.ok)
            self._store(i[good], out.K[good], out.wrench[good], self.res[i[good]], q[good], BATCHED)
            for k in i[~out.ok]:
                self.single(k)


def probe_axes(mech) -> tuple:
    from ..statics.subspace import declared_axes
    return declared_axes(mech)
