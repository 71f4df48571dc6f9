"""Sensitivities of K and of a metric to model parameters, and manufacturing tolerances propagated to
their spread (``pm2e sensitivity``, :func:`sensitivity`): which dimension must be precise?

At one pose, K(p) is the whole analysis (the mechanism built with the parameters p, assembled at the
pose, :func:`pm2e_pin.statics.cartesian.stiffness`); over a grid, the worst or mean of a metric
over its poses (:func:`.maps.stiffness_map`). Derivatives are central differences of the whole
analysis (:func:`.gradients.central_differences`) with the step h = STEP * |p| (h = STEP * L for a
length of value 0, L the mechanism's size; STEP rad for an angle of 0). A pattern
(``leg*_p.stiffness``) moves every parameter it matches by the same amount (they must have one value).

- dK/dp (the unit of each entry of K per the parameter's unit) and d(metric)/dp;
- the relative elasticities: (p / m) dm/dp of the metric, (p / |K|) |dK/dp| of K (Frobenius norms):
  the relative change for a relative change of p of 1 (none for a parameter of value 0);
- tolerances ``NAME=+-T``: each parameter uniform in [p - T, p + T], independent. First order: the
  standard deviation sqrt(sum_j (dm/dp_j)^2 T_j^2 / 3) and the worst-case bound sum_j |dm/dp_j| T_j
  (entry by entry for K), and each parameter's share of the variance; checked by a seeded Monte-Carlo
  run of the whole analysis (its sample standard deviation and largest deviation).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import Pm2eError
from ..model.overrides import Design, ParameterError
from ..statics.options import AnalysisOptions, options_or_keywords
from .design_problem import STEP, Goal
from .gradients import central_differences

UNIFORM = 1.0 / np.sqrt(3.0)  # the standard deviation of a uniform error in [-T, T], per T


@dataclass(frozen=True)
class Sensitive:
    """A parameter (or a pattern's parameters, moved together): its names, value, unit, step."""

    name: str
    names: tuple
    unit: str
    value: float
    step: float


def parse_params(design: Design, text, base: dict, size: float) -> list[Sensitive]:
    """``NAME,NAME2,...`` (names or patterns) as :class:`Sensitive` parameters."""
    names = [s.strip() for s in text.split(",") if s.strip()] if isinstance(text, str) else list(text)
    if not names:
        raise ParameterError(None, "--params", "give the parameters, NAME,NAME2,... ('pm2e sweep MODEL "
                             "--parameters' lists them)")
    params = design.parameters()
    out = []
    for name in names:
        resolved = list(design.resolve([(name, 1.0)], "--params"))
        values = {base.get(n, params[n].value) for n in resolved}
        units = {params[n].unit for n in resolved}
        if None in values:
            raise ParameterError(None, "--params", f"'{name}': has no value in the model (a rest value left to the "
                                 "pose): set it with --set")
        if len(values) > 1 or len(units) > 1:
            raise ParameterError(None, "--params", f"'{name}' matches parameters of different values or units: "
                                 "give them one by one")
        value, unit = values.pop(), units.pop()
        scale = abs(value) if value != 0 else (size if unit == "m" else 1.0)
        if name in [s.name for s in out]:
            raise ParameterError(None, "--params", f"'{name}' given twice")
        out.append(Sensitive(name, tuple(resolved), unit, float(value), STEP * scale))
    return out


def parse_tolerances(texts) -> dict:
    """``NAME=+-T`` (or ``NAME=T``), T > 0 in the parameter's unit: name -> T."""
    out = {}
    for text in texts or ():
        for item in filter(None, (s.strip() for s in text.split(","))):
            m = re.fullmatch(r"(.+?)=\s*(?:\+-|±)?\s*(\S+)", item)
            try:
                value = float(m.group(2)) if m else float("nan")
            except ValueError:
                value = float("nan")
            if not m or not np.isfinite(value) or value <= 0:
                raise ParameterError(None, "--tolerance", f"'{item}' is not NAME=+-T with T a positive number")
            out[m.group(1).strip()] = value
    return out


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """The result (module docstring); :meth:`as_json` gives ``pm2e sensitivity --json``."""

    params: list
    axes: tuple | None  # K's axes (at one pose)
    K: np.ndarray | None
    dK: np.ndarray | None  # (P, n, n)
    metric: str | None
    metric_unit: str
    value: float | None
    dm: np.ndarray | None  # (P)
    tolerances: dict
    first_order: dict
    monte_carlo: dict
    evaluations: int
    where: str

    def elasticity_K(self, j: int):
        p = self.params[j].value
        if self.K is None or p == 0:
            return None
        return float(p * np.linalg.norm(self.dK[j]) / np.linalg.norm(self.K))

    def elasticity(self, j: int):
        p = self.params[j].value
        if self.dm is None or p == 0 or not self.value:
            return None
        return float(p * self.dm[j] / self.value)

    def as_json(self) -> dict:
        from ..labelled import unit_of
        out = {"where": self.where, "evaluations": self.evaluations, "parameters": {}}
        if self.K is not None:
            out["axes"] = list(self.axes)
            out["K"] = self.K.tolist()
            out["K_units"] = [[unit_of(r, c) for c in self.axes] for r in self.axes]
        if self.metric is not None:
            out["metric"] = {"name": self.metric, "value": self.value, "unit": self.metric_unit}
        for j, s in enumerate(self.params):
            entry = {"sets": list(s.names), "value": s.value, "unit": s.unit, "step": s.step}
            if self.dK is not None:
                entry["dK"] = self.dK[j].tolist()
                entry["elasticity_K"] = self.elasticity_K(j)
            if self.dm is not None:
                entry["derivative"] = float(self.dm[j])
                entry["derivative_unit"] = f"({self.metric_unit}) / ({s.unit})"
                entry["elasticity"] = self.elasticity(j)
            out["parameters"][s.name] = entry
        if self.tolerances:
            out["tolerance"] = {"parameters": dict(self.tolerances), "first_order": self.first_order,
                                "monte_carlo": self.monte_carlo}
        return out


def _vector(K, m):
    return np.concatenate([K.ravel(), [m] if m is not None else []])


def sensitivity(model, params, pose=None, over=None, metric: str | None = None, aggregate: str = "worst",
                fixed: str | None = None, base: dict | None = None, tolerance=None, samples: int = 100,
                seed: int = 0, options: AnalysisOptions | None = None, **keywords) -> Sensitivity:
    """dK/dp and d(metric)/dp at ``pose`` (a name or a Pose), or d(worst|mean metric)/dp over the grid
    ``over``; ``tolerance``: ``{NAME: T}`` or ``["NAME=+-T", ...]`` (module docstring); ``options``: an
    :class:`~pm2e_pin.statics.options.AnalysisOptions`, or its keywords (``loading="exact"``, ...)."""
    options = options_or_keywords(options, **keywords)
    from ..kinematics.assembly import home_configuration, mechanism_size
    from .design import as_design
    design = as_design(model)
    base = dict(base or {})
    mech0 = design.mechanism(base)
    size = mechanism_size(mech0, home_configuration(mech0).q)
    sens = parse_params(design, params, base, size)
    tol = tolerance if isinstance(tolerance, dict) else parse_tolerances(tolerance)
    known = {s.name for s in sens}
    for name in tol:
        if name not in known:
            raise ParameterError(None, "--tolerance", f"'{name}' is not one of --params ({', '.join(known)})")
    if samples < 2 and tol:
        raise Pm2eError(None, "--samples", f"{samples}: the Monte-Carlo check needs at least 2 samples")
    if over is not None:
        if metric is None:
            raise Pm2eError(None, "--metric", "over a grid, give the metric whose worst or mean value to differentiate")
        analyse, where, unit, name = _over_grid(design, base, over, fixed, pose, metric, aggregate, options)
    else:
        analyse, where, unit, name = _at_pose(design, base, pose, metric, options, mech0)
    x0 = np.array([s.value for s in sens])

    def f(x):
        try:
            return analyse(_values(base, sens, x))
        except Pm2eError:
            return None

    center = analyse(_values(base, sens, x0))  # an error here is the user's
    J, count = central_differences(f, x0, [s.step for s in sens], center)
    count += 1
    if not np.isfinite(J).all():
        bad = sens[int(np.flatnonzero(~np.isfinite(J).all(axis=0))[0])]
        raise Pm2eError(mech0.files, "--params", f"'{bad.name}': the analysis fails on both sides of "
                        f"{bad.value:g} {bad.unit} (step {bad.step:g}): no derivative")
    n = 0 if over is not None else int(round(np.sqrt(len(center) - (metric is not None))))
    K = center[:n * n].reshape(n, n) if n else None
    dK = J[:n * n].T.reshape(len(sens), n, n) if n else None
    value = float(center[-1]) if metric is not None else None
    dm = J[-1].copy() if metric is not None else None
    first, mc = {}, {}
    if tol:
        T = np.array([tol.get(s.name, 0.0) for s in sens])
        std = np.sqrt(((J * T) ** 2).sum(axis=1)) * UNIFORM
        bound = (np.abs(J) * T).sum(axis=1)
        rng = np.random.default_rng(seed)
        draws, failed = [], 0
        for _ in range(samples):
            y = f(x0 + rng.uniform(-1.0, 1.0, len(sens)) * T)
            count += 1
            if y is None:
                failed += 1
            else:
                draws.append(y)
        draws = np.array(draws)
        if failed:
            raise Pm2eError(mech0.files, "--tolerance", f"{failed} of {samples} Monte-Carlo designs cannot be "
                            "analysed (a pose lost within the tolerances): the spread is not defined")
        mc_std = draws.std(axis=0, ddof=1)
        mc_dev = np.abs(draws - center).max(axis=0)
        if n:
            first.update(K_std=std[:n * n].reshape(n, n).tolist(), K_bound=bound[:n * n].reshape(n, n).tolist())
            mc.update(K_std=mc_std[:n * n].reshape(n, n).tolist(),
                      K_max_deviation=mc_dev[:n * n].reshape(n, n).tolist())
        if metric is not None:
            var = (J[-1] * T) ** 2 / 3
            first.update(metric_std=float(std[-1]), metric_bound=float(bound[-1]),
                         share={s.name: float(v / var.sum()) if var.sum() > 0 else 0.0
                                for s, v in zip(sens, var) if s.name in tol})
            mc.update(metric_std=float(mc_std[-1]), metric_max_deviation=float(mc_dev[-1]))
        mc.update(samples=samples, seed=seed)
    return Sensitivity(sens, _axes_of(analyse) if n else None, K, dK, name, unit, value, dm, tol, first, mc, count,
                       where)


def _values(base: dict, sens: list, x: np.ndarray) -> dict:
    out = dict(base)
    for s, v in zip(sens, x):
        out.update({n: float(v) for n in s.names})
    return out


def _axes_of(analyse):
    return analyse.axes


def _at_pose(design, base, pose, metric, options, mech0):
    """The analysis at one pose: K's entries (and the metric of K)."""
    from ..kinematics.assembly import assemble
    from ..model.poses import named_pose
    from ..statics.cartesian import stiffness
    from .metrics import parse_metrics
    spec = parse_metrics(mech0, [metric])[0] if metric is not None else None
    name = pose if isinstance(pose, str) else (pose.name if pose is not None and pose.name else mech0.home_pose)

    def analyse(values):
        mech = design.mechanism(values)
        p = named_pose(mech, pose if pose is not None else mech.home_pose) if pose is None or isinstance(pose, str) \
            else pose
        res = stiffness(mech, assemble(mech, p), options)
        K = res.K.values
        analyse.axes = tuple(res.K.rows)
        m = float(spec.values(K[None], analyse.axes)[0]) if spec is not None else None
        if m is not None and not np.isfinite(m):
            raise Pm2eError(mech.files, "--metric", f"'{spec.name}' has no finite value at the pose")
        return _vector(K, m)

    return analyse, f"pose '{name}'" if name else "the given pose", spec.unit if spec else "", \
        spec.name if spec else None


def _over_grid(design, base, over, fixed, pose, metric, aggregate, options):
    """The analysis over a grid: the worst or mean of a metric over its poses, every pose reachable."""
    from .design_problem import Problem
    from .metrics import parse_metrics
    if aggregate not in ("worst", "mean"):
        raise Pm2eError(None, "--aggregate", f"'{aggregate}' is not worst or mean")
    spec = parse_metrics(design.mechanism(base), [metric])[0]
    goal = Goal(f"{aggregate} {metric}", aggregate, spec)
    problem = Problem(design, (), over, (goal,), (), fixed, pose if isinstance(pose, str) else None, base, options)

    def analyse(values):
        return np.array([goal.of(_evaluate(problem, values))])

    return analyse, f"the grid {over}", spec.unit, f"{aggregate} {metric}"


def _evaluate(problem, values: dict) -> np.ndarray:
    mech = problem.design.mechanism(values)
    m = problem.stiffness_map(mech, problem.make_grid(mech))
    name = problem.metric_names[0]
    if not m.reachable.all() or not np.isfinite(m.metrics[name]).all():
        raise Pm2eError(mech.files, "--over", f"{int((~m.reachable).sum())} of {len(m)} poses unreachable or "
                        f"without a value of {name}")
    return m.metrics[name]
