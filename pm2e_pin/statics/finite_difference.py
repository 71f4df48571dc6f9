"""The exact check: K by central finite differences of the equilibrium wrench.

Each end-effector in turn is displaced by +-h along each axis of the analysis space (a rotation
about, or a translation of, its reference point, which stays fixed on the EE body), the mechanism
is brought to equilibrium there, and the wrench on the end-effectors is evaluated about their
displaced reference points with world axes: ``K[:, j] = -(W(+h e_j) - W(-h e_j)) / 2h`` (Eq. 2.23).

Two equilibria, each solved without any derivative of the closed forms:

- rigid legs (no structural element in the analysis): every chain is re-assembled by the
  assembly's own solver and the wrench is that of the joints' springs (Eq. 2.20);
- with structural compliance: the elastic model (:mod:`.elastic`) is brought to equilibrium by
  Newton steps that use only its first derivatives (``geometric=False``: the springs' and
  elements' stiffness and the twists, none of the closed form's second-order terms), converging
  linearly; the structure deforms, which a rigid re-assembly cannot see. A mechanism that is not
  legs (a tree with closures) takes this route too.

Both agree with ``loading="exact"`` (tests/statics/test_finite_difference.py, test_tangent.py).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration, assemble, attached
from ..labelled import LabelledMatrix, analysis_rows, ee_axes
from ..model.mechanism import Mechanism
from ..model.poses import Pose, displaced
from .cartesian import net_wrench
from .elastic import ElasticState
from .frames import frame_adjoint, frame_points
from .newton import equilibrium
from .options import DEFAULT_OPTIONS, AnalysisOptions, options_or_keywords
from .redundant import is_redundant_arm
from .tangent import equilibrium_configuration, held_equilibrium, loaded_equilibrium


def stiffness_fd(mech: Mechanism, cfg: Configuration, options: AnalysisOptions | None = None, step: float = 1e-6,
                 **keywords) -> LabelledMatrix:
    """K by central differences of the equilibrium wrench (steps: ``step`` rad or m): of the elastic
    model where the analysis has structural elements, or loads (held as
    :func:`pm2e_pin.statics.cartesian.stiffness` holds them: by the actuated joints where the
    mechanism settles, or ``hold="fixture"``, clamped at the pose), of the re-assembled rigid
    chains otherwise (see the module docstring).

    ``options``: an :class:`~pm2e_pin.statics.options.AnalysisOptions` (its structural compliance,
    torsion rule, loads and hold; the differences are the exact derivative whatever its loading,
    at the reference points: a frame other than ``ee`` is refused), or its options as keywords
    (``structural=False, loads=...``)."""
    options = options_or_keywords(options, **keywords)
    if options.frame != "ee":
        raise StiffnessError(None, "frame", "finite differences are taken at the EE reference points (frame ee)")
    cfg = attached(mech, cfg)
    if options.loads and options.hold == "actuators":
        eq, rest = loaded_equilibrium(mech, cfg, options)
        return elastic_stiffness_fd(mech, equilibrium_configuration(mech, eq, cfg), options, step, rest)
    if options.loads:
        return elastic_stiffness_fd(mech, cfg, options, step)
    # the elastic model's equilibrium: with structure (a re-assembly cannot see it deform), a redundant arm
    # (re-assembly leaves its self-motion open) and any mechanism that is not legs (the rigid wrench is the legs')
    if (options.structural and mech.elements) or is_redundant_arm(mech) or not mech.has_legs:
        return elastic_stiffness_fd(mech, cfg, options, step)
    return _columns(mech, cfg, step, lambda moved: net_wrench(mech, assemble(mech, moved, start=cfg,
                                                                             reference=cfg.reference_local)).values)


def elastic_stiffness_fd(mech: Mechanism, cfg: Configuration, options: AnalysisOptions = DEFAULT_OPTIONS,
                         step: float = 1e-6, rest: dict | None = None) -> LabelledMatrix:
    """K by central differences of the elastic model's equilibrium wrench (Eq. 2.23), the elastic
    model of ``options`` (:class:`~pm2e_pin.statics.options.AnalysisOptions`), the end-effectors held
    at each displaced pose (the wrench on them: the chains' and their own weights'); ``options``'
    loads' wrenches on the end-effectors act on the hold and are left out, as in ``exact``."""
    base = held_equilibrium(mech, cfg, options, rest, geometric=False)
    em, interior = base.model, base.loads

    def wrench(moved: Pose) -> np.ndarray:
        q = base.state.q.copy()
        targets = base.state.targets.copy()
        for name, M in moved.ee.items():
            body = mech.body_of_ee(mech.end_effectors[name])
            if body is not None:
                s = mech.model.idx_qs[body.joint_id]
                q[0, s:s + 7] = pin.SE3ToXYZQUAT(M)
            else:
                targets[0, list(em.targets).index(name)] = M.homogeneous
        st = base.state
        eq = equilibrium(em, ElasticState(q, st.eta, st.lam, targets), base.rest, interior,
                         cfg.reference_local, geometric=False)
        frames = frame_points(mech, equilibrium_configuration(mech, eq, cfg), "ee")
        return frame_adjoint(mech, frames).T @ eq.wrenches()[0]

    return _columns(mech, equilibrium_configuration(mech, base, cfg), step, wrench)


def _columns(mech: Mechanism, cfg: Configuration, step: float, wrench) -> LabelledMatrix:
    """The central differences of ``wrench(pose)`` over every end-effector's axes."""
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
                sides.append(wrench(Pose(placements, cfg.pose_name)))
            K[:, col] = -(sides[0] - sides[1]) / (2 * step)
            col += 1
    axes = ee_axes(mech.planar, len(mech.end_effectors))
    return LabelledMatrix(K, axes, axes)
