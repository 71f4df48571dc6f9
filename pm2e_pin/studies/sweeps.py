"""Design sweeps: the same workspace map for every design of a grid of model parameters (``pm2e sweep``).

A design is the model with some parameters changed (:mod:`pm2e_pin.model.overrides`: joint
stiffness and rest values, beams' and flexures' material and section, joint origins). For each
design of the Cartesian product of the varied parameters' values, the workspace grid is mapped
(:func:`.maps.stiffness_map`) and each metric reduced to its worst and its mean value over the
reachable grid points (:meth:`.metrics.Metric.worst`: the least stiffness, the largest compliance,
deflection or condition number). The best design has the best worst value of the first metric among
the designs that reach the most grid points. Designs are independent tasks: here, or on Dask.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import Pm2eError
from ..statics.options import AnalysisOptions, options_or_keywords
from ..model.overrides import Design, ParameterError
from .grids import check_size, make_grid, parse_range
from .maps import stiffness_map
from .map_routes import INTERRUPTED
from .metrics import MetricError, parse_metrics, split_metrics
from .scaleout import Interrupted, progress_bar, run_chunks

#: the bytes a sweep keeps a design (its job, parameters, result and row: 1.35 kB measured with
#: tracemalloc for two parameters and two metrics), against the memory budget of :func:`.grids.check_size`
DESIGN_BYTES = 2048


@dataclass(frozen=True)
class Varied:
    """One ``--vary NAME[,NAME...]=START:STOP:N``: the parameters it sets (resolved), their unit, the values."""

    name: str  # as given
    names: tuple  # the parameters it sets, all to the same value
    unit: str
    values: np.ndarray


def parse_vary(design: Design, text: str, base: dict) -> Varied:
    name, sep, spec = (s.strip() for s in text.rpartition("="))
    if not sep or not name:
        raise ParameterError(None, "--vary", f"'{text}' is not NAME=START:STOP:N")
    span = parse_range(spec, f"--vary: {name}")
    check_size(span.n, DESIGN_BYTES, "--vary", "design")
    values = span.values()
    patterns = [s.strip() for s in name.split(",") if s.strip()]
    resolved = {}
    for v in (values[0], values[-1]):  # both ends must be allowed (a positive stiffness, ...)
        resolved = design.resolve([(p, v) for p in patterns], "--vary")
    params = design.parameters()
    units = {params[n].unit for n in resolved}
    if len(units) > 1:
        raise ParameterError(None, "--vary", f"'{name}' sets parameters of different units "
                             f"({', '.join(sorted(units))})")
    clash = sorted(set(resolved) & set(base))
    if clash:
        raise ParameterError(None, "--vary", f"'{clash[0]}' is also given by --set")
    return Varied(name, tuple(resolved), units.pop(), values)


@dataclass(frozen=True, eq=False)
class SweepJob:
    design: Design
    values: dict  # parameter name -> value (the --set ones and the design's)
    grid: str
    fixed: str | None
    pose: str | None
    metrics: tuple
    options: AnalysisOptions
    route: str = "auto"  # of the map (stiffness_map)
    chunk_size: int | None = None


@dataclass(frozen=True)
class DesignResult:
    worst: dict
    mean: dict
    reachable: int
    reason: str


def sweep_design(job: SweepJob, progress=None) -> DesignResult:
    """One design: its mechanism, its map over the grid, each metric's worst and mean. A map cut
    short by Ctrl-C raises :class:`~.scaleout.Interrupted`: a design is done whole or not at all."""
    try:
        mech = job.design.mechanism(job.values)
        grid = make_grid(mech, job.grid, job.fixed, job.pose, "--over", len(job.metrics))
        m = stiffness_map(mech, grid, job.options, metrics=list(job.metrics), route=job.route,
                          chunk_size=job.chunk_size, progress=False)
    except Pm2eError as exc:
        if isinstance(exc, (ParameterError, MetricError)):  # the options, not the design
            raise
        reason = exc.problem if exc.element is None else f"{exc.element}: {exc.problem}"
        return DesignResult({}, {}, 0, f"design not analysed: {reason}")
    if m.partial:
        raise Interrupted(None)
    specs = {s.name: s for s in parse_metrics(mech, list(job.metrics))}
    worst = {n: specs[n].worst(m.metrics[n][m.reachable]) for n in job.metrics}
    mean = {n: specs[n].mean(m.metrics[n][m.reachable]) for n in job.metrics}
    reachable = int(m.reachable.sum())
    result = DesignResult(worst, mean, reachable, "" if reachable else "no grid point is reachable")
    if progress is not None:
        try:
            progress(1)
        except KeyboardInterrupt:  # while the bar is drawn: the design is done
            raise Interrupted(result) from None
    return result


@dataclass(frozen=True, eq=False)
class Sweep:
    """Per design (the last parameter varies fastest): the parameters' values, each metric's worst and
    mean over the workspace, the reachable grid points; the best design's index."""

    parameters: tuple  # Varied
    values: dict  # varied name -> value per design
    axis_values: dict  # varied name -> its values
    metric_names: tuple
    units: dict
    worst: dict
    mean: dict
    reachable: np.ndarray
    points: int
    reason: tuple
    best: int | None
    loading: str
    grid_text: str
    chart_text: str
    base: dict = field(default_factory=dict)  # the --set values every design starts from
    partial: bool = False

    def __len__(self) -> int:
        return len(self.reachable)

    def computed(self) -> int:
        """The designs mapped whole (all of them unless the sweep was interrupted)."""
        return sum(1 for r in self.reason if r != INTERRUPTED)

    def assignments(self, k: int) -> dict:
        """The parameters of design k, by name (the --set syntax)."""
        out = dict(self.base)
        for p in self.parameters:
            for n in p.names:
                out[n] = float(self.values[p.name][k])
        return out

    def settings(self, k: int) -> dict:
        """Design k as ``--set`` takes it: the --set values and each --vary's names or patterns."""
        out = dict(self.base)
        for p in self.parameters:
            for pattern in (s.strip() for s in p.name.split(",")):
                out[pattern] = float(self.values[p.name][k])
        return out

    def meta(self) -> dict:
        return {"parameters": [{"name": p.name, "sets": list(p.names), "unit": p.unit} for p in self.parameters],
                "metrics": list(self.metric_names), "units": dict(self.units), "points": self.points,
                "best": self.best, "loading": self.loading, "grid": self.grid_text, "pose_chart": self.chart_text,
                "base": dict(self.base), "partial": self.partial}


