"""Measurement thresholds from the stiffness and the resolutions (Eqs. 3.24-3.25, 6.31-6.32).

    dm_thres = k_phi,min eps_dphi + 2 eps_m          df_thres = k_p,min eps_dp + 2 eps_f

k_phi,min and k_p,min are the smallest rotational and translational entries on the diagonals
of the stiffness matrices at the poses of the measurements; the positioning resolutions
eps_dphi, eps_dp give the wrench a positioning error can cause, and the sensor resolution
counts twice because a wrench change is the difference of two readings. A negative diagonal
entry (a loaded K need not be positive) counts as zero: it cannot lower the sensor's own part.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..labelled import LabelledMatrix, is_rotational

RESOLUTION_KEYS = ("eps_dphi", "eps_dp", "eps_m", "eps_f")


@dataclass(frozen=True)
class MinimumDiagonal:
    k_phi: float | None  # N m/rad; None if no rotational axis was searched
    k_p: float | None  # N/m
    where_phi: str | None = None  # the pose and axis of the minimum
    where_p: str | None = None


def minimum_diagonal(matrices) -> MinimumDiagonal:
    """The smallest rotational and translational diagonal entries of ``(label, LabelledMatrix)``
    pairs (the label, e.g. a pose name, says where each minimum is)."""
    best = {True: (np.inf, None), False: (np.inf, None)}
    for label, K in matrices:
        K: LabelledMatrix
        for axis in K.rows:
            if axis not in K.cols:
                continue
            rot = is_rotational(axis)
            value = K[axis, axis]
            if value < best[rot][0]:
                best[rot] = (value, f"{label} {axis}")
    (phi, wphi), (p, wp) = best[True], best[False]
    return MinimumDiagonal(None if wphi is None else float(phi), None if wp is None else float(p), wphi, wp)


def thresholds(k_phi_min: float | None, k_p_min: float | None, eps: dict) -> tuple[float, float]:
    """(dm_thres [N m], df_thres [N]) of Eqs. 3.24-3.25 (6.31-6.32); ``eps``: the resolutions
    ``eps_dphi`` (rad), ``eps_dp`` (m), ``eps_m`` (N m), ``eps_f`` (N)."""
    dm = max(k_phi_min or 0.0, 0.0) * eps["eps_dphi"] + 2 * eps["eps_m"]
    df = max(k_p_min or 0.0, 0.0) * eps["eps_dp"] + 2 * eps["eps_f"]
    return float(dm), float(df)
