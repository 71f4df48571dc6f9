"""Cartesian stiffness of a parallel manipulator, Eq. 2.43, with its loading variants.

    K = (-dJ_e^-T/dq tau_e) J^-1 + J_e^-T K_qe J_e^-1                        (Eq. 2.43)

The first term (the Jacobian-derivative or loading term) is summed per chain. With W_i =
J_i^-T tau_i the wrench chain i applies and T_i its twist matrix at the reference point,
dW_i/dq_k = -J_i^-T (dT_i/dq_k)^T W_i, so the chain's loading term is J_i^-T G_i J_i^-1
with G_i[j, k] = W_i . dt_j/dq_k. How dT_i/dq_k is formed is the ``loading`` choice:

``thesis``
    The thesis's rule (DESIGN.md, THESIS-NOTES.md): the twists are differentiated at the
    chain's attachment point A_i on the end-effector (the chain's last frame) and shifted to
    the reference point with the vector a_i held constant. This reproduces the published
    matrices (Eqs. 3.28, 3.29, 3.30, 4.32, 4.34).
``exact``
    The consistent derivative: the reference point is fixed on the end-effector body and
    moves with it. This is what central finite differences of the assembled equilibrium
    wrench give (:mod:`pm2e_pin.finite_difference`).
``none``
    No loading term, Eq. 2.59.

``moment_arm="base"`` (with ``thesis``) differentiates at the chain's base point B_i (its
first joint, fixed in space) instead of A_i: the spring's moment arm b_i of Griffis and
Duffy, the inconsistent model of Sect. 4.2.3 that gives the asymmetric Eqs. 4.33 / 4.35.
The two K differ only in the rotational block, by sum_i [(F_i . a_i) I - a_i F_i^T].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .assembly import Configuration
from .errors import StiffnessError
from .jacobians import ChainScrews, chain_screws, spatial_twist_derivatives
from .labelled import LabelledMatrix, LabelledVector
from .mechanism import Mechanism
from .model_format import TORSION_RULES
from .structural import chain_compliance
from .screws import twists_at
from .topology import Chain

LOADINGS = ("thesis", "exact", "none")
MOMENT_ARMS = ("ee", "base")


# ----------------------------------------------------------------------------- joint space


def joint_torques(cfg: Configuration, chain: Chain) -> np.ndarray:
    """tau_i of the chain's real joints: tau = -k (q - q0) for springs, 0 for zero stiffness.

    Eq. 2.27 for linear springs, with the sign of Eqs. 4.2, 5.66, 6.15 (THESIS-NOTES.md: Eq.
    3.8 prints the opposite sign, with which no published loaded matrix comes out). A joint
    whose rest value is not given holds its current position (tau = 0).
    """
    tau = np.zeros(chain.connectivity)
    for k, j in enumerate(chain.joints):
        if j.role.elastic and j.role.rest is not None:
            tau[k] = -j.role.stiffness * (cfg.q[j.idx_q] - j.role.rest)
    return tau


def chain_torques(cfg: Configuration, screws: ChainScrews) -> np.ndarray:
    """tau_i of all the chain's joint coordinates, real then virtual (Eq. 2.14).

    The virtual joints carry no torque: tau_c = 0, the thesis's assumption that the legs are
    not loaded in their constrained directions (Sect. 2.3). The constraint wrenches of an
    overconstrained mechanism are statically indeterminate; the loading term ignores them.
    """
    tau = np.zeros(len(screws.rows))
    tau[:screws.connectivity] = joint_torques(cfg, screws.chain)
    return tau


def kinematic_compliance(screws: ChainScrews) -> np.ndarray:
    """K_qe,k,i^-1: 1/k of the elastic real joints, 0 for the virtual (locked) joints (Eq. 2.58)."""
    real = [1.0 / j.role.stiffness for j in screws.chain.joints if j.role.elastic]
    return np.diag(real + [0.0] * (len(screws.rows) - screws.connectivity))


def elastic_joint_stiffness(mech: Mechanism, cfg: Configuration, screws: ChainScrews, structural: bool = True,
                            torsion: str | None = None) -> np.ndarray:
    """K_qe,i: the chain's stiffness in elastic joint space.

    ``structural=False``: the joint stiffnesses, and zero in the virtual joints (Eq. 3.18:
    the constrained directions carry nothing). ``structural=True``: the inverse of the
    kinematic compliance plus the chain's structural compliance mapped to elastic joint space,
    K_qe,i^-1 = K_qe,k,i^-1 + J_e,i^-1 C_s,i J_e,i^-T (Eqs. 2.36-2.39), inverted numerically.
    """
    chain = screws.chain
    n_virtual = len(screws.rows) - screws.connectivity
    elements = mech.elements_of(chain) if structural else ()
    if not elements:
        if n_virtual and structural:
            raise StiffnessError(mech.files, f"chain '{chain.name}'",
                                 f"has {n_virtual} constrained direction(s) but no structural compliance "
                                 "(<pm2e:beam>, <pm2e:cross_flexure>, <pm2e:compliance>): its stiffness there "
                                 "is infinite; add the elements, or analyse without structural compliance "
                                 "(zero stiffness in the constrained directions, Eq. 3.18)")
        return np.diag([j.role.stiffness for j in chain.joints if j.role.elastic] + [0.0] * n_virtual)
    rows = list(screws.rows)
    Cs = chain_compliance(mech.model, cfg.data, elements, screws.reference, torsion)[np.ix_(rows, rows)]
    Je = screws.elastic_inverse_jacobian
    Cq = kinematic_compliance(screws) + Je @ Cs @ Je.T  # Eq. 2.39
    try:
        return np.linalg.inv(Cq)
    except np.linalg.LinAlgError:
        raise StiffnessError(mech.files, f"chain '{chain.name}'", "its compliance in elastic joint space is "
                             "singular: some constrained direction has no structural compliance") from None


# ----------------------------------------------------------------------------- loading term


def anchor_rates(screws: ChainScrews, anchor: str, cfg: Configuration, mech: Mechanism) -> np.ndarray:
    """Velocity of the point at which the twists are differentiated, per joint (3 x C).

    ``exact``: the reference point, moving with the chain's last body; ``thesis``: the
    attachment point A_i (the chain's last frame), moving with it; ``base``: the base point
    B_i, fixed in space.
    """
    C = screws.chain.connectivity
    if anchor == "base":
        return np.zeros((3, C))
    point = screws.reference if anchor == "exact" else cfg.data.oMf[screws.chain.tip_frame].translation
    return twists_at(screws.spatial, point)[3:]


def chain_loading_term(mech: Mechanism, cfg: Configuration, screws: ChainScrews, tau: np.ndarray,
                       anchor: str) -> np.ndarray:
    """The chain's share of the first term of Eq. 2.43: J_i^-T G_i J_i^-1.

    ``G[j, k] = W_i . d t_j / d q_k`` over every column j of the twist matrix and every real
    joint k (the virtual coordinates do not move the screws), with W_i = J_i^-T tau_i. For
    the real twists d t_j / d q_k = X(r) dS_j/dq_k + [0; w_j x dP/dq_k], P the anchor. The
    twists of restriction are held constant by ``thesis`` (as Eqs. 2.53-2.55 are), and turn
    with the chain's last link for ``exact`` (locked joints after the last real one).
    """
    C = screws.connectivity
    D = spatial_twist_derivatives(mech, cfg.data, screws.chain)  # (6, C, C)
    dP = anchor_rates(screws, anchor, cfg, mech)  # (3, C)
    dT = _with_anchor_motion(twists_at(D, screws.reference), screws.spatial[:3], dP)
    if screws.restriction.shape[1]:
        dT = np.concatenate((dT, _restriction_derivatives(screws, anchor, dP)), axis=1)
    Jinv = screws.inverse_jacobian
    W = Jinv.T @ tau
    G = np.einsum("ajk,a->jk", dT[list(screws.rows)], W)
    return Jinv.T @ G @ Jinv[:C]


def _with_anchor_motion(dT: np.ndarray, w: np.ndarray, dP: np.ndarray) -> np.ndarray:
    """Add [0; w_j x dP_k] to dT[:, j, k] (w: 3 x n rotation parts, dP: 3 x C anchor rates)."""
    w, dP = w[:, :, None], dP[:, None, :]
    dT[3] += w[1] * dP[2] - w[2] * dP[1]
    dT[4] += w[2] * dP[0] - w[0] * dP[2]
    dT[5] += w[0] * dP[1] - w[1] * dP[0]
    return dT


def _restriction_derivatives(screws: ChainScrews, anchor: str, dP: np.ndarray) -> np.ndarray:
    """d t_c / d q_k of the twists of restriction at the reference point (6 x (dim - C) x C)."""
    n, C = screws.restriction.shape[1], screws.connectivity
    if anchor != "exact":
        return np.zeros((6, n, C))
    Tc = np.zeros((6, n))
    Tc[list(screws.rows)] = screws.restriction
    at_origin = twists_at(Tc, -screws.reference)
    S = screws.spatial
    # body-fixed on the chain's last link: d t_c/dq_k = [S_k, t_c] (world origin), then shifted
    wS, vS = S[:3, None, :], S[3:, None, :]
    wc, vc = at_origin[:3, :, None], at_origin[3:, :, None]
    bracket = np.concatenate((np.cross(wS, wc, axis=0), np.cross(wS, vc, axis=0) - np.cross(wc, vS, axis=0)))
    return _with_anchor_motion(twists_at(bracket, screws.reference), Tc[:3], dP)


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class StiffnessResult:
    """K and what it was computed from. ``K = loading_part + elastic_part``."""

    K: LabelledMatrix
    wrench: LabelledVector  # net wrench the chains apply on the EE, J_e^-T tau_e (Eq. 2.20)
    elastic_part: LabelledMatrix  # J_e^-T K_qe J_e^-1 (Eq. 2.59)
    loading_part: LabelledMatrix  # the Jacobian-derivative term
    loading: str
    moment_arm: str
    configuration: Configuration
    chain_wrenches: dict  # chain name -> LabelledVector
    structural: bool = True
    torsion: str | None = None

    @property
    def axes(self) -> tuple[str, ...]:
        return self.K.rows


def _check_options(loading: str, moment_arm: str, torsion: str | None = None) -> None:
    if torsion is not None and torsion not in TORSION_RULES:
        raise StiffnessError(None, "torsion", f"'{torsion}' is not one of {', '.join(TORSION_RULES)}")
    if loading not in LOADINGS:
        raise StiffnessError(None, "loading", f"'{loading}' is not one of {', '.join(LOADINGS)}")
    if moment_arm not in MOMENT_ARMS:
        raise StiffnessError(None, "moment arm", f"'{moment_arm}' is not one of {', '.join(MOMENT_ARMS)}")
    if moment_arm == "base" and loading != "thesis":
        raise StiffnessError(None, "moment arm", "the base-point moment arm applies to the thesis loading term "
                             "only (Sect. 4.2.3)")


def stiffness(mech: Mechanism, cfg: Configuration, loading: str = "thesis", moment_arm: str = "ee",
              structural: bool = True, torsion: str | None = None) -> StiffnessResult:
    """Cartesian stiffness matrix K of a parallel (or serial) manipulator at ``cfg`` (Eq. 2.43).

    Twists and wrenches are at the end-effector reference point, world axes. ``structural``
    selects the structural compliance of links and flexures (Eqs. 2.36-2.39; off: Eq. 3.18);
    ``torsion`` (``polar`` or ``saint-venant``) overrides the beams' torsion rule. Returns K,
    the net wrench of the chains and the two terms of Eq. 2.43, all labelled.
    """
    _check_options(loading, moment_arm, torsion)
    mech.check_parallel()
    ee = mech.end_effector.name
    if loading != "none":
        pin.computeJointKinematicHessians(mech.model, cfg.data, cfg.q)
    anchor = {"thesis": "base" if moment_arm == "base" else "attachment", "exact": "exact"}.get(loading)
    n = mech.dim
    elastic, load, wrench = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    chain_wrenches = {}
    for chain in mech.chains:
        screws = chain_screws(mech, cfg, chain, ee)
        tau = chain_torques(cfg, screws)
        Je = screws.elastic_inverse_jacobian
        elastic += Je.T @ elastic_joint_stiffness(mech, cfg, screws, structural, torsion) @ Je  # Eq. 2.59
        W = screws.inverse_jacobian.T @ tau  # Eq. 2.12 (= J_e,i^-T tau_e,i, Eq. 2.15)
        wrench += W
        chain_wrenches[chain.name] = LabelledVector(W, mech.axes)
        if anchor is not None:
            load += chain_loading_term(mech, cfg, screws, tau, anchor)
    axes = mech.axes
    return StiffnessResult(
        K=LabelledMatrix(load + elastic, axes, axes),
        wrench=LabelledVector(wrench, axes),
        elastic_part=LabelledMatrix(elastic, axes, axes),
        loading_part=LabelledMatrix(load, axes, axes),
        loading=loading, moment_arm=moment_arm, configuration=cfg, chain_wrenches=chain_wrenches,
        structural=structural, torsion=torsion)


def net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The net wrench the chains apply on the end-effector at its reference point (Eq. 2.20)."""
    ee = mech.end_effector.name
    total = np.zeros(mech.dim)
    for chain in mech.chains:
        screws = chain_screws(mech, cfg, chain, ee)
        total += screws.inverse_jacobian.T @ chain_torques(cfg, screws)
    return LabelledVector(total, mech.axes)
