"""Assembly of many poses at once: damped Gauss-Newton on the batched loop closures (a map's engine).

The equations and their Jacobian are those of :class:`.batched.BatchedMechanism`; this module
solves them, as :func:`pm2e_pin.kinematics.loop_closure.gauss_newton` and
:func:`pm2e_pin.kinematics.assembly.assemble` do for one pose:

- damped Gauss-Newton with a line search per pose (halving the step until the residual norm
  decreases), the normal equations solved by ``np.linalg.solve`` on the N x U x U batch of each
  independent group of closures;
- the checks of the single-pose assembly: every closure closed in its checked coordinates to the
  assembly's tolerances, the revolute joints wrapped (rest-centred) and within their limits.

A pose is returned as failed where the solve does not converge to ``NEWTON_TOL``, where a loop does
not close, or where a joint ends outside its limits: the caller (:mod:`pm2e_pin.studies.map_routes`)
hands such a pose to the single-pose :func:`.assembly.assemble`, which solves it by continuation or
says why it cannot. A test checks that both give the same configuration.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import compiled
from .batched import BatchedMechanism, State
from .loop_closure import NEWTON_TOL, POSITION_TOL, ROTATION_TOL

MAX_ITER = 40
HALVINGS = 12
DAMPING = 1e-12  # relative to the largest diagonal entry of A^T A: keeps idle directions still


@dataclass(frozen=True, eq=False)
class Solution:
    """The outcome of :func:`solve`: the configurations and which of them are assembled."""

    state: State
    ok: np.ndarray  # bool N: converged, closed, within the joint limits
    residual: np.ndarray  # largest loop-closure position error (m) of each pose
    residual_rotation: np.ndarray  # rad
    iterations: int


def solve(kin: BatchedMechanism, seeds: State, targets: dict, max_iter: int = MAX_ITER) -> Solution:
    """Close every loop of N poses from the seeds (the end-effector bodies are set to ``targets``,
    end-effector name -> (R: N x 3 x 3, p: N x 3)). Returns every pose, with ``ok`` where it is
    assembled (converged, closed in every checked coordinate, joints within their limits).

    A trial step's residual is evaluated for every pose it moves; its Jacobian only for the poses
    that accept the step and have not converged (the last step of a pose needs none)."""
    state = kin.targets_state(seeds, targets)
    state = State(state.qj.copy(), state.Rb, state.pb)
    N = len(state)
    ce = kin.closure_errors(kin.placements(state), targets)
    r = kin.residual(ce)
    A = kin.jacobian(state, ce)
    norm = np.linalg.norm(r, axis=1)
    stuck = np.zeros(N, dtype=bool)
    it = 0
    for it in range(max_iter):
        active = np.flatnonzero((np.abs(r).max(axis=1, initial=0.0) >= NEWTON_TOL) & ~stuck)
        if not len(active):
            break
        dx = np.zeros((len(active), kin.n_unknowns))
        for (_, rows_g, cols_g), A_g in zip(kin.groups, A):
            dx[:, cols_g] = gauss_newton_step(A_g[active], r[active][:, rows_g], kin.compiles(len(active)))
        step = np.ones(len(active))
        pending = np.arange(len(active))
        for _ in range(HALVINGS):
            idx = active[pending]
            sub_t = {k: (v[0][idx], v[1][idx]) for k, v in targets.items()}
            trial = kin.step(state.take(idx), step[pending, None] * dx[pending])
            ce_t = kin.closure_errors(kin.placements(trial), sub_t)
            r_t = kin.residual(ce_t)
            n_t = np.linalg.norm(r_t, axis=1)
            better = n_t < norm[idx]
            good = idx[better]
            state.qj[good], state.Rb[good], state.pb[good] = trial.qj[better], trial.Rb[better], trial.pb[better]
            r[good], norm[good] = r_t[better], n_t[better]
            ce.e[good] = ce_t.e[better]
            going = better & (np.abs(r_t).max(axis=1, initial=0.0) >= NEWTON_TOL)
            if going.any():  # the Jacobian where Newton goes on
                for A_g, A_tg in zip(A, kin.jacobian(trial.take(going), ce_t.take(going))):
                    A_g[idx[going]] = A_tg
            pending = pending[~better]
            if not len(pending):
                break
            step[pending] *= 0.5
        stuck[active[pending]] = True
    converged = np.abs(r).max(axis=1, initial=0.0) < NEWTON_TOL
    return assembled(kin, state, targets, converged, it + 1, ce.e)


def assembled(kin: BatchedMechanism, state: State, targets: dict, converged: np.ndarray,
              iterations: int, errors: np.ndarray | None = None) -> Solution:
    """The single-pose assembly's checks, batched: every closure closed in its checked coordinates,
    the revolute joints wrapped (rest-centred) and within their limits. ``errors``: the closures'
    errors at ``state`` (N x m x 6), if known."""
    if errors is None:
        errors = kin.closure_errors(kin.placements(state), targets).e
    N = len(state)
    pos, rot, enforced = np.zeros(N), np.zeros(N), np.zeros(N)
    for cl, e in zip(kin.closures, np.swapaxes(errors, 0, 1)):
        checked = np.zeros(6, dtype=bool)
        checked[list(cl.checked)] = True
        ec = np.where(checked, e, 0.0)
        pos = np.maximum(pos, np.linalg.norm(ec[:, :3], axis=1))
        rot = np.maximum(rot, np.linalg.norm(ec[:, 3:], axis=1))
        enforced = np.maximum(enforced, np.abs(e[:, list(cl.rows)]).max(axis=1))
    qj = wrap_angles(state.qj, kin.limits, kin.rest, kin.revolute)
    lo, hi = kin.limits[:, 0], kin.limits[:, 1]
    inside = ((qj >= lo - 1e-9) & (qj <= hi + 1e-9)).all(axis=1)
    finite = np.isfinite(qj).all(axis=1) & np.isfinite(pos) & np.isfinite(rot)
    ok = converged & finite & (enforced <= POSITION_TOL) & (pos <= POSITION_TOL) & (rot <= ROTATION_TOL) & inside
    return Solution(State(qj, state.Rb, state.pb), ok, pos, rot, iterations)


def gauss_newton_step(A: np.ndarray, r: np.ndarray, compiles: bool | None = None) -> np.ndarray:
    """-(A^T A + mu I)^-1 A^T r for each pose: the least-squares step, with a damping mu far below
    the scale of A^T A so that directions the closures leave free (none, or an idle joint) stay put."""
    if compiled.wanted(len(A)) if compiles is None else compiles:
        return compiled.kernels().gauss_newton_steps(np.ascontiguousarray(A), np.ascontiguousarray(r), DAMPING)
    AtA = np.einsum("nrk,nrl->nkl", A, A)
    mu = DAMPING * np.maximum(np.diagonal(AtA, axis1=1, axis2=2).max(axis=1, initial=0.0), 1e-300)
    AtA = AtA + mu[:, None, None] * np.eye(A.shape[2])
    return -np.linalg.solve(AtA, np.einsum("nrk,nr->nk", A, r)[..., None])[..., 0]


def wrap_angles(qj: np.ndarray, limits: np.ndarray, center: np.ndarray, revolute: np.ndarray) -> np.ndarray:
    """Each revolute joint value moved by whole turns to the representative nearest its ``center``
    within its limits (:func:`pm2e_pin.model.mechanism.wrap_angle`, batched)."""
    out = qj.copy()
    cols = np.flatnonzero(revolute)
    if not len(cols):
        return out
    c = center[cols]
    lo, hi = limits[cols, 0], limits[cols, 1]
    v = c + np.arctan2(np.sin(qj[:, cols] - c), np.cos(qj[:, cols] - c))
    cand = v[None] + np.array([0.0, -2 * np.pi, 2 * np.pi, -4 * np.pi, 4 * np.pi])[:, None, None]
    inside = (cand >= lo - 1e-12) & (cand <= hi + 1e-12)
    dist = np.where(inside, np.abs(cand - c), np.inf)
    best = np.argmin(dist, axis=0)
    chosen = np.take_along_axis(cand, best[None], axis=0)[0]
    out[:, cols] = np.where(inside.any(axis=0), chosen, v)
    return out

