"""The screw layer of Ch. 2: twists of permission, wrenches of actuation, J_i^-1 and J_e,i^-1.

For chain i at a configuration, Pinocchio's WORLD joint Jacobian of the chain's last joint
gives the joint twists at the world origin; :func:`chain_screws` converts them (once) to
the thesis's order and expresses them at the end-effector reference point: these are the
twists of permission of Eq. 2.3. The full inverse Jacobian J_i^-1 (Eqs. 2.6, 3.3, 4.12,
4.28) is the matrix whose rows are the wrenches reciprocal to all twists but one, i.e.
the inverse of the twist matrix; J_e,i^-1 keeps the rows of the elastic joints (Eq. 2.17).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import ModelError, SingularityError
from ..labelled import analysis_rows
from ..model.mechanism import Mechanism
from ..model.topology import Chain
from .assembly import Configuration
from .screws import from_pinocchio, twists_at

SINGULAR_CONDITION = 1e8


@dataclass(frozen=True, eq=False)
class ChainScrews:
    """Screws of one chain at one configuration, in the analysis space of the mechanism.

    ``spatial``: the twists of permission at the world origin (6 x C, thesis order);
    ``permission``: the same at the reference point, analysis rows (dim x C);
    ``restriction``: the twists of restriction at the reference point (dim x (dim - C)), the
    virtual locked joints of the constrained directions (Eq. 2.3);
    ``inverse_jacobian``: J_i^-1 (Eq. 2.6), rows = real joints (base to tip), then virtual
    joints; its rows are the wrenches of actuation and of constraint, each reciprocal to all
    twists but its own and doing unit work on it.
    """

    chain: Chain
    reference: np.ndarray  # world coordinates of the EE reference point
    spatial: np.ndarray
    permission: np.ndarray
    restriction: np.ndarray
    inverse_jacobian: np.ndarray
    rows: tuple[int, ...]
    restriction_rule: str  # "model" (given in the file) or "complement" (the default rule)

    @property
    def connectivity(self) -> int:
        return self.chain.connectivity

    @property
    def twists(self) -> np.ndarray:
        """[permission, restriction]: the chain's full twist matrix T_i = (J_i^-1)^-1."""
        return np.hstack((self.permission, self.restriction))

    @property
    def wrenches_of_actuation(self) -> np.ndarray:
        """Rows of J_i^-1 of the real joints."""
        return self.inverse_jacobian[:self.connectivity]

    @property
    def wrenches_of_constraint(self) -> np.ndarray:
        """Rows of J_i^-1 of the virtual joints (the constrained directions)."""
        return self.inverse_jacobian[self.connectivity:]

    @cached_property
    def elastic(self) -> list[int]:
        """Rows of J_e,i^-1: the real joints with a non-zero stiffness, then the virtual joints."""
        return self.chain.elastic + list(range(self.connectivity, len(self.rows)))

    @cached_property
    def elastic_inverse_jacobian(self) -> np.ndarray:
        """J_e,i^-1: J_i^-1 without the rows of zero-stiffness joints (Eq. 2.17)."""
        return self.inverse_jacobian[self.elastic]


def spatial_twists(mech: Mechanism, cfg: Configuration, chain: Chain) -> np.ndarray:
    """Joint twists of the chain at the world origin, thesis order (6 x C).

    A chain closed by a ball (point) closure ends in the pair the closure leaves free: the
    rotations about the world axes x, y, z (about z) through its tip point, appended after its
    joints as zero-stiffness joints (the spherical pair of a ball joint; in a plane a revolute).
    Any basis of those rotations gives the same K: the chain's wrench passes through the point.
    """
    J = pin.getJointJacobian(mech.model, cfg.data, chain.tip_joint, pin.WORLD)
    S = from_pinocchio(J, chain.idx_v)
    if not chain.pair_dofs:
        return S
    p = cfg.data.oMf[chain.tip_frame].translation
    axes = np.eye(3) if chain.pair_dofs == 3 else np.eye(3)[:, 2:]
    return np.hstack((S, np.vstack((axes, np.cross(p, axes.T).T))))  # [w; p x w]: rotation about p


