"""The elastic model's equilibrium, solved by Newton's method for a batch of poses, and what it
gives: the entry point of every analysis of the elastic model (``exact``, the loaded equilibrium,
the finite-difference check, ``pm2e deflect``).

:func:`equilibrium` takes states of the elastic model (:mod:`.elastic`), the springs' rest values
and the loads, and returns an :class:`Equilibrium`: its tangent stiffness K_O = Y A^-1 B - Z at the
world origin (the equations of :mod:`.equilibrium`), the wrenches on the held end-effectors, the
joints' torques. Newton's steps use the exact Jacobian (quadratic convergence from the rigid
assembly); with ``geometric=False`` only its elastic part (linear convergence: the finite-difference
check uses no second-order term of the closed form).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.batched_screws import skew
from .elastic import ElasticModel, ElasticState
from .equilibrium import (
    Evaluation,
    Problem,
    apply_step,
    check_rigid_chains,
    evaluate,
    hold_undeclared_directions,
    idle_joints,
    jacobian,
    load_term_matrix,
    problem,
    redundant_components,
)
from .loads import NO_LOADS, Loads

NEWTON_TOL = 1e-13  # relative: closures in m and rad, balances relative to the largest wrench
MAX_ITER = 30
ROUND_OFF_FLOOR = 1e-9  # a residual below this that stops halving (STALL steps) is round-off
STALL = 3


@dataclass(frozen=True, eq=False)
class Solution:
    state: ElasticState
    evaluation: Evaluation
    iterations: np.ndarray  # per pose
    residual: np.ndarray  # per pose


def residual_scale(pb: Problem, ev: Evaluation) -> np.ndarray:
    """Per pose and equation, the scale against which its residual is small: 1 m / 1 rad for
    closures; for balances the largest joint torque or closure wrench, and at least what the
    stiffest joint or element gives for a micrometre (a microradian), so that an unloaded
    mechanism's round-off does not count as a residual."""
    s = np.empty((ev.state.size, pb.size))
    s[:] = np.maximum(np.maximum(1e-9, 1e-6 * pb.em.stiffest), ev.wrench_scale)[:, None]
    s[:, len(pb.unknown):] = 1.0
    return s


