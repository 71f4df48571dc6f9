"""Two objectives: the Pareto front of a design problem by the epsilon-constraint method
(``pm2e design --objective A --objective B``): the first objective optimised with the second bounded
by epsilon, epsilon from the second's value at the first's optimum to its own optimum."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .design import design, num
from .design_problem import DesignError, Goal, Problem


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """The designs of the epsilon-constraint method: each optimises the first objective with the second
    bounded by epsilon (its values between the second's value at the first's optimum and its own optimum)."""

    problem: Problem
    epsilons: list
    results: list  # DesignResult per epsilon (the first: the first objective alone; the last: the second's bound
    # at the second objective's own optimum)
    partial: bool = False

    def rows(self) -> list:
        out = []
        for eps, r in zip(self.epsilons, self.results):
            if r is None:
                continue
            out.append({"epsilon": num(eps), "status": r.status, "parameters": r.parameters,
                        "objectives": {g.text: num(v) for g, v in zip(self.problem.objectives, r.objectives)}})
        return out


def pareto(problem: Problem, points: int = 5, starts: int = 4, seed: int = 0, workers=None, scheduler=None,
           progress: bool = True) -> ParetoFront:
    """The Pareto front of two objectives (:class:`ParetoFront`), ``points`` designs."""
    if len(problem.objectives) != 2:
        raise DesignError(None, "--objective", "a Pareto front needs two objectives")
    if points < 2:
        raise DesignError(None, "--pareto-points", f"{points}: give at least 2 points")
    f1, f2 = problem.objectives
    only = [replace(problem, objectives=goals) for goals in ((f1, f2), (f2, f1))]
    results, epsilons = [], []
    try:
        a = design(None, problem=only[0], starts=starts, seed=seed, workers=workers, scheduler=scheduler,
                   progress=progress)
        b = design(None, problem=only[1], starts=starts, seed=seed, workers=workers, scheduler=scheduler,
                   progress=progress)
        if a.status != "optimal" or b.status != "optimal":
            bad = a if a.status != "optimal" else b
            raise DesignError(None, "--objective", f"'{(f1 if bad is a else f2).text}' alone: status {bad.status}: "
                              "no Pareto front")
        lo, hi = a.objectives[1], b.objectives[0]
        epsilons = list(np.linspace(lo, hi, points))
        results = [a]
        op = ">=" if f2.sense == "max" else "<="
        for eps in epsilons[1:]:
            bound = Goal(f"{f2.aggregate} {f2.metric.name} {op} {eps:.9g}", f2.aggregate, f2.metric, op=op,
                         value=float(eps))
            sub = replace(problem, objectives=(f1, f2), constraints=problem.constraints + (bound,))
            results.append(design(None, problem=sub, starts=starts, seed=seed, workers=workers,
                                  scheduler=scheduler, progress=progress))
            if results[-1].status == "stopped":
                return ParetoFront(problem, epsilons, results, True)
    except KeyboardInterrupt:
        return ParetoFront(problem, epsilons, results, True)
    return ParetoFront(problem, epsilons, results)