def chain_screws(mech: Mechanism, cfg: Configuration, chain: Chain, ee: str | None = None,
                 reference: np.ndarray | None = None) -> ChainScrews:
    """Twists of permission and restriction at the reference point, and J_i^-1 (Eqs. 2.3-2.6).

    The point is the reference point of end-effector ``ee`` (default: the mechanism's one
    end-effector), or the world point ``reference`` (a PM2E's screws are all at the world
    origin, App. E.2). Twists of restriction stated in the model are given at the reference point
    of ``ee``, in its axes (world axes at ``reference`` for a chain to a body that is not an
    end-effector); the default rule takes the orthogonal complement at the point of analysis.
    """
    rows = tuple(analysis_rows(mech.planar))
    dim, C = len(rows), chain.connectivity
    if C > dim:
        pair = f" (with the {chain.pair_dofs} of its {chain.loop.kind} closure)" if chain.pair_dofs else ""
        raise ModelError(mech.files, f"chain '{chain.name}'",
                         f"has {C} joints{pair} for a {dim}-dimensional analysis: a redundant chain, which the "
                         "method does not cover in a parallel manipulator (Sect. 2.2.1; a redundant serial arm "
                         "is analysed by the compliance route)")
    if reference is None:
        ee = ee or mech.end_effector.name
    r = cfg.reference_point(ee) if reference is None else np.asarray(reference, dtype=float)
    R = cfg.ee[ee].rotation if ee is not None else np.eye(3)
    given_at = cfg.reference_point(ee) if ee is not None else r
    S = spatial_twists(mech, cfg, chain)
    Tp = twists_at(S, r)[list(rows)]
    length = chain_length(cfg, chain)
    if C < dim and condition_number(mech, Tp, length) > SINGULAR_CONDITION:
        _raise_singular(mech, cfg, f"chain '{chain.name}'", "its twists of permission are linearly dependent",
                        condition_number(mech, Tp, length))
    Tc, rule = twists_of_restriction(mech, chain, Tp, R, r - given_at)
    T = np.hstack((Tp, Tc))
    return ChainScrews(chain, r, S, Tp, Tc, checked_inverse(mech, cfg, f"chain '{chain.name}'", T, length, C),
                       rows, rule)


