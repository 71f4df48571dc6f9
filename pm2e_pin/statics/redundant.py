"""A redundant serial arm (more joints than the analysis space): K by the compliance route.

A serial arm whose one chain has more joints than the analysis space (the 7 of a Panda or an
iiwa in space) has no J^-1: its twists of permission span the space with a null space, the
self-motion, and the thesis's method, for non-redundant legs (Sect. 2.2.1), does not apply. Its
joints' compliances act in series and map to the end-effector by the congruence

    C = J K_q^-1 J^T,        K = C^-1                   (Salisbury 1980; Eq. 2.30: compliances in series add)

with J the twists of permission at the reference point (world axes, dim x C) and K_q = diag(k).
Every joint must be elastic: a zero-stiffness joint has infinite compliance.

Loading. The joint torques tau = -k (q - q0) hold the end-effector in equilibrium only if an
end-effector wrench balances them, tau = J^T W, i.e. tau has no component along the self-motion
(the null space of J); then W = J^+T tau. The loading term enters in joint space: with
G[j, k] = W . d t_j / d q_k, formed by the rule of the chosen variant exactly as for a
non-redundant chain (:func:`pm2e_pin.statics.loading.loading_form`), the arm's joint stiffness
under load is K_q + G (the conservative congruence transformation of Chen and Kao, 2000, in the
sign of Eq. 2.43), and

    C = J (K_q + G)^-1 J^T,        K = C^-1

which for a non-redundant arm is Eq. 2.43, J^-T (K_q + G) J^-1. ``exact`` is the tangent
stiffness of the arm whose end-effector is displaced while its self-motion settles where the
springs' energy is least (tests/statics/test_redundant.py checks it against finite differences
of exactly that). A pose whose torques are not balanced is refused: the arm would move along its
self-motion, so it has no static stiffness there. Structural compliance on such an arm is refused
too (``--no-structural`` analyses its joints alone).
"""
from __future__ import annotations

import numpy as np

from ..errors import SingularityError, StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import SINGULAR_CONDITION, chain_length, condition_number, spatial_twists
from ..kinematics.screws import twists_at
from ..labelled import LabelledMatrix, LabelledVector, analysis_rows
from ..model.mechanism import Mechanism
from .joint_space import spring_torques
from .loading import EXACT, THESIS, THESIS_BASE_ARM, loading_form
from .options import DEFAULT_OPTIONS, AnalysisOptions
from .result import StiffnessResult

BALANCE_TOL = 1e-9  # relative: joint torques along the self-motion above this are unbalanced


def is_redundant_arm(mech: Mechanism) -> bool:
    """A serial arm (one chain ending at the end-effector, no loop) with more joints than the analysis space."""
    return (len(mech.chains) == 1 and len(mech.end_effectors) == 1 and mech.chains[0].loop is None
            and mech.chains[0].connectivity > mech.dim)


def arm_jacobian(mech: Mechanism, cfg: Configuration) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S, J, r): the arm's world-origin twists (6 x C), its twists at the reference point r
    (analysis rows, dim x C), and r; a singular J (rank below dim) raises :class:`SingularityError`."""
    chain = mech.chains[0]
    r = cfg.reference_point(mech.end_effector.name)
    S = spatial_twists(mech, cfg, chain)
    J = twists_at(S, r)[analysis_rows(mech.planar)]
    cond = condition_number(mech, J, chain_length(cfg, chain))
    if not cond <= SINGULAR_CONDITION:
        where = cfg.label
        raise SingularityError(mech.files, f"chain '{chain.name}'", f"its twists of permission do not span the "
                               f"analysis space at {where} (singular configuration, condition number {cond:.3g})")
    return S, J, r


def balancing_wrench(mech: Mechanism, cfg: Configuration, J: np.ndarray) -> np.ndarray:
    """W = J^+T tau, the end-effector wrench that balances the joint torques; raises where tau has a
    component along the self-motion (no static equilibrium)."""
    tau = spring_torques(cfg, mech.chains[0])
    W = np.linalg.lstsq(J.T, tau, rcond=None)[0]
    unbalanced = float(np.linalg.norm(tau - J.T @ W))
    if unbalanced > BALANCE_TOL * max(float(np.linalg.norm(tau)), np.finfo(float).tiny):
        where = cfg.label
        raise StiffnessError(mech.files, f"chain '{mech.chains[0].name}'",
                             f"is redundant and its joint torques at {where} are not in equilibrium: "
                             f"{unbalanced:.3g} (N m, N) of them act along its self-motion, which no end-effector "
                             "wrench balances (put the springs' rest values at a pose of equilibrium, or omit @REST)")
    return W


def redundant_net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The wrench the arm's joints apply on the end-effector at its reference point, W = J^+T tau."""
    _, J, _ = arm_jacobian(mech, cfg)
    return LabelledVector(balancing_wrench(mech, cfg, J), mech.axes)


