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


def elastic_stiffness(chain: Chain) -> np.ndarray:
    """K_qe,i: diagonal stiffness of the chain's elastic joints (Eq. 3.6; Eq. 2.35 per leg)."""
    return np.diag([j.role.stiffness for j in chain.joints if j.role.elastic])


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

    ``G[j, k] = W_i . d t_j / d q_k`` with t_j the twists at the reference point and W_i =
    J_i^-T tau_i; d t_j / d q_k = X(r) dS_j/dq_k + [0; w_j x dP/dq_k] where P is the anchor.
    """
    D = spatial_twist_derivatives(mech, cfg.data, screws.chain)  # (6, C, C)
    dT = twists_at(D, screws.reference)
    w = screws.spatial[:3, :, None]  # joint rotation axes, (3, C, 1): index j
    dP = anchor_rates(screws, anchor, cfg, mech)[:, None, :]  # (3, 1, C): index k
    dT[3] += w[1] * dP[2] - w[2] * dP[1]  # w_j x dP_k
    dT[4] += w[2] * dP[0] - w[0] * dP[2]
    dT[5] += w[0] * dP[1] - w[1] * dP[0]
    rows = list(screws.rows)
    Jinv = screws.inverse_jacobian
    W = Jinv.T @ tau
    G = np.einsum("ajk,a->jk", dT[rows], W)
    return Jinv.T @ G @ Jinv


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

    @property
    def axes(self) -> tuple[str, ...]:
        return self.K.rows


def _check_options(loading: str, moment_arm: str) -> None:
    if loading not in LOADINGS:
        raise StiffnessError(None, "loading", f"'{loading}' is not one of {', '.join(LOADINGS)}")
    if moment_arm not in MOMENT_ARMS:
        raise StiffnessError(None, "moment arm", f"'{moment_arm}' is not one of {', '.join(MOMENT_ARMS)}")
    if moment_arm == "base" and loading != "thesis":
        raise StiffnessError(None, "moment arm", "the base-point moment arm applies to the thesis loading term "
                             "only (Sect. 4.2.3)")


def stiffness(mech: Mechanism, cfg: Configuration, loading: str = "thesis",
              moment_arm: str = "ee") -> StiffnessResult:
    """Cartesian stiffness matrix K of a parallel (or serial) manipulator at ``cfg`` (Eq. 2.43).

    Twists and wrenches are at the end-effector reference point, world axes. Returns K, the
    net wrench of the chains and the two terms of Eq. 2.43, all labelled.
    """
    _check_options(loading, moment_arm)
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
        tau = joint_torques(cfg, chain)
        Je = screws.elastic_inverse_jacobian
        elastic += Je.T @ elastic_stiffness(chain) @ Je  # Eq. 2.59 per chain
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
        loading=loading, moment_arm=moment_arm, configuration=cfg, chain_wrenches=chain_wrenches)


def net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The net wrench the chains apply on the end-effector at its reference point (Eq. 2.20)."""
    ee = mech.end_effector.name
    total = np.zeros(mech.dim)
    for chain in mech.chains:
        total += chain_screws(mech, cfg, chain, ee).inverse_jacobian.T @ joint_torques(cfg, chain)
    return LabelledVector(total, mech.axes)