def solve(pb: Problem, state: ElasticState, rest: np.ndarray, loads: Loads = NO_LOADS, reference_local=None,
          geometric: bool = True, tol: float = NEWTON_TOL, max_iter: int = MAX_ITER,
          what: str = "the elastic equilibrium", first: Evaluation | None = None,
          data: pin.Data | None = None) -> Solution:
    """Newton's method on the equilibrium equations of every pose of the batch, from ``state``
    (``first``: its evaluation, if made already); a pose that has converged is left where it is while
    the others go on. A diverging iterate overflows quietly and is refused by name, as is a singular
    system."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _newton(pb, state, rest, loads, reference_local or {}, geometric, tol,
                       max_iter if geometric else 20 * max_iter, what, first, data)


def _newton(pb, state, rest, loads, reference_local, geometric, tol, max_iter, what, first, data) -> Solution:
    if data is None:  # one for the whole solve (creating one costs more than the kinematics in it)
        data = pin.Data(pb.em.mech.model)
    N = state.size
    iters = np.zeros(N, dtype=int)
    best = np.full(N, np.inf)
    stalled = np.zeros(N, dtype=int)
    done = np.zeros(N, dtype=bool)
    failed = np.zeros(N, dtype=bool)
    sel = pb.equations
    for it in range(max_iter + 1):
        ev = first if it == 0 and first is not None else evaluate(pb, state, rest, loads, reference_local, data)
        R_full = ev.R_full.copy()
        declared = hold_undeclared_directions(pb, ev, reference_local, R_full, None)
        R = R_full[:, sel]
        err = np.abs(R / residual_scale(pb, ev)).max(axis=1, initial=0.0)
        done |= err < tol
        improved = err < 0.5 * best
        stalled = np.where(improved, 0, stalled + 1)
        best = np.where(improved, err, best)
        done |= (stalled >= STALL) & (best < ROUND_OFF_FLOOR)  # the round-off floor, above the tolerance
        failed |= ~done & ~np.isfinite(err)
        if (done | failed).all() or it == max_iter:
            break
        active = np.flatnonzero(~done & ~failed)
        J_full = jacobian(pb, ev, load_terms=geometric)
        if declared:
            hold_undeclared_directions(pb, ev, reference_local, None, J_full)
        du = np.zeros((N, pb.size))
        du[active] = solve_batch(J_full[active][:, sel[:, None], sel[None, :]], -R[active], pb,
                                 f"{what}: the equations are singular (a free motion without stiffness)")
        state = apply_step(pb, state, du, data)
        iters[active] += 1
    if not done.all():
        bad = int(np.flatnonzero(~done)[0])
        size = f"residual {err[bad]:.3g}" if np.isfinite(err[bad]) else "the residual overflows"
        raise StiffnessError(pb.em.mech.files, None, f"{what} does not converge ({size} after {iters[bad]} steps)")
    return Solution(state, ev, iters, err)


def solve_batch(A: np.ndarray, b: np.ndarray, pb: Problem, problem: str) -> np.ndarray:
    """A^-1 b for a batch (b: N x size, or N x size x k); StiffnessError(problem) where A is singular
    (an exact zero pivot, or a solution that is not finite)."""
    vector = b.ndim == 2
    try:
        x = np.linalg.solve(A, b[:, :, None] if vector else b)
    except np.linalg.LinAlgError:
        raise StiffnessError(pb.em.mech.files, None, problem) from None
    if not np.isfinite(x).all():
        raise StiffnessError(pb.em.mech.files, None, problem)
    return x[:, :, 0] if vector else x


# ----------------------------------------------------------------------------- the entry point


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A solved equilibrium of the elastic model for a batch of poses: what :func:`equilibrium`
    returns and every analysis of the elastic model starts from."""

    model: ElasticModel
    problem: Problem
    solution: Solution
    rest: np.ndarray  # N x n
    loads: Loads
    reference_local: dict
    idle: tuple = ()  # joints held because they turn freely without moving an end-effector (idle_joints)

    @property
    def state(self) -> ElasticState:
        return self.solution.state

    @property
    def evaluation(self) -> Evaluation:
        return self.solution.evaluation

    def stiffness(self, elastic_part: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """K_O = Y A^-1 B - Z on the held end-effectors (N x P m x P m, their order, world origin), of
        the full equations and of their elastic part (without the load terms; None if not
        ``elastic_part``: a map needs K alone)."""
        pb = self.problem
        u, p = pb.equations, pb.prescribed
        out = []
        J_el = jacobian(pb, self.evaluation, load_terms=False)
        J_full = J_el.copy() if elastic_part else J_el
        J_full[:, :pb.em.n, :pb.em.n] += load_term_matrix(pb.em, self.evaluation)
        for J in (J_full, J_el) if elastic_part else (J_full,):
            A = J[:, u[:, None], u[None, :]]
            X = solve_batch(A, J[:, u[:, None], p[None, :]], pb, "the elastic model's equations are singular at "
                            "this equilibrium (a chain at a singular pose, or a motion nothing resists): K is not "
                            "defined there")
            out.append(J[:, p[:, None], u[None, :]] @ X - J[:, p[:, None], p[None, :]])
        return out[0], out[1] if elastic_part else None

    def compliance(self, load_terms: bool = True) -> np.ndarray:
        """C: the end-effectors' twists (at their reference points, world axes, thesis order) per unit
        wrench added on them there (N x P m x P m, the end-effectors' order), at this equilibrium with
        the end-effectors free (``load_terms`` False: of the elastic part). Finite where K is not: its
        rank is the end-effectors' mobility (dx = C dw; C = K^-1 where K is finite)."""
        pb, ev, em = self.problem, self.evaluation, self.model
        if not pb.free_ees:
            raise ValueError("the compliance is taken with the end-effectors free")
        N, rows = ev.state.size, list(em.rows)
        T = ev.kin.twists
        sel = pb.equations
        dR = np.zeros((N, pb.full, em.m * len(em.ee_nodes)))
        points = []
        for e, (name, node) in enumerate(em.ee_nodes.items()):
            M = ev.kin.ee_placements[:, e]
            r = M[:, :3, :3] @ self.reference_local[name] + M[:, :3, 3]
            points.append(r)
            S = np.broadcast_to(np.eye(6), (N, 6, 6)).copy()
            S[:, :3, 3:] = skew(r)  # a wrench [m; f] at r as a wrench at the origin: [m + r x f; f]
            dR[:, :em.n, e * em.m:(e + 1) * em.m] = (em.moves[node][None, :, None]
                                                     * (np.swapaxes(T, 1, 2) @ S[:, :, rows]))
        J = jacobian(pb, ev, load_terms)
        hold_undeclared_directions(pb, ev, self.reference_local, None, J, dR)
        du = -solve_batch(J[:, sel[:, None], sel[None, :]], dR[:, sel], pb, "the elastic model's equations are "
                          "singular at this equilibrium with the end-effectors free (a motion nothing resists): "
                          "no compliance there")
        C = np.zeros((N, em.m * len(em.ee_nodes), em.m * len(em.ee_nodes)))
        place = {k: i for i, k in enumerate(sel)}
        for e, name in enumerate(em.ee_nodes):
            first = em.first_coordinate(name)
            V = np.zeros((N, 6, C.shape[2]))
            V[:, rows] = du[:, [place[first + r] for r in rows]]
            X = np.broadcast_to(np.eye(6), (N, 6, 6)).copy()
            X[:, 3:, :3] = -skew(points[e])  # a twist at the origin -> at the reference point: v + w x r
            C[:, e * em.m:(e + 1) * em.m] = (X @ V)[:, rows]
        return C

    def wrenches(self) -> np.ndarray:
        """The wrenches the mechanism applies on the held end-effectors, at the origin (N x P m)."""
        return self.evaluation.balances[:, self.problem.prescribed]

    def joint_torques(self) -> list[dict]:
        """Per pose, every 1-DoF joint's torque (N m or N): what acts on it besides the wrenches it
        transmits, tau = -t_k . Lambda_k, which a held joint's actuator supplies (Eq. 2.10)."""
        ev = self.evaluation
        names = list(self.model.joint_coordinate)
        k = np.array([self.model.joint_coordinate[n] for n in names], dtype=int)
        return [dict(zip(names, row.tolist())) for row in (ev.tau - ev.balances)[:, k]]

    def placements(self) -> np.ndarray:
        """Each end-effector's placement (N x ees x 4 x 4, the model's order)."""
        return self.evaluation.kin.ee_placements

    def closure_wrenches(self, n: int = 0) -> dict:
        """Per closure of a chain, the wrench the chain applies on its end body at pose ``n`` (6, world
        origin, thesis order): minus what its closure puts on the chain's side."""
        ev, em = self.evaluation, self.model
        out = {}
        for i, cl in enumerate(em.closures):
            if cl.chain >= 0:
                f = self.state.lam[n, i, list(cl.rows)]
                out[em.mech.chains[cl.chain].name] = -ev.bases[i][1][n] @ f
        return out

    def deformations(self, n: int = 0) -> dict:
        """Element name -> its deformation delta = U eta (6, its frame) at pose ``n``."""
        out, start = {}, 0
        for e in self.model.elements:
            out[e.element.name] = e.U @ self.state.eta[n, start:start + e.size]
            start += e.size
        return out


def equilibrium(em: ElasticModel, state: ElasticState, rest: np.ndarray, loads: Loads = NO_LOADS,
                reference_local: dict | None = None, free_ees: bool = False, held: frozenset = frozenset(),
                geometric: bool = True, what: str = "the elastic equilibrium", strict: bool = True) -> Equilibrium:
    """The elastic model's equilibrium from ``state`` (a batch): the end-effectors held at their
    placements in it (``free_ees`` False) or free under ``loads``; ``held``: 1-DoF joints kept at
    their values (servos holding position); ``rest``: N x n, the springs' rest values; ``strict`` False:
    held end-effectors with fewer freedoms are no error (the equilibrium is, its K is not defined)."""
    if strict:
        check_rigid_chains(em, free_ees)
    pb = problem(em, free_ees, held)
    data = pin.Data(em.mech.model)
    ev = evaluate(pb, state.take([0]), rest[:1], loads, reference_local or {}, data)
    # a freedom that carries nothing (a rod's spin) is held where it is. Whether there is one is the model's
    # structure (looked for once per problem: a mechanism without one pays nothing more); which joint holds
    # it depends on the pose (a ball's three angles turn with the rod), so it is chosen at every solve
    key = ("idle", free_ees, frozenset(held))
    idle = idle_joints(pb, ev) if em.cache.get(key, True) else frozenset()
    em.cache.setdefault(key, bool(idle))
    if idle:
        held = frozenset(held) | idle
        pb = problem(em, free_ees, held)
        ev = evaluate(pb, state.take([0]), rest[:1], loads, reference_local or {}, data)
    dropped = redundant_components(pb, ev, strict=strict)  # closures may repeat each other's equations
    if dropped:
        pb = problem(em, free_ees, held, dropped)
    sol = solve(pb, state, rest, loads, reference_local, geometric, what=what, first=ev if state.size == 1 else None,
                data=data)
    return Equilibrium(em, pb, sol, rest, loads, reference_local or {}, tuple(sorted(idle)))
