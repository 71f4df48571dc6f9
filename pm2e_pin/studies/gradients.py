"""Derivatives of a whole analysis with respect to model parameters, by central differences.

d f / d x_j = (f(x + h_j e_j) - f(x - h_j e_j)) / (2 h_j), with an error of order h_j^2 f''' (and
the analysis's own round-off divided by h_j), for a vector f of every number an analysis gives (K's
entries, a metric at every pose of a grid). Next to a bound that x - h (or x + h) would cross, the
second-order one-sided difference (-3 f(x) + 4 f(x + h) - f(x + 2h)) / (2h) (mirrored at an upper
bound). Where one side cannot be analysed (a pose lost), the first-order difference of the other
side from f(x); where neither can, the column is NaN. The callers choose h_j relative to the
parameter's scale (:data:`.design_problem.STEP`).
"""
from __future__ import annotations

import numpy as np


def central_differences(f, x: np.ndarray, steps, f0: np.ndarray | None = None, lower=None, upper=None,
                        many=None):
    """The Jacobian (len(f0) x len(x)) of ``f`` at ``x`` (module docstring) and the number of
    evaluations of ``f`` it took. ``f`` returns a vector, or None where the analysis fails;
    ``many(points)``, if given, gives ``[f(p) for p in points]`` (e.g. as parallel tasks): the points
    of every column are listed first and evaluated together, the same numbers either way."""
    x = np.asarray(x, dtype=float)
    count = 0
    if f0 is None:
        f0 = f(x)
        count += 1
        if f0 is None:
            raise ValueError("the analysis at x itself fails")
    f0 = np.asarray(f0, dtype=float)
    points, columns = [], []
    for j, h in enumerate(steps):
        e = np.zeros_like(x)
        e[j] = h
        low = lower is not None and x[j] - h < lower[j]
        high = upper is not None and x[j] + h > upper[j]
        sign = (1.0 if low else -1.0) if low or high else 0.0  # one-sided, towards the inside of the box
        columns.append((j, h, sign, len(points)))
        points += [x + sign * e, x + 2 * sign * e] if sign else [x + e, x - e]
    values = many(points) if many is not None else [f(p) for p in points]
    count += len(points)
    J = np.full((len(f0), len(x)), np.nan)
    for j, h, sign, k in columns:
        a, b = values[k], values[k + 1]
        if sign:
            if a is not None and b is not None:
                J[:, j] = sign * (-3 * f0 + 4 * np.asarray(a) - np.asarray(b)) / (2 * h)
            elif a is not None:
                J[:, j] = sign * (np.asarray(a) - f0) / h
        elif a is not None and b is not None:
            J[:, j] = (np.asarray(a) - np.asarray(b)) / (2 * h)
        elif a is not None:
            J[:, j] = (np.asarray(a) - f0) / h
        elif b is not None:
            J[:, j] = (f0 - np.asarray(b)) / h
    return J, count