def twists_of_restriction(mech: Mechanism, chain: Chain | None, Tp: np.ndarray,
                          R: np.ndarray, shift: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """The dim - C twists of restriction of a chain, at the reference point (analysis rows).

    Given in the model file (``<pm2e:restriction>``, in the axes ``R`` of the EE frame, at a point
    ``shift`` before the point of analysis): those, turned to world axes and moved to that point.
    Otherwise the default rule: an orthonormal basis of the orthogonal complement of the twists of
    permission, i.e. the wrenches of constraint read as twists (for Mechanism II these span
    Eqs. 2.53-2.55). With it the wrenches of actuation are the Moore-Penrose
    pseudo-inverse of the twists of permission.
    """
    dim, C = Tp.shape
    if C == dim:
        return np.zeros((dim, 0)), "none"
    spec = mech.restrictions.get(chain.name) if chain is not None else None
    if spec is not None:
        tw = np.array(spec.twists, dtype=float).T  # 6 x (dim - C), EE axes
        tw = np.vstack((R @ tw[:3], R @ tw[3:]))
        if shift is not None:
            tw = twists_at(tw, shift)
        return tw[list(analysis_rows(mech.planar))], "model"
    u, _, _ = np.linalg.svd(Tp)
    return u[:, C:], "complement"


def checked_inverse(mech: Mechanism, cfg: Configuration, what: str, T: np.ndarray, length: float,
                    n_real: int) -> np.ndarray:
    """T^-1, or :class:`SingularityError` naming ``what`` if the twists are (nearly) dependent.

    The fast test is the Frobenius condition number ||S||_F ||S^-1||_F (an upper bound of
    the 2-norm one) of S = T with its linear rows divided by ``length`` (the chain's size), so
    that it does not depend on the unit of length; the message gives the 2-norm one.
    """
    scale = _row_scale(mech, length)
    try:
        Tinv = np.linalg.inv(T)
        Ts, Tis = T * scale[:, None], Tinv / scale
        cond = math.sqrt(np.vdot(Ts, Ts) * np.vdot(Tis, Tis))
    except np.linalg.LinAlgError:
        cond = np.inf
    if not cond <= SINGULAR_CONDITION:
        problem = ("its twists of permission are linearly dependent" if T.shape[1] == n_real else
                   "its twists of restriction are not independent of its twists of permission")
        _raise_singular(mech, cfg, what, problem, condition_number(mech, T, length))
    return Tinv


def _raise_singular(mech: Mechanism, cfg: Configuration, what: str, problem: str, cond: float):
    where = cfg.label
    raise SingularityError(mech.files, what, f"{problem} at {where} (singular configuration, "
                           f"condition number {cond:.3g})")


def condition_number(mech: Mechanism, T: np.ndarray, length: float) -> float:
    """2-norm condition number of a twist matrix, linear rows divided by ``length``."""
    s = np.linalg.svd(T * _row_scale(mech, length)[:, None], compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


_LINEAR_ROWS = {True: np.array([False, True, True]), False: np.array([False] * 3 + [True] * 3)}


def _row_scale(mech: Mechanism, length: float) -> np.ndarray:
    """1 for rotational rows, 1/length for linear rows of the analysis space."""
    return np.where(_LINEAR_ROWS[mech.planar], 1.0 / max(length, 1e-3), 1.0)


def chain_length(cfg: Configuration, chain: Chain) -> float:
    """Distance from the chain's first joint to its last frame (its size, for conditioning)."""
    d = cfg.data.oMi[chain.base_joint.joint_id].translation - cfg.data.oMf[chain.tip_frame].translation
    return math.sqrt(d @ d)


def inverse_jacobian(screws: list[ChainScrews]) -> np.ndarray:
    """J^-1 of the PM: the chains' J_i^-1 batched (Eq. 2.8)."""
    return np.vstack([s.inverse_jacobian for s in screws])


def elastic_inverse_jacobian(screws: list[ChainScrews]) -> np.ndarray:
    """J_e^-1 of the PM: the chains' J_e,i^-1 batched (Eqs. 2.17, 2.21)."""
    return np.vstack([s.elastic_inverse_jacobian for s in screws])


@dataclass(frozen=True)
class Mobility:
    """Instantaneous mobility of the end-effector and the count of redundant constraints."""

    dof: int  # F: dimension of the EE twists all chains permit
    constraints: int  # sum over chains of (dim - C_i): wrenches of constraint
    redundant: int  # constraints that are linearly dependent (overconstraint)
    twists: np.ndarray | None = None  # orthonormal basis (columns) of those EE twists, at the world
    #                                  origin, analysis rows, end-effectors batched in model order

    @property
    def overconstrained(self) -> bool:
        return self.redundant > 0


def wrenches_of_constraint(T: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Basis (rows) of the wrenches reciprocal to every twist (column) of ``T``."""
    u, s, vt = np.linalg.svd(T.T) if T.size else (None, np.array([]), np.eye(T.shape[0]))
    rank = int((s > tol * max(s.max(initial=0.0), 1.0)).sum())
    return vt[rank:]


def mobility(mech: Mechanism, cfg: Configuration, ee: str | None = None) -> Mobility:
    """F: the dimension of the end-effector twists the chains permit at ``cfg``.

    Every moving body (end-effector or intermediate link) has a twist; chain i from body A to
    body B permits t_B - t_A in the span of its twists of permission, so each of its wrenches
    of constraint w gives one row w . (t_B - t_A) = 0. For a PM (one body) F = dim - rank of
    the batched wrenches; for a PM2E F is the rank of the end-effectors' part of the solution
    space (intermediate bodies left free), e.g. 4 for Mechanism III and 2 for Mechanism IV.
    The redundant rows are the overconstraint. ``ee`` is kept for a model whose chains end on a
    single end-effector.
    """
    rows = list(analysis_rows(mech.planar))
    dim, root = len(rows), mech.source.tree.root
    ee_links = [mech.end_effectors[ee].link] if ee else [e.link for e in mech.end_effectors.values()]
    others = sorted({b for c in mech.chains for b in (c.start, c.end)} - {root} - set(ee_links))
    bodies = ee_links + others
    column = {b: dim * i for i, b in enumerate(bodies)}
    blocks = []
    for c in mech.chains:
        w = wrenches_of_constraint(spatial_twists(mech, cfg, c)[rows])  # at the world origin
        block = np.zeros((len(w), dim * len(bodies)))
        for body, sign in ((c.end, 1.0), (c.start, -1.0)):
            if body != root:
                block[:, column[body]:column[body] + dim] += sign * w
        blocks.append(block)
    from scipy.linalg import null_space  # here, not at import: scipy.linalg costs 0.15 s of start-up
    A = np.vstack(blocks) if blocks else np.zeros((0, dim * len(bodies)))
    free = null_space(A) if len(A) else np.eye(A.shape[1])  # the body twists all chains permit
    rank = A.shape[1] - free.shape[1]
    n_ee = dim * len(ee_links)
    u, sv, _ = np.linalg.svd(free[:n_ee], full_matrices=False)
    dof = int((sv > 1e-9).sum())
    return Mobility(dof, len(A), len(A) - rank, u[:, :dof])
