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


def central_differences(f, x: np.ndarray, steps, f0: np.ndarray | None = None, lower=None, upper=None):
    """The Jacobian (len(f0) x len(x)) of ``f`` at ``x`` (module docstring) and the number of
    evaluations of ``f`` it took. ``f`` returns a vector, or None where the analysis fails."""
    x = np.asarray(x, dtype=float)
    count = 0
    if f0 is None:
        f0 = f(x)
        count += 1
        if f0 is None:
            raise ValueError("the analysis at x itself fails")
    f0 = np.asarray(f0, dtype=float)
    J = np.full((len(f0), len(x)), np.nan)
    for j, h in enumerate(steps):
        e = np.zeros_like(x)
        e[j] = h
        low = lower is not None and x[j] - h < lower[j]
        high = upper is not None and x[j] + h > upper[j]
        if low or high:
            sign = 1.0 if low else -1.0  # one-sided, towards the inside of the box
            f1 = f(x + sign * e)
            f2 = f(x + 2 * sign * e) if f1 is not None else None
            count += 1 + (f1 is not None)
            if f2 is not None:
                J[:, j] = sign * (-3 * f0 + 4 * np.asarray(f1) - np.asarray(f2)) / (2 * h)
            elif f1 is not None:
                J[:, j] = sign * (np.asarray(f1) - f0) / h
            continue
        fp, fm = f(x + e), f(x - e)
        count += 2
        if fp is not None and fm is not None:
            J[:, j] = (np.asarray(fp) - np.asarray(fm)) / (2 * h)
        elif fp is not None:
            J[:, j] = (np.asarray(fp) - f0) / h
        elif fm is not None:
            J[:, j] = (f0 - np.asarray(fm)) / h
    return J, count
