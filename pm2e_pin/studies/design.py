"""Stiffness-driven dimensional synthesis: :func:`design` (``pm2e design``) solves a design problem
(:mod:`.design_problem`) by SLSQP from several starts (:mod:`.pareto`: two objectives).

Each start (:func:`run_start`) minimises over z = (u, t), u the parameters scaled to [0, 1] and t
the epigraph variable of a worst-case objective (scaled by the objective's value at the file's
design): ``max worst M`` is min -t subject to M_i(x) / s - t >= 0 at every pose i, ``mean M`` the
mean itself; a constraint is one row (a mean) or one row per pose (a worst case), scaled by its
bound. The rows' gradients come from :func:`.gradients.central_differences` of the metrics at every
pose (2 maps per parameter). A trial design SLSQP asks for that cannot be scored (a pose lost) gets
every constraint row at -1 - (the share of poses lost): its line search then steps back. Every
design analysed at a point SLSQP asked for is a candidate: the answer of a start is the best
feasible one (its objective), or the least-violating one. The starts are independent tasks
(:func:`.scaleout.run_chunks`: here, or on Dask, with the same answer); with fewer starts than
workers, the starts run here and each gradient's designs are the tasks (:func:`.scaleout.spread`),
the same designs computed by the same code: the same answer.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.mechanism import Mechanism
from ..model.overrides import Design, ParameterError
from ..statics.options import AnalysisOptions, options_or_keywords
from .design_problem import (ACTIVE, MAX_ITERATIONS, TOLERANCE, Bound, DesignError, Evaluation, Goal, Problem,
                             aggregates, better, parse_bound, parse_constraint, parse_objective, violation)
from .gradients import central_differences
from .scaleout import Interrupted, progress_bar, run_chunks, run_here, spread, spreading
from .sweeps import check_varied_once

__all__ = ["design", "DesignResult", "make_problem"]

#: a start that converged to within this fraction of the answer's objective makes the answer converged
CONVERGED = 1e-6


@dataclass(frozen=True, eq=False)
class Candidate:
    """A design analysed during a start: x, its objectives' and constraints' values, its violation."""

    x: np.ndarray
    objectives: list
    constraints: list
    violation: float
    reason: str = ""


@dataclass(frozen=True, eq=False)
class StartResult:
    u0: np.ndarray
    best: Candidate | None
    success: bool
    message: str
    iterations: int
    evaluations: int
    history: list  # per iteration: (the first objective, the violation) of the iterate
    stopped: bool = False


@dataclass(frozen=True, eq=False)
class StartJob:
    problem: Problem
    u0: np.ndarray
    scales: tuple  # the objective's, then each constraint's
    points: int  # the grid's poses


class _Search:
    """The SLSQP formulation of one start (module docstring), with the analyses cached by point."""

    def __init__(self, job: StartJob):
        self.p, self.job = job.problem, job
        self.fscale, self.cscales = job.scales[0], list(job.scales[1:])
        self.goal = self.p.objectives[0]
        self.epigraph = self.goal.aggregate == "worst"
        self.width = np.array([b.hi - b.lo for b in self.p.bounds])
        self.cache: dict = {}
        self.candidates: list[Candidate] = []
        self.evaluations = 0
        self.history: list = []
        self.last = None  # the last scored point's objective
        N = job.points
        rows = (2 * N if self.goal.metric.better == "magnitude" else N) if self.epigraph else 0
        for c in self.p.constraints:
            rows += 1 if c.aggregate == "mean" else (2 * N if c.metric.better == "magnitude" else N)
        self.rows = rows

    def metrics_vector(self, ev: Evaluation) -> np.ndarray:
        return np.concatenate([ev.values[n] for n in self.p.metric_names])

    def point(self, u: np.ndarray) -> Evaluation:
        """The analysis at u, cached (a candidate)."""
        key = np.clip(u, 0, 1).tobytes()
        if key in self.cache:
            return self.cache[key][0]
        x = self.p.x(u)
        ev = self.p.evaluate(x)
        self.evaluations += 1
        objectives, constraints = aggregates(self.p, ev)
        self.candidates.append(Candidate(x, objectives, constraints, violation(self.p, ev, self.cscales), ev.reason))
        self.cache[key] = [ev, None]
        return ev

    def gradient(self, u: np.ndarray) -> np.ndarray:
        """The metrics' Jacobian per u at a scored design, by central differences (asked for only at the
        points SLSQP accepts, not at the trial points of its line search), cached."""
        ev = self.point(u)
        entry = self.cache[np.clip(u, 0, 1).tobytes()]
        if entry[1] is None:
            x = ev.x
            steps = [b.step(v) for b, v in zip(self.p.bounds, x)]
            J, n = central_differences(lambda xx: metrics_at(self.p, xx), x, steps, self.metrics_vector(ev),
                                       [b.lo for b in self.p.bounds], [b.hi for b in self.p.bounds],
                                       many=lambda points: spread(metrics_at, self.p, points))
            self.evaluations += n
            entry[1] = np.nan_to_num(J) * self.width  # per unit of u; a column no side could give: 0
        return entry[1]

    def _rows(self, values: dict, J: np.ndarray | None, t: float):
        """The constraint rows c(z) >= 0 and their Jacobian (per z) at a scored design."""
        rows, grads = [], []
        N = len(next(iter(values.values())))
        offset = {n: k * N for k, n in enumerate(self.p.metric_names)}
        P = len(self.p.bounds)
        extra = 1 if self.epigraph else 0

        def block(name):
            o = offset[name]
            return values[name], (J[o:o + N] if J is not None else np.zeros((N, P)))

        def add(v, g, dt=0.0):
            rows.append(np.atleast_1d(v))
            G = np.atleast_2d(g)
            if extra:
                G = np.hstack([G, np.full((G.shape[0], 1), dt)])
            grads.append(G)

        if self.epigraph:
            m, g = block(self.goal.metric.name)
            s = self.fscale
            if self.goal.metric.better == "higher":
                add(m / s - t, g / s, -1.0)
            else:
                add(t - m / s, -g / s, 1.0)
                if self.goal.metric.better == "magnitude":
                    add(t + m / s, g / s, 1.0)
        for c, s in zip(self.p.constraints, self.cscales):
            m, g = block(c.metric.name)
            if c.aggregate == "mean":
                v, dv = c.of(m), g.mean(axis=0)
                add((v - c.value) / s if c.op == ">=" else (c.value - v) / s, (dv if c.op == ">=" else -dv) / s)
            elif c.op == ">=":
                add((m - c.value) / s, g / s)
            else:
                add((c.value - m) / s, -g / s)
                if c.metric.better == "magnitude":
                    add((c.value + m) / s, g / s)
        return np.concatenate(rows), np.vstack(grads)

    def values(self, z: np.ndarray):
        """(fun, cons) at z; at a design that cannot be scored, the last scored fun with every row violated
        (-1 - the share of poses lost)."""
        u = z[:len(self.p.bounds)]
        t = z[-1] if self.epigraph else 0.0
        ev = self.point(u)
        if not ev.ok:
            share = 1 - ev.reachable / ev.points if ev.points else 1.0
            return (self.last if self.last is not None else 0.0), -np.ones(self.rows) * (1 + share)
        sign = -1.0 if self.goal.sense == "max" else 1.0
        fun = sign * (t if self.epigraph else self.goal.of(ev.values[self.goal.metric.name]) / self.fscale)
        cons = self._rows(ev.values, None, t)[0] if self.epigraph or self.p.constraints else np.zeros(0)
        self.last = fun
        return fun, cons

    def jacobians(self, z: np.ndarray):
        """(grad, jac) at z (zero where the design cannot be scored: SLSQP only asks at points it accepts)."""
        u = z[:len(self.p.bounds)]
        t = z[-1] if self.epigraph else 0.0
        ev = self.point(u)
        rows = self.rows
        if not ev.ok:
            return np.zeros(len(z)), np.zeros((rows, len(z)))
        J = self.gradient(u)
        sign = -1.0 if self.goal.sense == "max" else 1.0
        grad = np.zeros(len(z))
        if self.epigraph:
            grad[-1] = sign
        else:
            k = self.p.metric_names.index(self.goal.metric.name)
            grad[:len(u)] = sign * J[k * ev.points:(k + 1) * ev.points].mean(axis=0) / self.fscale
        jac = self._rows(ev.values, J, t)[1] if rows else np.zeros((0, len(z)))
        return grad, jac

    def z0(self, u0: np.ndarray) -> np.ndarray:
        if not self.epigraph:
            return u0.copy()
        ev = self.point(u0)
        t0 = self.goal.of(ev.values[self.goal.metric.name]) / self.fscale if ev.ok else 0.0
        return np.append(u0, t0)

    def best(self) -> Candidate | None:
        feasible = [c for c in self.candidates if c.violation == 0]
        if feasible:
            best = feasible[0]
            for c in feasible[1:]:
                if better(self.goal.sense, c.objectives[0], best.objectives[0]):
                    best = c
            return best
        return min(self.candidates, key=lambda c: c.violation, default=None)


def metrics_at(problem: Problem, x: np.ndarray) -> np.ndarray | None:
    """The metrics at every pose of design x, batched (None: it cannot be scored): a point of a gradient."""
    e = problem.evaluate(x)
    return np.concatenate([e.values[n] for n in problem.metric_names]) if e.ok else None


def run_start(job: StartJob, progress=None) -> StartResult:
    """One start of SLSQP (module docstring). Ctrl-C raises :class:`~.scaleout.Interrupted` with the
    best design so far."""
    from scipy.optimize import minimize
    search = _Search(job)
    nit = 0

    def callback(z):
        nonlocal nit
        nit += 1
        ev = search.point(z[:len(job.problem.bounds)])
        if ev.ok:
            search.history.append((aggregates(job.problem, ev)[0][0], violation(job.problem, ev, search.cscales)))

    try:
        z0 = search.z0(job.u0)
        P = len(job.problem.bounds)
        bounds = [(0.0, 1.0)] * P + ([(None, None)] if search.epigraph else [])
        ev0 = search.point(job.u0)
        if ev0.ok:
            search.history.append((search.candidates[0].objectives[0], search.candidates[0].violation))
        constraints = []
        if search.rows:
            constraints = [{"type": "ineq", "fun": lambda z: search.values(z)[1],
                            "jac": lambda z: search.jacobians(z)[1]}]
        res = minimize(lambda z: search.values(z)[0], z0, jac=lambda z: search.jacobians(z)[0],
                       method="SLSQP", bounds=bounds, constraints=constraints, callback=callback,
                       options={"maxiter": MAX_ITERATIONS, "ftol": TOLERANCE})
    except KeyboardInterrupt:
        raise Interrupted(StartResult(job.u0, search.best(), False, "interrupted", nit, search.evaluations,
                                      search.history, True)) from None
    search.point(res.x[:P])  # the final iterate is a candidate
    out = StartResult(job.u0, search.best(), bool(res.success), str(res.message), int(res.nit), search.evaluations,
                      search.history)
    if progress is not None:
        try:
            progress(1)
        except KeyboardInterrupt:
            raise Interrupted(out) from None
    return out


# ----------------------------------------------------------------------------- the result


@dataclass(frozen=True, eq=False)
class DesignResult:
    """The answer of :func:`design`; :meth:`as_json` gives the keys of ``pm2e design --json``."""

    problem: Problem
    status: str  # "optimal", "infeasible" or "stopped"
    x: np.ndarray | None  # the design (None: no design analysed)
    objectives: list
    constraints: list
    violation: float
    start_x: np.ndarray
    start: Candidate | None
    starts: list  # StartResult (None: not run)
    units: dict
    converged: bool = False
    notes: tuple = field(default_factory=tuple)
    points: int = 0  # the grid's poses

    def grid_points(self) -> int:
        return self.points

    @property
    def iterations(self) -> int:
        return sum(s.iterations for s in self.starts if s is not None)

    @property
    def evaluations(self) -> int:
        return sum(s.evaluations for s in self.starts if s is not None) + 1

    @property
    def parameters(self) -> dict:
        return {b.name: float(v) for b, v in zip(self.problem.bounds, self.x)} if self.x is not None else {}

    def assignments(self) -> dict:
        """The resolved parameters of the answer (the --set ones too): the changes of its model file."""
        return self.problem.assignments(self.x)

    def constraint_rows(self) -> list:
        out = []
        for g, v in zip(self.problem.constraints, self.constraints):
            met = math.isfinite(v) and (v >= g.value if g.op == ">=" else v <= g.value)
            scale = abs(g.value) or 1.0
            active = math.isfinite(v) and abs(v - g.value) <= ACTIVE * scale
            out.append({"constraint": g.text, "value": num(v), "bound": g.value, "unit": g.metric.unit,
                        "active": bool(active), "met": bool(met or active)})
        return out

    def as_json(self) -> dict:
        g = self.problem.objectives[0]
        start_obj = self.start.objectives[0] if self.start is not None else float("nan")
        return {
            "objective": {"value": num(self.objectives[0]) if self.objectives else None, "metric": g.metric.name,
                          "aggregate": g.aggregate, "sense": g.sense, "unit": g.metric.unit},
            "parameters": self.parameters,
            "units": {b.name: b.unit for b in self.problem.bounds},
            "constraints": self.constraint_rows(),
            "start": {"parameters": {b.name: float(v) for b, v in zip(self.problem.bounds, self.start_x)},
                      "objective": num(start_obj),
                      "feasible": self.start is not None and self.start.violation == 0,
                      "reason": self.start.reason if self.start is not None else ""},
            "iterations": self.iterations, "evaluations": self.evaluations, "status": self.status,
            "converged": self.converged,
            "starts": [None if s is None else {"from": {b.name: float(v) for b, v in
                                                        zip(self.problem.bounds, self.problem.x(s.u0))},
                                               "objective": num(s.best.objectives[0]) if s.best else None,
                                               "feasible": bool(s.best is not None and s.best.violation == 0),
                                               "converged": s.success, "message": s.message,
                                               "iterations": s.iterations, "evaluations": s.evaluations}
                       for s in self.starts],
            "notes": list(self.notes),
        }


def num(v):
    return float(v) if v is not None and math.isfinite(v) else None


# ----------------------------------------------------------------------------- the API


def make_problem(design: Design, vary, over, objective, constraints=(), fixed=None, pose=None, base=None,
                 options: AnalysisOptions | None = None, route: str = "auto", chunk_size: int | None = None,
                 **keywords) -> Problem:
    """The design problem of the command line's options (``vary``: ``["NAME=LO:HI", ...]``, ``over``: the
    grid, ``objective``: one or two ``'max worst kmin-trans'``, ``constraints``: ``'worst M >= V'``;
    ``options``: an :class:`~pm2e_pin.statics.options.AnalysisOptions`, or its keywords)."""
    options = options_or_keywords(options, **keywords)
    base = dict(base or {})
    if isinstance(vary, str):
        vary = [vary]
    bounds = tuple(v if isinstance(v, Bound) else parse_bound(design, v, base) for v in vary)
    if not bounds:
        raise ParameterError(None, "--vary", "no parameter to vary: give --vary NAME=LO:HI")
    check_varied_once([n for b in bounds for n in b.names])
    mech = design.mechanism(base)
    objectives = [objective] if isinstance(objective, (str, Goal)) else list(objective)
    if not 1 <= len(objectives) <= 2:
        raise DesignError(None, "--objective", "give one objective (or two, for a Pareto front)")
    goals = tuple(o if isinstance(o, Goal) else parse_objective(mech, o) for o in objectives)
    if isinstance(constraints, str):
        constraints = [constraints]
    cons = tuple(c if isinstance(c, Goal) else parse_constraint(mech, c) for c in constraints)
    return Problem(design, bounds, over, goals, cons, fixed, pose, base, options, route, chunk_size)


def as_design(model) -> Design:
    """A :class:`Design` from a Design, a model file's path, or a mechanism read from its file(s) as they
    are (a mechanism built with other roles, directions or overrides is refused: its design is not the file's)."""
    from ..formats import load_design
    if isinstance(model, Design):
        return model
    if isinstance(model, Mechanism):
        files = model.source.files
        design = load_design(files[0], extension=files[1] if len(files) > 1 else None)
        if _fingerprint(design.mechanism()) != _fingerprint(model):
            raise DesignError(model.files, None, "this mechanism differs from its model file (options such as "
                              "--joint-stiffness, --ee-directions or overrides): pass pm.load_design(FILE, ...) "
                              "instead")
        return design
    return load_design(model)


def _fingerprint(mech: Mechanism) -> tuple:
    """What a design changes or a loader option sets: the joints' roles, the end-effectors, their
    directions, the URDF and the pm2e elements."""
    roles = tuple((j.name, None if j.role is None else (j.role.role, j.role.stiffness, j.role.rest))
                  for j in mech.joints)
    ext = mech.source.extension
    return (roles, tuple((e.name, e.link) for e in mech.end_effectors.values()),
            tuple(sorted((k, tuple(v)) for k, v in mech.directions.items())), mech.source.urdf_xml,
            repr(ext.beams), repr(ext.flexures))


def _start_points(problem: Problem, starts: int, seed: int) -> tuple[np.ndarray, list]:
    """The file's design (clipped into the box; an unset value at the middle), then a seeded Latin hypercube."""
    from scipy.stats import qmc
    params = problem.design.parameters()
    x0 = []
    for b in problem.bounds:
        v = problem.base.get(b.names[0], params[b.names[0]].value)
        x0.append(0.5 * (b.lo + b.hi) if v is None else min(max(v, b.lo), b.hi))
    x0 = np.array(x0)
    points = [problem.u(x0)]
    if starts > 1:
        points += list(qmc.LatinHypercube(d=len(problem.bounds), seed=seed).random(starts - 1))
    return x0, points


def design(model, vary=(), over=None, objective=None, constraints=(), fixed: str | None = None,
           pose: str | None = None, base: dict | None = None, starts: int = 4, seed: int = 0,
           workers: int | None = None, scheduler: str | None = None, progress: bool = True,
           problem: Problem | None = None, options: AnalysisOptions | None = None, route: str = "auto",
           chunk_size: int | None = None, **keywords) -> DesignResult:
    """The best design (module docstring). ``model``: a mechanism, a :class:`Design` or a model file;
    ``vary``: ``["NAME=LO:HI", ...]``; ``over``: the workspace grid (``--grid`` syntax, or a Grid);
    ``objective``: ``'max worst kmin-trans'``; ``constraints``: ``['worst cond-trans <= 20', ...]``;
    ``options`` (an :class:`~pm2e_pin.statics.options.AnalysisOptions`, or its keywords: ``loading=``,
    ``loads=``, ...), ``route`` and ``chunk_size`` are those of :func:`.maps.stiffness_map`."""
    if problem is None:
        if over is None or objective is None:
            raise DesignError(None, "--over" if over is None else "--objective", "give the workspace grid and the "
                              "objective")
        problem = make_problem(as_design(model), vary, over, objective, constraints, fixed, pose, base, options,
                               route, chunk_size, **keywords)
    if not isinstance(starts, int) or starts < 1:
        raise DesignError(None, "--starts", f"{starts}: give at least 1 start")
    x0, points = _start_points(problem, starts, seed)
    first = problem.evaluate(x0, strict=True)  # what is wrong with the options is raised here, once
    scales = _scales(problem, first)
    jobs = [StartJob(problem, u, scales, first.points) for u in points]
    with progress_bar(progress, len(jobs), "start", "design") as bar:
        if workers is None and scheduler is None:
            outcome = run_here(run_start, jobs, [1] * len(jobs), bar)
        else:
            with spreading(workers, scheduler) as threads:  # the starts as tasks, or each gradient's designs
                run = run_chunks if len(jobs) >= threads else run_here
                outcome = run(run_start, jobs, [1] * len(jobs), progress=bar)
    return _result(problem, x0, first, scales, outcome.results, outcome.partial)


def _scales(problem: Problem, first: Evaluation) -> tuple:
    """The objective's scale (its value at the file's design, or 1) and each constraint's (its bound, or
    its value at the file's design, or 1)."""
    objectives, constraints = aggregates(problem, first)
    f = abs(objectives[0]) if first.ok and math.isfinite(objectives[0]) and objectives[0] != 0 else 1.0
    out = [f]
    for g, v in zip(problem.constraints, constraints):
        out.append(abs(g.value) if g.value != 0 else (abs(v) if math.isfinite(v) and v != 0 else 1.0))
    return tuple(out)


def _result(problem: Problem, x0, first: Evaluation, scales, results: list, partial: bool) -> DesignResult:
    objectives, constraints = aggregates(problem, first)
    start = Candidate(x0, objectives, constraints, violation(problem, first, list(scales[1:])), first.reason)
    candidates = [r.best for r in results if r is not None and r.best is not None] + [start]  # ties: a start's
    feasible = [c for c in candidates if c.violation == 0]
    sense = problem.objectives[0].sense
    if feasible:
        best = feasible[0]
        for c in feasible[1:]:
            if better(sense, c.objectives[0], best.objectives[0]):
                best = c
    else:
        best = min(candidates, key=lambda c: c.violation)
    status = "stopped" if partial else ("optimal" if feasible else "infeasible")
    scale = abs(best.objectives[0]) if best.objectives and math.isfinite(best.objectives[0]) else 0.0
    converged = any(r is not None and r.success and r.best is not None and r.best.violation == 0 == best.violation
                    and abs(r.best.objectives[0] - best.objectives[0]) <= CONVERGED * scale for r in results)
    notes = []
    if status == "optimal" and not converged:
        notes.append("no start that reached this design converged (SLSQP: "
                     + "; ".join(sorted({r.message for r in results if r is not None})) + ")")
    if status == "infeasible":
        notes.append("no design analysed meets every constraint with every pose reachable: the least-violating "
                     "design is shown" + (f" ({best.reason})" if best.reason else ""))
    units = {g.metric.name: g.metric.unit for g in problem.objectives + problem.constraints}
    return DesignResult(problem, status, best.x, best.objectives, best.constraints, best.violation, x0, start,
                        list(results), units, converged, tuple(notes), first.points)