def redundant_stiffness(mech: Mechanism, cfg: Configuration,
                        options: AnalysisOptions = DEFAULT_OPTIONS) -> StiffnessResult:
    """K = (J (K_q + G)^-1 J^T)^-1 of a redundant serial arm (module docstring) with ``options``'
    loading, moment arm and structural compliance (:class:`~pm2e_pin.statics.options.AnalysisOptions`);
    ``elastic_part`` is (J K_q^-1 J^T)^-1 and ``loading_part`` the difference K - elastic_part."""
    loading, moment_arm, structural, torsion = options.loading, options.moment_arm, options.structural, options.torsion
    chain = mech.chains[0]
    if structural and mech.elements_of(chain):
        raise StiffnessError(mech.files, f"chain '{chain.name}'", "structural compliance on a redundant arm is not "
                             "supported: analyse its joints alone (--no-structural)")
    rigid = [j.name for j in chain.joints if not j.role.elastic]
    if rigid:
        raise StiffnessError(mech.files, f"chain '{chain.name}'", f"is redundant and joint(s) {', '.join(rigid)} "
                             "have zero stiffness: the compliance route needs every joint's stiffness")
    S, J, r = arm_jacobian(mech, cfg)
    W = balancing_wrench(mech, cfg, J)
    Kq = np.diag([j.role.stiffness for j in chain.joints])
    elastic = np.linalg.inv(J @ np.linalg.solve(Kq, J.T))  # K = (J K_q^-1 J^T)^-1
    rule = {"thesis": THESIS_BASE_ARM if moment_arm == "base" else THESIS, "exact": EXACT}.get(loading)
    if rule is None:
        K = elastic
    else:
        W6 = np.zeros(6)
        W6[analysis_rows(mech.planar)] = W
        G = loading_form(S, W6, r, _anchor_rates(S, rule.anchor, r, cfg.data.oMf[chain.tip_frame].translation))
        try:
            K = np.linalg.inv(J @ np.linalg.solve(Kq + G, J.T))  # K = (J (K_q + G)^-1 J^T)^-1
        except np.linalg.LinAlgError:
            raise StiffnessError(mech.files, f"chain '{chain.name}'", "its joint stiffness under load, K_q + G, is "
                                 "singular at this pose (a buckling pose of the loaded arm)") from None
    axes = mech.axes
    return StiffnessResult(
        K=LabelledMatrix(K, axes, axes), wrench=LabelledVector(W, axes),
        elastic_part=LabelledMatrix(elastic, axes, axes), loading_part=LabelledMatrix(K - elastic, axes, axes),
        loading=loading, moment_arm=moment_arm, configuration=cfg,
        chain_wrenches={chain.name: LabelledVector(W, axes)}, structural=structural, torsion=torsion)


def _anchor_rates(S: np.ndarray, anchor: str, reference: np.ndarray, tip: np.ndarray) -> np.ndarray:
    """Velocity of the variant's anchor point due to each joint (3 x C), as
    :func:`pm2e_pin.statics.loading.anchor_rates` forms it for a non-redundant chain."""
    if anchor == "fixed":
        return np.zeros((3, S.shape[1]))
    return twists_at(S, reference if anchor == "reference" else tip)[3:]