def check_varied_once(names: list) -> None:
    """:class:`ParameterError` naming a parameter that two ``--vary`` set."""
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(None, "--vary", f"parameter '{dup[0]}' is varied twice")


def design_sweep(design: Design, varied: list, grid: str, metrics, fixed: str | None = None, pose: str | None = None,
                 base: dict | None = None, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = True, options: AnalysisOptions | None = None, route: str = "auto",
                 chunk_size: int | None = None, **keywords) -> Sweep:
    """Map every design of the varied parameters (``["NAME=START:STOP:N", ...]`` or :class:`Varied`)
    over ``grid`` (``--grid`` syntax), with the ``options`` (an
    :class:`~pm2e_pin.statics.options.AnalysisOptions`, or its keywords), ``route`` and
    ``chunk_size`` of :func:`.maps.stiffness_map`."""
    options = options_or_keywords(options, **keywords)
    base = dict(base or {})
    params = tuple(v if isinstance(v, Varied) else parse_vary(design, v, base) for v in varied)
    if not params:
        raise Pm2eError(None, "--vary", "no parameter to vary")
    check_varied_once([p for q in params for p in q.names])
    metric_names = tuple(split_metrics(metrics) if isinstance(metrics, str) else metrics)
    mech0 = design.mechanism(base)
    specs = parse_metrics(mech0, list(metric_names))
    grid0 = make_grid(mech0, grid, fixed, pose, "--over", len(metric_names))
    check_size(math.prod(len(p.values) for p in params), DESIGN_BYTES, "--vary", "design")
    mesh = np.meshgrid(*[p.values for p in params], indexing="ij")
    values = {p.name: m.ravel() for p, m in zip(params, mesh)}
    D = mesh[0].size
    jobs = []
    for k in range(D):
        v = dict(base)
        for p in params:
            v.update({n: float(values[p.name][k]) for n in p.names})
        jobs.append(SweepJob(design, v, grid, fixed, pose, metric_names, options, route, chunk_size))
    with progress_bar(progress, D, "design", "sweep") as bar:
        outcome = run_chunks(sweep_design, jobs, [1] * D, workers, scheduler, bar)
    worst = {n: np.full(D, np.nan) for n in metric_names}
    mean = {n: np.full(D, np.nan) for n in metric_names}
    reachable = np.zeros(D, dtype=int)
    reason = [INTERRUPTED] * D
    for k, r in enumerate(outcome.results):
        if r is None:
            continue
        reason[k] = r.reason
        reachable[k] = r.reachable
        for n in r.worst:
            worst[n][k], mean[n][k] = r.worst[n], r.mean[n]
    first = specs[0]
    best = None
    most = reachable.max(initial=0)
    if most > 0:
        candidates = [k for k in range(D) if reachable[k] == most and not np.isnan(worst[first.name][k])]
        if candidates:
            score = np.array([worst[first.name][k] for k in candidates])
            if first.better == "higher":
                best = candidates[int(np.argmax(score))]
            else:
                best = candidates[int(np.argmin(np.abs(score) if first.better == "magnitude" else score))]
    return Sweep(params, values, {p.name: p.values for p in params}, metric_names, {s.name: s.unit for s in specs},
                 worst, mean, reachable, grid0.size, tuple(reason), best, options.loading,
                 grid0.describe(), grid0.chart.describe(), base, outcome.partial)
