"""Workspace stiffness maps: K, the wrench and metrics at many poses (:func:`stiffness_map`).

A map takes a grid of the mechanism's pose chart (:mod:`.grids`) or a sequence of poses and returns
arrays, never per-pose Pinocchio data: ``K`` (N x n x n, in the order of ``axes``), ``wrench``
(N x n), ``residual`` (N), ``q`` (N x nq), ``reachable`` (N) with a ``reason`` for every pose that
is not, and the requested metrics by name (:mod:`.metrics`). Memory is linear in N (about
8 (n^2 + n + nq + 2) bytes a pose plus the metrics).

Two routes compute the same numbers:

``batched``
    For the ``thesis`` and ``none`` variants without loads (the common case): the poses are
    assembled together (:mod:`pm2e_pin.kinematics.batched`) and K follows from the batched
    Eq. 2.43 / 6.2 (:mod:`pm2e_pin.statics.batched`). Each pose is seeded from a solved neighbour:
    a coarse sub-grid is solved first by waves from the pose nearest the home pose (its points are
    at most one continuation step apart), then every other point from its nearest coarse point
    (within one continuation step of it, which :func:`pm2e_pin.kinematics.assembly.assemble` would
    take in one Newton solve), then by waves from solved neighbours (each pose from the nearest). A
    list of poses goes the same way, its neighbours and landmarks found in pose space
    (:mod:`.map_chunks`). ``exact`` without loads goes
    the same way, K from the elastic equilibrium of a batch of poses solved together
    (:mod:`pm2e_pin.statics.batched_tangent`).
``per-pose``
    Every other analysis (loads, declared end-effector directions, a redundant arm, a mechanism
    the batched kinematics does not cover):
    :func:`pm2e_pin.kinematics.assembly.assemble` from the solved neighbour and
    :func:`pm2e_pin.statics.cartesian.stiffness`, pose by pose, along the same traversal.

Any pose the batched route cannot assemble or analyse (no convergence, a joint limit, a singular
twist matrix) is handed to the single-pose API (``assemble(mech, pose)`` from the home pose, then
``stiffness``), which either computes it or says why not; its message is the pose's ``reason``.
The map records which route each pose took. The map is cut into chunks of poses that are solved
independently (each from the home pose), so that the result does not depend on who computes the
chunks (:mod:`.scaleout`: here, or on Das
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import Pm2eError, PoseError, SingularityError
from ..kinematics.assembly import assemble, home_configuration, mechanism_size
from ..kinematics.batched import NotBatchable, BatchedMechanism
from ..model.mechanism import Mechanism
from ..model.poses import Pose, named_pose
from ..statics.batched import BatchedAnalysis, check_batchable
from ..statics.batched_tangent import BatchedTangent
from ..statics.cartesian import stiffness
from ..statics.options import AnalysisOptions, options_or_keywords
from .grids import Grid
from .pose_lists import PoseList
from .metrics import evaluate, parse_metrics
from .scaleout import progress_bar, run_chunks
from .map_chunks import make_chunks
from .map_routes import BATCHED, INTERRUPTED, NOT_COMPUTED, PER_POSE, compute_chunk, probe_axes


ROUTES = ("auto", "batched", "per-pose")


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
    grid: Grid | PoseList | None = None  # the grid or the pose list mapped (None: Pose objects)
    coordinates: dict = field(default_factory=dict)  # name -> (N) chart coordinates (a grid's, a list's)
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


def stiffness_map(mech: Mechanism, poses, options: AnalysisOptions | str | None = None, *, metrics=(),
                  route: str = "auto", workers: int | None = None, scheduler: str | None = None,
                  progress: bool = True, chunk_size: int | None = None, **keywords) -> StiffnessMap:
    """K, the wrench and ``metrics`` (names, :mod:`.metrics`) at every pose of ``poses``: a
    :class:`~pm2e_pin.studies.grids.Grid`, a :class:`~pm2e_pin.studies.pose_lists.PoseList` (poses by
    coordinates, ``pm2e map --poses``) or a sequence of :class:`~pm2e_pin.model.poses.Pose` (or pose
    names), with the ``options`` of :func:`pm2e_pin.statics.cartesian.stiffness` (an
    :class:`~pm2e_pin.statics.options.AnalysisOptions`, or as a shorthand its keywords:
    ``loading="exact", loads=...``; not both).

    ``route``: ``auto`` (batched where it covers the analysis), ``batched`` (an error where it
    does not) or ``per-pose``. ``workers``/``scheduler``: run the chunks on Dask
    (:mod:`.scaleout`). A KeyboardInterrupt returns the chunks done so far, ``partial=True``.
    """
    options = options_or_keywords(options, **keywords)
    if route not in ROUTES:
        raise Pm2eError(None, "route", f"'{route}' is not one of {', '.join(ROUTES)}")
    specs = parse_metrics(mech, metrics)
    chosen, why = _choose_route(mech, options, route)
    grid = poses if isinstance(poses, Grid) else None
    listed = None
    if grid is not None:
        targets = grid.placements()
        N = grid.size
    elif isinstance(poses, PoseList):  # poses by coordinates, as listed (pm2e map --poses)
        targets = poses.placements()
        N = poses.size
    else:
        listed = [named_pose(mech, p) if isinstance(p, str) else p for p in poses]
        N = len(listed)
        targets = _pose_targets(mech, listed)
        if targets is None:
            chosen, why = "per-pose", "poses given by joint values (or with joint seeds) are assembled pose by pose"
    if N == 0:
        raise Pm2eError(mech.files, "poses", "no pose to map")
    home = home_configuration(mech)
    probe = grid.base if grid is not None else poses.pose(0) if isinstance(poses, PoseList) else listed[0]
    axes = _probe(mech, probe, options)
    size = mechanism_size(mech, home.q)
    jobs = make_chunks(mech, grid, targets, listed, N, chosen, options, home, size, chunk_size)
    with progress_bar(progress, N, "pose", "map") as bar:
        outcome = run_chunks(compute_chunk, jobs, [len(j.index) for j in jobs], workers, scheduler, bar)
    return _assemble_map(mech, axes, jobs, outcome, N, specs, poses if isinstance(poses, PoseList) else grid,
                         options, chosen, why)


def _choose_route(mech, options: AnalysisOptions, route: str) -> tuple[str, str]:
    if route == "per-pose":
        return "per-pose", "asked for"
    try:
        if options.loading == "exact":
            BatchedTangent(mech, options)
            BatchedMechanism(mech)
            return "batched", ("the poses assembled together, the elastic equilibrium solved for a batch of them "
                               "(exact)")
        check_batchable(mech, options)
        BatchedAnalysis(BatchedMechanism(mech), options)
    except NotBatchable as exc:
        if route == "batched":
            raise Pm2eError(mech.files, "route", f"the batched route does not cover this analysis: {exc}") from None
        return "per-pose", str(exc)
    return "batched", "the batched Eq. 2.43 / 6.2 (thesis and none variants)"


def _probe(mech: Mechanism, pose: Pose, options: AnalysisOptions) -> tuple:
    """The analysis at one pose through the single-pose API, before any map: what is wrong with the
    model or the options (not with a pose) is raised here, once. Returns K's axes."""
    try:
        cfg = assemble(mech, pose)
        return tuple(stiffness(mech, cfg, options).axes)
    except (PoseError, SingularityError):  # the base pose itself may be out of reach: the axes without it
        return probe_axes(mech)


def _pose_targets(mech, poses: list) -> dict | None:
    """End-effector name -> (R, p) of every pose; None if some pose is given by joint values or carries
    joint seeds (those are assembled as the single-pose API does, from their seeds)."""
    if any(p.joints or any(n not in p.ee for n in mech.end_effectors) for p in poses):
        return None
    return {name: (np.array([p.ee[name].rotation for p in poses]), np.array([p.ee[name].translation for p in poses]))
            for name in mech.end_effectors}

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
    loads = options.loads.describe() if options.loads else {}
    text = f"{route} ({why})"
    notes = ()
    if outcome.partial:
        notes = (f"partial: interrupted after {int((routes != NOT_COMPUTED).sum())} of {N} poses",)
    return StiffnessMap(mech.files, tuple(axes), K, W, residual, q, reachable, tuple(reason), values, units, routes,
                        text, options.loading, options.structural, options.frame, loads, options.hold, grid,
                        grid.coordinates() if grid is not None else {}, outcome.partial, notes)
