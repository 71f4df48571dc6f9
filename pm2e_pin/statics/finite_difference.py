"""The exact check: K by central finite differences of the assembled equilibrium wrench.

The end-effector is displaced by +-h along each axis of the analysis space (a rotation
about, or a translation of, its reference point, which stays fixed on the EE body), every
chain is re-assembled, and the net wrench the chains apply is evaluated about the displaced
reference point with world axes. ``K[:, j] = -(W(+h e_j) - W(-h e_j)) / 2h`` (Eq. 2.23).
No Jacobian derivative enters, so this is independent of :mod:`pm2e_pin.stiffness`; it
agrees with ``loading="exact"``.
"""
from __future__ import annotations

import numpy as np

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration, assemble
from ..labelled import LabelledMatrix, analysis_rows
from ..model.mechanism import Mechanism
from ..model.poses import Pose, displaced
from .cartesian import net_wrench
from .redundant import is_redundant_arm


def stiffness_fd(mech: Mechanism, cfg: Configuration, step: float = 1e-6) -> LabelledMatrix:
    """K by central differences of the re-assembled net wrench (steps: ``step`` rad or m).

    For a PM2E each end-effector is displaced in turn, about its own reference point, and the
    wrenches on both are taken at their (moved) reference points.
    """
    if is_redundant_arm(mech):
        raise StiffnessError(mech.files, f"chain '{mech.chains[0].name}'", "finite differences re-assemble a "
                             "displaced pose by the joints' geometry, which leaves a redundant arm's self-motion "
                             "undetermined: not available for a redundant arm")
    rows = analysis_rows(mech.planar)
    names = list(mech.end_effectors)
    n = len(rows) * len(names)
    K = np.zeros((n, n))
    col = 0
    for ee in names:
        r = cfg.reference_point(ee)
        for axis in rows:
            sides = []
            for sign in (1.0, -1.0):
                twist = np.zeros(6)
                twist[axis] = sign * step
                placements = dict(cfg.ee)
                placements[ee] = displaced(cfg.ee[ee], twist, r)
                moved = assemble(mech, Pose(placements, cfg.pose_name), start=cfg, reference=cfg.reference_local)
                sides.append(net_wrench(mech, moved).values)
            K[:, col] = -(sides[0] - sides[1]) / (2 * step)
            col += 1
    axes = net_wrench(mech, cfg).axes
    return LabelledMatrix(K, axes, axes)
