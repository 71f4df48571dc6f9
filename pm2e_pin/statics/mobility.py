"""Mobility of any mechanism: how many independent twists its end-effectors have, and how many of
its closures' equations are redundant.

A mechanism of legs has the thesis's count (:func:`pm2e_pin.kinematics.jacobians.mobility`:
wrenches of constraint of the legs, Sect. 2.2). Any mechanism has the count of its closures
(:mod:`.equilibrium`): with C the closures' first order in the coordinates that can move (every
joint but the locked ones, every free body; no structural element: the rigid mechanism), the
motions are the null space of C, the end-effectors' mobility is the rank of their twists over it,
and the closures' equations that are linearly dependent on the others are redundant (a 6-D weld on
a planar loop: three).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..kinematics import jacobians
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import Mobility
from ..model.mechanism import Mechanism
from .elastic import elastic_model, rest_array, rest_values, rigid_states
from .equilibrium import evaluate, jacobian, problem
from .loads import NO_LOADS
from .options import RIGID_OPTIONS

RANK_TOL = 1e-9  # a singular value of C (unit-scaled) below this, relative to the largest, is zero


def mobility(mech: Mechanism, cfg: Configuration) -> Mobility:
    """F of the end-effectors at ``cfg``, and the redundant equations (see the module docstring)."""
    if mech.has_legs:
        return jacobians.mobility(mech, cfg)
    return closure_mobility(mech, cfg)


def closure_mobility(mech: Mechanism, cfg: Configuration) -> Mobility:
    """The mobility from the closures' first order at ``cfg`` (any topology)."""
    em = elastic_model(mech, RIGID_OPTIONS)
    pb = problem(em, free_ees=True)
    ev = evaluate(pb, rigid_states(em, [cfg]), rest_array(em, [rest_values(mech, cfg)]), NO_LOADS, cfg.reference_local,
                  pin.Data(mech.model))
    J = jacobian(pb, ev, load_terms=False)[0]
    C = J[em.n:][:, pb.unknown]  # every closure equation, over the coordinates that move
    rows = len(C)
    rank = _rank(C)
    sv_null = np.linalg.svd(C, full_matrices=True)[2][rank:].T if rows else np.eye(C.shape[1])
    place = {k: i for i, k in enumerate(pb.unknown)}
    ee_rows = [place[em.first_coordinate(name) + r] for name in mech.end_effectors for r in em.rows]
    E = sv_null[ee_rows]  # the end-effectors' twists (world origin) of every motion
    u, s, _ = np.linalg.svd(E, full_matrices=False) if E.size else (np.zeros((len(ee_rows), 0)), np.zeros(0), None)
    dof = int((s > RANK_TOL * max(1.0, float(s.max(initial=0.0)))).sum())
    return Mobility(dof, rows, rows - rank, u[:, :dof])


def _rank(C: np.ndarray) -> int:
    if not C.size:
        return 0
    s = np.linalg.svd(C, compute_uv=False)
    return int((s > RANK_TOL * s.max()).sum()) if s.max() > 0 else 0
