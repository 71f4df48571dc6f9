"""The problem of a stiffness-driven dimensional synthesis (``pm2e design``, :func:`.design.design`):
the model parameters within bounds that give the best worst (or mean) value of a map metric over a workspace grid,
subject to constraints on other metrics, every pose of the grid reachable.

The problem (docs/design.md). The varied parameters x (``--vary NAME=LO:HI``, the names of
:mod:`pm2e_pin.model.overrides`, patterns varying together) are scaled to u = (x - LO) / (HI - LO)
in [0, 1]. A design is analysed whole: its mechanism, its map over the grid
(:func:`.maps.stiffness_map`) and the metrics m_i(x) at every pose i. The aggregates:

- ``mean METRIC``: the mean over the grid's poses, a smooth function of x;
- ``worst METRIC``: the least stiffness (the largest compliance, condition number, |entry|) over
  the poses, as an exact epigraph: ``max worst kmin-trans`` is max t subject to m_i(x) >= t at
  every pose i; ``worst kmin-trans >= V`` is m_i(x) >= V at every pose. A worst case can only be
  made better (maximise the least stiffness, bound it from below), never worse.

A design that loses a pose (unreachable, singular) or has a metric without a value there is
infeasible: it is never scored on fewer poses. SLSQP (scipy.optimize) solves the problem from
``starts`` points: the file's design (clipped into the box), then a seeded Latin hypercube
(scipy.stats.qmc). The gradients are central differences of the whole analysis, per parameter,
with the step h = STEP * max(|x|, HI - LO) (SI units; at a bound, the second-order one-sided
difference), so that every metric's derivative at every pose comes from 2 maps a parameter. The
answer is the best feasible design any start reached; without one, the least-violating design,
status ``infeasible``. Ctrl-C returns the best design so far, status ``stopped``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError, Pm2eError
from ..model.overrides import Design, ParameterError
from ..statics.options import AnalysisOptions
from .grids import Grid, GridError, make_grid
from .maps import stiffness_map
from .metrics import Metric, MetricError, parse_metrics
from .sweeps import parse_vary

#: the central-difference step, as a fraction of the parameter's scale max(|x|, HI - LO)
STEP = 1e-4
MAX_ITERATIONS = 100  # SLSQP iterations per start
TOLERANCE = 1e-9  # SLSQP's ftol on the scaled objective
FEASIBLE = 1e-6  # a constraint may miss its bound by this fraction of its scale and count as met
ACTIVE = 1e-5  # a constraint within this fraction of its bound is active
STATUSES = ("optimal", "infeasible", "stopped")


class DesignError(Pm2eError):
    """A design problem is malformed: an objective, a constraint or a bound."""


@dataclass(frozen=True)
class Bound:
    """One ``--vary NAME=LO:HI``: the parameters it sets (resolved, all to one value), unit, bounds."""

    name: str
    names: tuple
    unit: str
    lo: float
    hi: float

    def step(self, x: float) -> float:
        """The central-difference step at x (module docstring), SI units."""
        return STEP * max(abs(x), self.hi - self.lo)


def parse_bound(design: Design, text: str, base: dict) -> Bound:
    """``NAME=LO:HI`` (NAME as ``--vary`` of a sweep takes it: a name, a pattern, NAME,NAME2)."""
    name, sep, spec = (s.strip() for s in text.rpartition("="))
    parts = [s.strip() for s in spec.split(":")]
    if not sep or not name or len(parts) != 2:
        raise ParameterError(None, "--vary", f"'{text}' is not NAME=LO:HI")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise ParameterError(None, "--vary", f"'{text}': LO and HI must be numbers") from None
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ParameterError(None, "--vary", f"'{text}': LO and HI must be finite")
    if not lo < hi:
        raise ParameterError(None, "--vary", f"'{text}': LO = {lo:g} must be less than HI = {hi:g}")
    v = parse_vary(design, f"{name}={lo!r}:{hi!r}:2", base)  # the names, their unit, both ends allowed
    return Bound(v.name, v.names, v.unit, lo, hi)


@dataclass(frozen=True)
class Goal:
    """An objective (``min|max worst|mean METRIC``) or a constraint (``worst|mean METRIC <=|>= VALUE``)."""

    text: str
    aggregate: str  # "worst" or "mean"
    metric: Metric
    sense: str = ""  # an objective's "min" or "max"
    op: str = ""  # a constraint's "<=" or ">="
    value: float = float("nan")  # a constraint's bound

    def of(self, values: np.ndarray) -> float:
        """The aggregate of the metric's values at the grid's poses."""
        return self.metric.worst(values) if self.aggregate == "worst" else self.metric.mean(values)

    def describe(self) -> str:
        return self.text


def _worst_words(metric: Metric) -> str:
    return {"higher": "its least value over the grid", "lower": "its largest value over the grid",
            "magnitude": "its largest |value| over the grid"}[metric.better]


def parse_objective(mech, text: str) -> Goal:
    """``min|max worst|mean METRIC`` (METRIC: :mod:`.metrics`)."""
    parts = text.split(None, 2)
    if len(parts) != 3 or parts[0] not in ("min", "max") or parts[1] not in ("worst", "mean"):
        raise DesignError(None, "--objective", f"'{text}' is not 'min|max worst|mean METRIC' (e.g. 'max worst "
                          "kmin-trans')")
    sense, aggregate, name = parts
    metric = parse_metrics(mech, [name.strip()])[0]
    if aggregate == "worst":
        want = "max" if metric.better == "higher" else "min"
        if sense != want:
            raise DesignError(None, "--objective", f"'{text}': the worst {metric.name} is {_worst_words(metric)}; "
                              f"a design can make it better ('{want} worst {metric.name}'), or give 'mean'")
    return Goal(text, aggregate, metric, sense=sense)


CONSTRAINT = re.compile(r"^\s*(worst|mean)\s+(.+?)\s*(<=|>=)\s*(\S+)\s*$")


def parse_constraint(mech, text: str) -> Goal:
    """``worst|mean METRIC <=|>= VALUE`` (VALUE in the metric's unit)."""
    match = CONSTRAINT.match(text)
    if not match:
        raise DesignError(None, "--constraint", f"'{text}' is not 'worst|mean METRIC <=|>= VALUE' (e.g. 'worst "
                          "kmin-trans >= 500')")
    aggregate, name, op, number = match.groups()
    try:
        value = float(number)
    except ValueError:
        raise DesignError(None, "--constraint", f"'{text}': '{number}' is not a number") from None
    if not np.isfinite(value):
        raise DesignError(None, "--constraint", f"'{text}': the bound must be finite")
    metric = parse_metrics(mech, [name])[0]
    if aggregate == "worst":
        want = ">=" if metric.better == "higher" else "<="
        if op != want:
            raise DesignError(None, "--constraint", f"'{text}': the worst {metric.name} is {_worst_words(metric)}; "
                              f"bound it as 'worst {metric.name} {want} VALUE', or give 'mean'")
        if metric.better == "magnitude" and value < 0:
            raise DesignError(None, "--constraint", f"'{text}': a bound on |{metric.name}| must be >= 0")
    return Goal(text, aggregate, metric, op=op, value=value)


# ----------------------------------------------------------------------------- one design


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One design analysed: x, each metric at every pose of the grid; ``reason`` why it cannot be
    scored ("" if it can: every pose reachable, every metric with a value)."""

    x: np.ndarray
    values: dict  # metric name -> (N) values
    reachable: int
    points: int
    reason: str = ""

    @property
    def ok(self) -> bool:
        return not self.reason


@dataclass(frozen=True, eq=False)
class Problem:
    """A design problem (module docstring); picklable, so that starts run on Dask."""

    design: Design
    bounds: tuple  # Bound
    grid: object  # a --grid string (made for each design), or a Grid
    objectives: tuple  # Goal
    constraints: tuple = ()
    fixed: str | None = None
    pose: str | None = None
    base: dict = field(default_factory=dict)
    options: AnalysisOptions = field(default_factory=AnalysisOptions)  # the analysis of each map
    route: str = "auto"  # of each map (stiffness_map)
    chunk_size: int | None = None

    @property
    def metric_names(self) -> tuple:
        names = []
        for g in self.objectives + self.constraints:
            if g.metric.name not in names:
                names.append(g.metric.name)
        return tuple(names)

    def x(self, u: np.ndarray) -> np.ndarray:
        lo = np.array([b.lo for b in self.bounds])
        hi = np.array([b.hi for b in self.bounds])
        return lo + np.clip(u, 0.0, 1.0) * (hi - lo)

    def u(self, x: np.ndarray) -> np.ndarray:
        lo = np.array([b.lo for b in self.bounds])
        hi = np.array([b.hi for b in self.bounds])
        return (np.asarray(x, dtype=float) - lo) / (hi - lo)

    def assignments(self, x: np.ndarray) -> dict:
        """The resolved parameters of design x (the --set values, then the varied ones)."""
        out = dict(self.base)
        for b, v in zip(self.bounds, x):
            out.update({n: float(v) for n in b.names})
        return out

    def settings(self, x: np.ndarray) -> dict:
        """Design x as --set takes it: each --vary's name or patterns."""
        out = dict(self.base)
        for b, v in zip(self.bounds, x):
            for pattern in (s.strip() for s in b.name.split(",")):
                out[pattern] = float(v)
        return out

    def make_grid(self, mech) -> Grid:
        if isinstance(self.grid, Grid):
            return self.grid
        return make_grid(mech, self.grid, self.fixed, self.pose, "--over", len(self.metric_names))

    def stiffness_map(self, mech, grid: Grid):
        """The map of one design over the grid, with the problem's metrics, options and route."""
        return stiffness_map(mech, grid, self.options, metrics=list(self.metric_names), route=self.route,
                             chunk_size=self.chunk_size, progress=False)

    def evaluate(self, x: np.ndarray, strict: bool = False) -> Evaluation:
        """Design x analysed whole (its map over the grid). A design that cannot be built or analysed is
        an Evaluation with a reason (``strict``: an error, as for the file's design). A map cut short
        by Ctrl-C raises KeyboardInterrupt: a design is done whole or not at all."""
        x = np.asarray(x, dtype=float)
        names = list(self.metric_names)
        try:
            mech = self.design.mechanism(self.assignments(x))
            grid = self.make_grid(mech)
            m = self.stiffness_map(mech, grid)
        except (GridError, MetricError):
            raise
        except Pm2eError as exc:
            if strict or not isinstance(exc, ModelError) and exc.element in ("route", "--over"):
                raise
            reason = exc.problem if exc.element is None else f"{exc.element}: {exc.problem}"
            return Evaluation(x, {}, 0, 0, f"design not analysed: {reason}")
        if m.partial:
            raise KeyboardInterrupt
        reachable = int(m.reachable.sum())
        reason = ""
        if reachable < len(m):
            first = next(r for r in m.reason if r)
            reason = f"{len(m) - reachable} of {len(m)} poses unreachable (first: {first})"
        else:
            for n in names:
                bad = ~np.isfinite(m.metrics[n])
                if bad.any():
                    reason = f"{n} has no finite value at {int(bad.sum())} of {len(m)} poses (a free direction)"
                    break
        return Evaluation(x, {n: m.metrics[n] for n in names}, reachable, len(m), reason)


# ----------------------------------------------------------------------------- scores of a design


def aggregates(problem: Problem, ev: Evaluation) -> tuple[list, list]:
    """The objectives' and the constraints' aggregate values of a scored design (NaN if it is not)."""
    def value(g):
        return g.of(ev.values[g.metric.name]) if ev.ok else float("nan")
    return [value(g) for g in problem.objectives], [value(g) for g in problem.constraints]


def violation(problem: Problem, ev: Evaluation, scales: list) -> float:
    """How far a design is from feasible: 0 if it meets every constraint (within FEASIBLE); the sum of
    the relative shortfalls; a design that cannot be scored is worse than any that can (its share of
    poses lost, plus 1)."""
    if not ev.ok:
        return 1.0 + (1.0 - ev.reachable / ev.points if ev.points else 1.0)
    total = 0.0
    for g, s, v in zip(problem.constraints, scales, aggregates(problem, ev)[1]):
        short = (g.value - v) if g.op == ">=" else (v - g.value)
        if short > FEASIBLE * s:
            total += short / s
    return total


def better(sense: str, a: float, b: float) -> bool:
    return a > b if sense == "max" else a < b
